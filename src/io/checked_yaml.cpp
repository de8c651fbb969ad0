// The checked YAML reader (io/checked_yaml.hpp): typed reads with file, key path and line; unknown keys
// with suggestions; every mistake of a file collected and reported at once.
#include <sandshot/io/checked_yaml.hpp>
#include <sandshot/io/config.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <limits>
#include <cmath>
#include <set>

namespace sandshot::io::checked {

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Scalar: return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence: return "a sequence";
    case YAML::NodeType::Map: return "a map";
    default: return "nothing";
  }
}

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string parent_of(const std::string& path) {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? std::string() : path.substr(0, dot);
}

const std::string kMissing = "missing required key";

}  // namespace

File::File(std::string name, std::filesystem::path base_dir) : name_(std::move(name)), base_dir_(std::move(base_dir)) {}

void File::created_by_override(const std::string& tree_path, const std::string& assignment) {
  created_.emplace_back(tree_path, assignment);
}

std::string File::where(const std::string& path, const YAML::Mark& mark) const {
  std::string out = path.empty() ? name_ : name_ + ": key '" + path + "'";
  for (const auto& [made, assignment] : created_)
    if (!path.empty() && (path == made || path.starts_with(made + "."))) return out + " (--set " + assignment + ")";
  if (!mark.is_null()) out += " (line " + std::to_string(mark.line + 1) + ")";
  return out;
}

int File::order_of(const std::string& path, const YAML::Mark& mark) const {
  for (const auto& c : created_)
    if (!path.empty() && (path == c.first || path.starts_with(c.first + "."))) return -1;  // no real line: first
  return mark.is_null() ? INT_MAX : mark.line;
}

void File::record(const std::string& path, const YAML::Mark& mark, const std::string& reason) {
  errors_.push_back({where(path, mark) + ": " + reason, order_of(path, mark), path, reason.starts_with(kMissing)});
}

void File::record_message(const std::string& text, std::optional<int> line) {
  errors_.push_back({text, line ? *line : INT_MAX, "", false});
}

void File::fail(const std::string& path, const YAML::Mark& mark, const std::string& reason) {
  record(path, mark, reason);
  throw Skip{};
}

Value File::root(const YAML::Node& node) { return Value(this, node, ""); }

File::MapRecord* File::open_map(const YAML::Node& node, const std::string& path) {
  auto rec = std::make_unique<MapRecord>();
  rec->node = node;
  rec->path = path;
  maps_.push_back(std::move(rec));
  return maps_.back().get();
}

// Every key present in a finished map but never asked for, as an error with the nearest known key. In a
// map left unfinished by a mistake, a key never asked for may simply not have been reached: there only a
// near miss of a key reported missing counts (the misspelling that left it missing), reported beside it.
void File::add_unknown_keys() {
  // Suggest only near misses: a suggestion unrelated to the typo misleads.
  const auto near = [](const std::string& key, std::size_t d) { return d <= std::max<std::size_t>(2, key.size() / 3) && d < key.size(); };
  std::set<std::string> with_unknown;  // maps holding an unknown key
  for (const auto& rec : maps_) {
    std::vector<std::string> missing;  // keys of this map reported missing
    for (const auto& e : errors_)
      if (e.missing && parent_of(e.path) == rec->path) missing.push_back(e.path.substr(rec->path.empty() ? 0 : rec->path.size() + 1));
    if (!rec->done && missing.empty()) continue;
    for (auto it = rec->node.begin(); it != rec->node.end(); ++it) {
      const std::string key = it->first.Scalar();
      if (std::find(rec->asked.begin(), rec->asked.end(), key) != rec->asked.end()) continue;
      const std::vector<std::string>& candidates = rec->done ? rec->asked : missing;
      std::size_t best = std::numeric_limits<std::size_t>::max();
      std::string suggestion;
      for (const auto& known : candidates) {
        const std::size_t d = edit_distance(key, known);
        if (d < best) best = d, suggestion = known;
      }
      const bool close = !suggestion.empty() && near(key, best);
      if (!rec->done && !close) continue;
      record(join(rec->path, key), it->first.Mark(), "unknown key" + (close ? " (did you mean '" + join(rec->path, suggestion) + "'?)" : std::string()));
      if (rec->done) with_unknown.insert(rec->path);
    }
  }
  // In a finished map a misspelt key that leaves a required one missing is the error to report.
  std::erase_if(errors_, [&](const Error& e) { return e.missing && with_unknown.count(parent_of(e.path)); });
}

void File::finish() {
  add_unknown_keys();
  if (errors_.empty()) return;
  std::stable_sort(errors_.begin(), errors_.end(), [](const Error& a, const Error& b) { return a.order < b.order; });
  std::vector<std::string> lines;
  for (const auto& e : errors_)
    if (std::find(lines.begin(), lines.end(), e.text) == lines.end()) lines.push_back(e.text);
  if (lines.size() == 1) throw ConfigError(lines[0]);
  std::string msg = name_ + ": " + std::to_string(lines.size()) + " errors:";
  for (std::size_t i = 0; i < lines.size() && i < kMaxErrors; ++i) msg += "\n" + lines[i];
  if (lines.size() > kMaxErrors) msg += "\n... and " + std::to_string(lines.size() - kMaxErrors) + " more";
  throw ConfigError(msg);
}

// ---- Value ----

double Value::number() const {
  if (!node_.IsScalar()) fail("expected a number, got " + describe(node_));
  std::string s = node_.Scalar();
  if (!s.empty() && s[0] == '+') s.erase(0, 1);  // YAML allows a leading '+', from_chars does not
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
    // YAML's spellings of infinity and not-a-number are numbers, but not finite ones.
    std::string lower = s;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower == ".inf" || lower == "-.inf" || lower == ".nan") fail("expected a finite number, got " + describe(node_));
    fail("expected a number, got " + describe(node_));
  }
  if (!std::isfinite(v)) fail("expected a finite number, got " + describe(node_));
  return v;
}

long long Value::integer() const {
  if (!node_.IsScalar()) fail("expected an integer, got " + describe(node_));
  std::string s = node_.Scalar();
  if (!s.empty() && s[0] == '+') s.erase(0, 1);
  long long v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc() && end == s.data() + s.size() && !s.empty()) return v;
  // Accept integral floating-point spellings such as 1e6 (common for step counts).
  double d = 0;
  const auto [end2, ec2] = std::from_chars(s.data(), s.data() + s.size(), d);
  if (ec2 == std::errc() && end2 == s.data() + s.size() && !s.empty() && std::isfinite(d) && std::floor(d) == d &&
      std::abs(d) < 9.0e18)
    return static_cast<long long>(d);
  fail("expected an integer, got " + describe(node_));
}

bool Value::boolean() const {
  bool v = false;
  if (!node_.IsScalar() || !YAML::convert<bool>::decode(node_, v)) fail("expected true or false, got " + describe(node_));
  return v;
}

std::string Value::string() const {
  if (!node_.IsScalar()) fail("expected a string, got " + describe(node_));
  return node_.Scalar();
}

std::string Value::choice(const std::vector<std::string>& allowed) const {
  const std::string s = string();
  if (std::find(allowed.begin(), allowed.end(), s) != allowed.end()) return s;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  fail("unknown value '" + s + "' (allowed: " + list + ")");
}

std::vector<Value> Value::sequence() const {
  if (!node_.IsSequence()) fail("expected a sequence, got " + describe(node_));
  std::vector<Value> out;
  for (std::size_t i = 0; i < node_.size(); ++i) out.emplace_back(file_, node_[i], join(path_, std::to_string(i)));
  return out;
}

Vec3 Value::vec(int dimension, bool ignore_z) const {
  if (!node_.IsSequence())
    fail("expected a vector [x, y" + std::string(dimension == 3 ? ", z]" : "] or [x, y, z]") + ", got " + describe(node_));
  const auto items = sequence();
  if (!(items.size() == 3 || (dimension == 2 && items.size() == 2)))
    fail(dimension == 3 ? "expected 3 numbers [x, y, z], got " + std::to_string(items.size())
                        : "expected 2 or 3 numbers [x, y(, z)], got " + std::to_string(items.size()));
  Vec3 v(items[0].number(), items[1].number(), items.size() == 3 ? items[2].number() : 0.0);
  if (dimension == 2) {
    if (!ignore_z && v.z() != 0.0) fail("in 2-D the z component must be 0, got " + std::to_string(v.z()));
    v.z() = 0.0;
  }
  return v;
}

std::vector<Vec3> Value::vec_list(int dimension) const {
  std::vector<Vec3> out;
  for (const auto& item : sequence()) out.push_back(item.vec(dimension));
  return out;
}

Map Value::map() const {
  if (!node_.IsMap()) fail("expected a map, got " + describe(node_));
  std::set<std::string> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) file_->fail(path_, it->first.Mark(), "map keys must be plain names");
    if (!seen.insert(it->first.Scalar()).second) file_->fail(join(path_, it->first.Scalar()), it->first.Mark(), "duplicate key");
  }
  return Map(file_, file_->open_map(node_, path_));
}

// ---- Map ----

std::optional<Value> Map::get_nullable(const std::string& key) const {
  if (std::find(rec_->asked.begin(), rec_->asked.end(), key) == rec_->asked.end()) rec_->asked.push_back(key);
  YAML::Node child = rec_->node[key];
  if (!child.IsDefined()) return std::nullopt;
  return Value(file_, child, join(rec_->path, key));
}

std::optional<Value> Map::get(const std::string& key) const {
  auto v = get_nullable(key);
  if (v && v->node().IsNull()) return std::nullopt;
  return v;
}

Value Map::need(const std::string& key) const {
  auto v = get(key);
  if (!v) file_->fail(join(rec_->path, key), rec_->node.Mark(), kMissing);
  return *v;
}

double Map::number(const std::string& key, double fallback) const {
  auto v = get(key);
  return v ? v->number() : fallback;
}

bool Map::boolean(const std::string& key, bool fallback) const {
  auto v = get(key);
  return v ? v->boolean() : fallback;
}

std::vector<std::pair<std::string, Value>> Map::entries() const {
  std::vector<std::pair<std::string, Value>> out;
  for (auto it = rec_->node.begin(); it != rec_->node.end(); ++it) {
    const std::string key = it->first.Scalar();
    rec_->asked.push_back(key);
    out.emplace_back(key, Value(file_, it->second, join(rec_->path, key)));
  }
  return out;
}

// ---- range checks ----

void require(bool ok, const Value& v, const std::string& reason) {
  if (!ok) v.fail(reason);
}
double positive(const Value& v) {
  const double x = v.number();
  require(x > 0, v, "must be positive, got " + v.node().Scalar());
  return x;
}
double non_negative(const Value& v) {
  const double x = v.number();
  require(x >= 0, v, "must not be negative, got " + v.node().Scalar());
  return x;
}
long positive_long(const Value& v) {
  const long long x = v.integer();
  require(x > 0, v, "must be a positive integer, got " + v.node().Scalar());
  return static_cast<long>(x);
}
long non_negative_long(const Value& v) {
  const long long x = v.integer();
  require(x >= 0, v, "must not be negative, got " + v.node().Scalar());
  return static_cast<long>(x);
}

std::string assignment(const Value& v) {
  const std::string s = v.string();
  try {
    parse_override(s);
  } catch (const ConfigError&) {
    v.fail("'" + s + "' is not key=value");
  }
  return s;
}

}  // namespace sandshot::io::checked
