#pragma once
// The checked YAML reader every input file goes through (case files, observations files, effects
// catalogues). It wraps yaml-cpp so that
//   - every typed read names the file, the dotted key path and the line on failure;
//   - each map records the keys the reader asked for, so that a key never asked for is reported as
//     unknown, with the closest known key as a suggestion ("did you mean"), never silently ignored;
//   - mistakes are recorded, not thrown at the first: a failed read throws Skip, which abandons only the
//     entry being read (a section, a material, a wall...) up to the nearest File::attempt; at the end
//     File::finish throws all of them as one ConfigError, one per line in file order.
#include <sandshot/core/vec.hpp>
#include <sandshot/io/config_error.hpp>

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sandshot::io::checked {

// Thrown by a failed read after it recorded its error; caught by File::attempt (and File::finish's
// caller never sees it). Not a std::exception, so no handler for real errors swallows it.
struct Skip {};

// At most this many errors are listed; the rest are counted ("... and N more").
inline constexpr std::size_t kMaxErrors = 20;

std::string join(const std::string& path, const std::string& key);
std::string describe(const YAML::Node& n);  // 'text', a sequence, a map, nothing

class Map;
class Value;

// One input file being read: its name for messages, the folder relative paths start from, the tree
// paths an override (--set) created, every map opened and every error recorded.
class File {
 public:
  explicit File(std::string name, std::filesystem::path base_dir = {});
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  const std::string& name() const { return name_; }
  const std::filesystem::path& base_dir() const { return base_dir_; }
  // Messages about `tree_path` and below name the --set that made it instead of a line.
  void created_by_override(const std::string& tree_path, const std::string& assignment);

  // "FILE: key 'PATH' (line N)" (or "(--set A=B)"; no key part for the empty path).
  std::string where(const std::string& path, const YAML::Mark& mark) const;
  // Records "where(path, mark): reason".
  void record(const std::string& path, const YAML::Mark& mark, const std::string& reason);
  // Records a whole message (not about one key), sorted at `line` (0-based; -1 first, none last).
  void record_message(const std::string& text, std::optional<int> line = std::nullopt);
  [[noreturn]] void fail(const std::string& path, const YAML::Mark& mark, const std::string& reason);

  // Runs f; a Skip from it (its error already recorded) abandons f only. True when f completed.
  template <class F>
  bool attempt(F&& f) {
    try {
      f();
      return true;
    } catch (const Skip&) {
      return false;
    }
  }
  bool failed() const { return !errors_.empty(); }
  std::size_t error_count() const { return errors_.size(); }

  Value root(const YAML::Node& node);
  // Unknown keys of every finished map become errors; then, if any error was recorded, throws them all
  // as one ConfigError (a single error reads exactly as recorded).
  void finish();

  // Per map: the keys asked for (for unknown keys and suggestions), and whether it was read to the end.
  struct MapRecord {
    YAML::Node node;
    std::string path;
    std::vector<std::string> asked;  // in the order asked, for stable suggestions
    bool done = false;               // all keys read: only then can "never read" mean "unknown"
  };
  MapRecord* open_map(const YAML::Node& node, const std::string& path);

 private:
  struct Error {
    std::string text;
    int order;                       // line (0-based), -1 for --set, INT_MAX without a line
    std::string path;                // key path, for dropping a "missing" caused by a misspelling
    bool missing = false;
  };
  int order_of(const std::string& path, const YAML::Mark& mark) const;
  void add_unknown_keys();

  std::string name_;
  std::filesystem::path base_dir_;
  std::vector<std::pair<std::string, std::string>> created_;  // tree path -> the --set that made it
  std::vector<std::unique_ptr<MapRecord>> maps_;
  std::vector<Error> errors_;
};

// One value of the tree with its dotted path; typed accessors record the error and throw Skip.
class Value {
 public:
  Value(File* file, YAML::Node node, std::string path) : file_(file), node_(std::move(node)), path_(std::move(path)) {}
  const std::string& path() const { return path_; }
  const YAML::Node& node() const { return node_; }
  File& file() const { return *file_; }
  [[noreturn]] void fail(const std::string& reason) const { file_->fail(path_, node_.Mark(), reason); }

  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return !node_.IsDefined() || node_.IsNull(); }
  bool is_sequence() const { return node_.IsSequence(); }

  double number() const;           // finite
  long long integer() const;       // also integral spellings such as 1e6
  bool boolean() const;
  std::string string() const;
  std::string choice(const std::vector<std::string>& allowed) const;
  std::vector<Value> sequence() const;
  // A vector [x, y, z]; [x, y] is accepted in 2-D. In 2-D a non-zero z is an error unless ignore_z
  // (the domain box), where z is simply dropped.
  Vec3 vec(int dimension, bool ignore_z = false) const;
  std::vector<Vec3> vec_list(int dimension) const;
  Map map() const;                 // keys must be plain and unique

 private:
  File* file_;
  YAML::Node node_;
  std::string path_;
};

// A map whose reads are recorded.
class Map {
 public:
  Map(File* file, File::MapRecord* rec) : file_(file), rec_(rec) {}
  const std::string& path() const { return rec_->path; }
  const YAML::Node& node() const { return rec_->node; }
  [[noreturn]] void fail(const std::string& reason) const { file_->fail(rec_->path, rec_->node.Mark(), reason); }

  // "key:" with no value counts as absent.
  std::optional<Value> get(const std::string& key) const;
  // The same, but a null value ("key: null", "key:") is returned (for files where null is a value).
  std::optional<Value> get_nullable(const std::string& key) const;
  bool has(const std::string& key) const { return get(key).has_value(); }
  Value need(const std::string& key) const;  // "missing required key"
  double number(const std::string& key, double fallback) const;
  bool boolean(const std::string& key, bool fallback) const;
  // Every entry, in document order; all count as read (for maps keyed by user names).
  std::vector<std::pair<std::string, Value>> entries() const;
  void done() const { rec_->done = true; }

 private:
  File* file_;
  File::MapRecord* rec_;
};

void require(bool ok, const Value& v, const std::string& reason);
double positive(const Value& v);
double non_negative(const Value& v);
long positive_long(const Value& v);
long non_negative_long(const Value& v);

// A `key.path=value` entry (a --set written in an observations file or a catalogue), checked by the one
// override parser (io::parse_override); returned as written.
std::string assignment(const Value& v);

}  // namespace sandshot::io::checked
