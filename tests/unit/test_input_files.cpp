// Observations files and effects catalogues go through the checked reader of case files
// (io/checked_yaml.hpp): each mistake names the file, the key and the line, and every mistake of a file
// is reported in one run, in file order.
#include <sandshot/diagnose/diagnose.hpp>
#include <sandshot/diagnose/observations.hpp>
#include <sandshot/io/config_error.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

namespace sandshot::diagnose {
namespace {

namespace fs = std::filesystem;

std::string write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / (std::string("sandshot_") + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + name);
  std::ofstream(p) << text;
  return p.string();
}

std::string error_of(const std::function<void()>& read) {
  try {
    read();
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError";
  return "";
}

TEST(InputFiles, ObservationsReportEveryMistakeWithItsLine) {
  const std::string file = write("obs.yaml", R"(format: sandshot-observations/1
observables:
  kinetic_energy: {value: abc, unit: J, uncertainty: 0.001}
  h_p: {value: 0.02, unit: m, uncertainty: 0}
  fill_cavity: {value: 0.1, unit: s, uncertanty: 0.01}
  mass_in_box: {value: 0.5, unit: kg, uncertainty: 0.01}
)");
  EXPECT_EQ(error_of([&] { load_observations(file); }),
            file + ": 3 errors:\n" +
            file + ": key 'observables.kinetic_energy.value' (line 3): expected a number, got 'abc'\n" +
            file + ": key 'observables.h_p.uncertainty' (line 4): must be > 0 (a zero uncertainty makes every gap infinitely significant)\n" +
            file + ": key 'observables.fill_cavity.uncertanty' (line 5): unknown key (did you mean 'observables.fill_cavity.uncertainty'?)");
  fs::remove(file);
}

TEST(InputFiles, ObservationsStillReadTheValidOnes) {
  const std::string file = write("obs_ok.yaml", R"(format: sandshot-observations/1
observables:
  h_p: {value: 0.02, unit: m, uncertainty: 0.001, realizations: 3}
  profile: {x: [0, 0.01], value: [0.1, null], unit: m, uncertainty: [0.01, 0.01], present: [3, 0], realizations: 3}
)");
  const Observations obs = load_observations(file);
  ASSERT_EQ(obs.items.size(), 2u);
  EXPECT_EQ(obs.items[0].realizations, 3);
  EXPECT_EQ(obs.items[1].kind, Kind::profile);
  EXPECT_TRUE(std::isnan(obs.items[1].values[1]));
  EXPECT_EQ(obs.items[1].present, (std::vector<int>{3, 0}));
  fs::remove(file);
}

TEST(InputFiles, CatalogueReportsEveryMistakeWithItsLine) {
  const std::string file = write("effects.yaml", R"(format: sandshot-effects/1
seed_keys: [particles.0.seed]
effects:
  friction:
    set: ["interactions.0.friction={value}"]
    parameter: {name: mu, unit: "1", prior: [low, 0.8], baseline: 0.5}
  cohesion:
    set: ["interactions.0.cohesion_energy"]
    parameter: {name: W, unit: J/m^2, prior: [0, 1], baseline: 0}
  drag:
    set: ["effects.air_drag.enabled={value}"]
    parameter: {name: on, prior: [0, 1], baseline: 0, step: 1}
)");
  EXPECT_EQ(error_of([&] { load_catalogue(file); }),
            file + ": 3 errors:\n" +
            file + ": key 'effects.friction.parameter.prior.0' (line 6): expected a number, got 'low'\n" +
            file + ": key 'effects.cohesion.set.0' (line 8): 'interactions.0.cohesion_energy' is not key=value\n" +
            file + ": key 'effects.drag.parameter.step' (line 12): unknown key");
  fs::remove(file);
}

// Every shipped observations file and catalogue (cases/, tests/diagnose/) reads: the reader accepts every
// key they use.
TEST(InputFiles, ShippedFilesRead) {
  int observations = 0, catalogues = 0;
  for (const char* folder : {"cases", "tests/diagnose"}) {
    for (const auto& entry : fs::recursive_directory_iterator(fs::path(SANDSHOT_SOURCE_DIR) / folder)) {
      if (entry.path().extension() != ".yaml") continue;
      std::ifstream f(entry.path());
      const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      if (text.find("format: sandshot-observations/1") != std::string::npos) {
        EXPECT_FALSE(load_observations(entry.path().string()).items.empty()) << entry.path();
        ++observations;
      } else if (text.find("format: sandshot-effects/1") != std::string::npos) {
        EXPECT_FALSE(load_catalogue(entry.path().string()).effects.empty()) << entry.path();
        ++catalogues;
      }
    }
  }
  EXPECT_GE(observations, 2);
  EXPECT_GE(catalogues, 5);
}

}  // namespace
}  // namespace sandshot::diagnose
