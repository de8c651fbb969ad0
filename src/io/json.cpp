#include <sandshot/io/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace sandshot::io {

Json json_number(double v, int significant_digits) {
  if (!std::isfinite(v)) return nullptr;
  if (significant_digits < 1 || significant_digits > 17)
    throw std::invalid_argument("json_number: significant_digits must be 1..17, got " + std::to_string(significant_digits));
  if (significant_digits == 17) return v;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", significant_digits, v);
  return std::strtod(buf, nullptr);
}

namespace {

// nlohmann's serializer writes the scalars (strings escaped, non-finite numbers as null); the layout
// around them is ours.
void write(const Json& j, int level, int expanded_levels, std::string& out) {
  const bool container = j.is_object() || j.is_array();
  if (!container) {
    out += j.dump();
    return;
  }
  const bool object = j.is_object();
  const char* open = object ? "{" : "[";
  const char* close = object ? "}" : "]";
  if (j.empty()) {
    out += std::string(open) + close;
    return;
  }
  const bool expand = level < expanded_levels;
  const std::string inner(2 * static_cast<std::size_t>(level + 1), ' ');
  out += open;
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) out += ",";
    if (expand) out += "\n" + inner;
    else if (!first) out += " ";
    first = false;
    if (object) out += Json(it.key()).dump() + ": ";
    write(*it, level + 1, expanded_levels, out);
  }
  if (expand) out += "\n" + std::string(2 * static_cast<std::size_t>(level), ' ');
  out += close;
}

}  // namespace

std::string json_text(const Json& doc, int expanded_levels) {
  std::string out;
  write(doc, 0, expanded_levels, out);
  return out + "\n";
}

}  // namespace sandshot::io
