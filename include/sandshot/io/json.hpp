#pragma once
// Sandshot's one JSON writer (observables.json, diagnosis.json): documents are nlohmann::json values,
// kept in the order their members were added, and written with every non-finite number as null (JSON
// has no NaN or infinity; a reader sees "not measured").
#include <nlohmann/json.hpp>

#include <string>

namespace sandshot::io {

using Json = nlohmann::ordered_json;

// A number for a document: null when not finite; else v, rounded to `significant_digits` (1..17) so
// that a document does not claim more digits than a statistic has. 17 digits keep every double.
Json json_number(double v, int significant_digits = 17);

// The text of a document, ending in a newline: the members (or elements) of the outer `expanded_levels`
// levels one per line, indented by two spaces a level; deeper values on one line, `"key": value, ...`.
std::string json_text(const Json& doc, int expanded_levels = 1);

}  // namespace sandshot::io
