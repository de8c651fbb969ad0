// The JSON writer (io/json.hpp) and the observables.json members (cases/probes.hpp): a NaN or an infinite
// observable is written as null and the text parses back; strings are escaped; members keep their order;
// the statistics of diagnosis.json keep six significant digits.
#include <sandshot/cases/probes.hpp>
#include <sandshot/io/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace sandshot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(JsonWriter, NonFiniteObservablesAreNullAndTheTextParses) {
  io::Json obs;
  obs["h_p"] = cases::scalar_observable(kNaN, "m");
  obs["pressure"] = cases::scalar_observable(-kInf, "Pa");
  obs["front"] = cases::profile_observable({0.0, 0.1, 0.2}, {0.5, kNaN, kInf}, "m");
  obs["fill"] = cases::series_observable({0.0, 1.0}, {0.25, kNaN}, "1");
  obs["particles"] = cases::count_observable(12);
  obs["time"] = cases::scalar_observable(0.1, "s");
  const std::string text = io::json_text(obs);
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  EXPECT_EQ(text.find("inf"), std::string::npos) << text;
  const auto back = nlohmann::json::parse(text);  // throws on invalid JSON
  EXPECT_TRUE(back["h_p"]["value"].is_null());
  EXPECT_TRUE(back["h_p"]["std"].is_null());
  EXPECT_EQ(back["h_p"]["unit"], "m");
  EXPECT_TRUE(back["pressure"]["value"].is_null());
  EXPECT_EQ(back["front"]["value"][0].get<double>(), 0.5);
  EXPECT_TRUE(back["front"]["value"][1].is_null());
  EXPECT_TRUE(back["front"]["value"][2].is_null());
  EXPECT_EQ(back["front"]["x"][1].get<double>(), 0.1);
  EXPECT_TRUE(back["fill"]["value"][1].is_null());
  EXPECT_TRUE(back["particles"]["value"].is_number_integer());
  EXPECT_EQ(back["particles"]["value"].get<int>(), 12);
  EXPECT_EQ(back["time"]["value"].get<double>(), 0.1);  // every digit of the double comes back
  // One member a line, in the order they were added.
  EXPECT_EQ(lines(text), obs.size() + 2) << text;
  EXPECT_LT(text.find("\"h_p\": {\"value\": null, \"unit\": \"m\", \"std\": null}"), text.find("\"pressure\"")) << text;
  EXPECT_LT(text.find("\"fill\""), text.find("\"particles\"")) << text;
}

TEST(JsonWriter, StringsAreEscaped) {
  io::Json d;
  d["reason"] = "a \"quoted\" path\\with\ttab and\nnewline\x01";
  const auto back = nlohmann::json::parse(io::json_text(d));
  EXPECT_EQ(back["reason"], "a \"quoted\" path\\with\ttab and\nnewline\x01");
}

TEST(JsonWriter, NumbersRoundToTheirSignificantDigits) {
  EXPECT_EQ(io::json_number(0.123456789, 6).dump(), "0.123457");
  EXPECT_EQ(io::json_number(-1234567.0, 6).get<double>(), -1234570.0);
  EXPECT_EQ(io::json_number(0.1 + 0.2).get<double>(), 0.1 + 0.2);
  EXPECT_TRUE(io::json_number(kNaN, 6).is_null());
  EXPECT_THROW(io::json_number(1.0, 0), std::invalid_argument);
  EXPECT_THROW(io::json_number(1.0, 18), std::invalid_argument);
}

TEST(JsonWriter, ExpandedLevelsLayOutNestedDocuments) {
  io::Json d;
  d["format"] = "sandshot-diagnosis/2";
  d["repeats"] = io::Json::array({io::Json{{"seed_base", 1000}, {"runs", 3}}, io::Json{{"seed_base", 2000}, {"runs", 4}}});
  d["empty"] = io::Json::array();
  const std::string two = io::json_text(d, 2);
  EXPECT_EQ(two,
            "{\n  \"format\": \"sandshot-diagnosis/2\",\n  \"repeats\": [\n    {\"seed_base\": 1000, \"runs\": 3},\n"
            "    {\"seed_base\": 2000, \"runs\": 4}\n  ],\n  \"empty\": []\n}\n");
  EXPECT_EQ(io::json_text(d, 0), "{\"format\": \"sandshot-diagnosis/2\", \"repeats\": [{\"seed_base\": 1000, \"runs\": 3}, "
                                 "{\"seed_base\": 2000, \"runs\": 4}], \"empty\": []}\n");
  EXPECT_EQ(nlohmann::json::parse(two), nlohmann::json::parse(io::json_text(d, 0)));
}

}  // namespace
}  // namespace sandshot
