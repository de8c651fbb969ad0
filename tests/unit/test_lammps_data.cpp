// LAMMPS data reader: a small file written here, the error cases, and the peer benchmark's bed32k.
#include <sandshot/io/lammps_data.hpp>

#include <gtest/gtest.h>

#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace {

using sandshot::io::read_lammps_data;

// Writes `text` to a fresh file in the temp directory; removed when the fixture ends.
class LammpsDataTest : public ::testing::Test {
 protected:
  std::string write(const std::string& text) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = (std::filesystem::temp_directory_path() /
             (std::string("sandshot_lammps_") + info->name() + "_" + std::to_string(::getpid()) + ".data"))
                .string();
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override {
    if (!path_.empty()) std::filesystem::remove(path_);
  }
  // The message of the runtime_error that reading `text` throws ("" when it does not throw).
  std::string error_of(const std::string& text) {
    try {
      read_lammps_data(write(text));
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  std::string path_;
};

const char* const kHeader =
    "test state (id type diameter density x y z)\n"
    "\n"
    "3 atoms\n"
    "2 atom types\n"
    "\n"
    "0 0.01 xlo xhi\n"
    "-0.5e-2 2e-2 ylo yhi\n"
    "0 0.01 zlo zhi\n"
    "\n";

TEST_F(LammpsDataTest, ReadsSmallFileSortedById) {
  const std::string text = std::string(kHeader) +
                           "Atoms # sphere\n"
                           "\n"
                           "3 2 0.004 2500 3e-3 2e-3 1e-3\n"
                           "1 1 0.002 2100 1e-3 1e-3 1e-3\n"
                           "\t2 1 0.002 2100 2e-3 -1e-3 +1e-3   \r\n"
                           "\n"
                           "Velocities\n"
                           "\n"
                           "2 0.5 0 0 0 0 10\n"
                           "3 0 -2 0 1 0 0\n"
                           "1 0 0 0.25 0 0 0\n";
  const auto d = read_lammps_data(write(text));
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d.ntypes, 2);
  EXPECT_EQ(d.lo, sandshot::Vec3(0, -0.005, 0));
  EXPECT_EQ(d.hi, sandshot::Vec3(0.01, 0.02, 0.01));
  EXPECT_EQ(d.id, (std::vector<long>{1, 2, 3}));
  EXPECT_EQ(d.type, (std::vector<int>{1, 1, 2}));
  EXPECT_EQ(d.diameter, (std::vector<double>{0.002, 0.002, 0.004}));
  EXPECT_EQ(d.density, (std::vector<double>{2100, 2100, 2500}));
  EXPECT_EQ(d.x[0], sandshot::Vec3(1e-3, 1e-3, 1e-3));
  EXPECT_EQ(d.x[1], sandshot::Vec3(2e-3, -1e-3, 1e-3));
  EXPECT_EQ(d.x[2], sandshot::Vec3(3e-3, 2e-3, 1e-3));
  EXPECT_EQ(d.v[0], sandshot::Vec3(0, 0, 0.25));
  EXPECT_EQ(d.v[1], sandshot::Vec3(0.5, 0, 0));
  EXPECT_EQ(d.omega[1], sandshot::Vec3(0, 0, 10));
  EXPECT_EQ(d.v[2], sandshot::Vec3(0, -2, 0));
  EXPECT_EQ(d.omega[2], sandshot::Vec3(1, 0, 0));
}

TEST_F(LammpsDataTest, NoVelocitiesMeansZeroAndImageFlagsUnwrap) {
  const std::string text = std::string(kHeader) +
                           "Atoms\n\n"
                           "1 1 0.002 2100 1e-3 1e-3 1e-3 1 0 -1\n"
                           "2 1 0.002 2100 2e-3 1e-3 1e-3 0 0 0\n"
                           "3 1 0.002 2100 3e-3 1e-3 1e-3\n";
  const auto d = read_lammps_data(write(text));
  ASSERT_EQ(d.size(), 3u);
  EXPECT_DOUBLE_EQ(d.x[0].x(), 0.011);
  EXPECT_DOUBLE_EQ(d.x[0].z(), -0.009);
  EXPECT_EQ(d.v[2], sandshot::Vec3::Zero());
  EXPECT_EQ(d.omega[0], sandshot::Vec3::Zero());
}

// The reader works in 1 MiB chunks: a 2.3 MB file has lines split across chunk ends, and its last line
// has no newline. Every value must come back.
TEST_F(LammpsDataTest, LinesAcrossChunkEndsAndNoFinalNewline) {
  constexpr int n = 40000;
  std::string text = "big\n\n" + std::to_string(n) + " atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms\n\n";
  for (int i = 1; i <= n; ++i)
    text += std::to_string(i) + " 1 0.002 2500 " + std::to_string(i * 1e-5) + " 0.5 0.25\n";
  text += "\nVelocities\n\n";
  for (int i = 1; i <= n; ++i) text += std::to_string(i) + " " + std::to_string(-i) + " 0 0 0 0 1" + (i < n ? "\n" : "");
  ASSERT_GT(text.size(), 2u << 20);
  const auto d = read_lammps_data(write(text));
  ASSERT_EQ(d.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(d.id[static_cast<std::size_t>(i)], i + 1);
    ASSERT_DOUBLE_EQ(d.x[static_cast<std::size_t>(i)].x(), std::stod(std::to_string((i + 1) * 1e-5)));
    ASSERT_EQ(d.v[static_cast<std::size_t>(i)].x(), -(i + 1));
    ASSERT_EQ(d.omega[static_cast<std::size_t>(i)].z(), 1.0);
  }
}

TEST_F(LammpsDataTest, CannotOpen) {
  try {
    read_lammps_data("/nonexistent/dir/none.data");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/none.data: cannot open"), std::string::npos) << e.what();
  }
}

TEST_F(LammpsDataTest, MalformedLinesNameFileAndLine) {
  const std::string atoms = std::string(kHeader) + "Atoms\n\n";  // Atoms is line 10, records from 12
  // A bad number on line 13.
  std::string msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 zero 0\n3 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(path_ + ": line 13: bad number 'zero'"), std::string::npos) << msg;
  // Wrong number of columns.
  msg = error_of(atoms + "1 1 0.002 2100 0 0\n");
  EXPECT_NE(msg.find(": line 12: Atoms line needs 7 values"), std::string::npos) << msg;
  // A type beyond "2 atom types".
  msg = error_of(atoms + "1 3 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 12: atom type 3 outside 1..2"), std::string::npos) << msg;
  // Non-positive diameter.
  msg = error_of(atoms + "1 1 0 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 12: diameter must be > 0"), std::string::npos) << msg;
  // Duplicate id.
  msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n1 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 14: duplicate atom id 1 (also on line 12)"), std::string::npos) << msg;
  // Velocity for an id that is not an atom.
  msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n3 1 0.002 2100 0 0 0\n\nVelocities\n\n" +
                 "1 0 0 0 0 0 0\n7 0 0 0 0 0 0\n3 0 0 0 0 0 0\n");
  EXPECT_NE(msg.find(": line 19: velocity for unknown atom id 7"), std::string::npos) << msg;
  // Bad header value.
  msg = error_of("title\n\nmany atoms\n");
  EXPECT_NE(msg.find(": line 3: unsupported section 'many atoms'"), std::string::npos) << msg;
  msg = error_of("title\n\n3x atoms\n");
  EXPECT_NE(msg.find(": line 3: bad integer '3x'"), std::string::npos) << msg;
}

TEST_F(LammpsDataTest, CountMismatches) {
  const std::string atoms = std::string(kHeader) + "Atoms\n\n";
  std::string msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find("Atoms section has 2 lines, header says 3 atoms"), std::string::npos) << msg;
  msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n\nVelocities\n\n1 0 0 0 0 0 0\n");
  EXPECT_NE(msg.find(": line 15: Atoms section has 2 lines, header says 3 atoms"), std::string::npos) << msg;
  msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n3 1 0.002 2100 0 0 0\n4 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 15: Atoms section has more lines than the 3 atoms"), std::string::npos) << msg;
  msg = error_of(atoms + "1 1 0.002 2100 0 0 0\n2 1 0.002 2100 0 0 0\n3 1 0.002 2100 0 0 0\n\nVelocities\n\n" +
                 "1 0 0 0 0 0 0\n");
  EXPECT_NE(msg.find("Velocities section has 1 lines, header says 3 atoms"), std::string::npos) << msg;
}

TEST_F(LammpsDataTest, MissingSectionsAndHeaders) {
  std::string msg = error_of(kHeader);
  EXPECT_NE(msg.find(path_ + ": no Atoms section"), std::string::npos) << msg;
  msg = error_of("title\n\n2 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms\n\n1 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 8: section 'Atoms' before the 'N atoms' header line"), std::string::npos) << msg;
  msg = error_of("title\n\n1 atoms\n2 atom types\n0 1 xlo xhi\n0 1 zlo zhi\n\nAtoms\n\n1 1 0.002 2100 0 0 0\n");
  EXPECT_NE(msg.find(": line 8: section 'Atoms' before the 'ylo yhi' header line"), std::string::npos) << msg;
  msg = error_of(std::string(kHeader) + "Masses\n\n1 1.0\n2 1.0\n");
  EXPECT_NE(msg.find(": line 10: unsupported section 'Masses'"), std::string::npos) << msg;
  msg = error_of("");
  EXPECT_NE(msg.find(": empty file"), std::string::npos) << msg;
}

TEST_F(LammpsDataTest, PeerBenchBed32k) {
  const std::string path = SANDSHOT_SOURCE_DIR "/../shared/peer-bench/data/bed32k.data";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "peer-bench data not found at " << path;
  const auto start = std::chrono::steady_clock::now();
  const auto d = read_lammps_data(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(d.size(), 32076u);
  EXPECT_EQ(d.id.front(), 1);
  EXPECT_EQ(d.id.back(), 32076);
  EXPECT_EQ(d.ntypes, 2);
  for (std::size_t k = 0; k < d.size(); ++k) {
    ASSERT_EQ(d.diameter[k], 0.002) << "id " << d.id[k];
    ASSERT_EQ(d.density[k], 2100) << "id " << d.id[k];
    ASSERT_EQ(d.type[k], 1) << "id " << d.id[k];
  }
  EXPECT_DOUBLE_EQ(d.hi.x(), 0.0594);
  EXPECT_DOUBLE_EQ(d.hi.y(), 0.1008);
  // Last line of the file: "32076 6.49190454e-07 3.89054774e-04 ... -2.72276672e-03".
  EXPECT_DOUBLE_EQ(d.v.back().y(), 3.89054774e-04);
  EXPECT_DOUBLE_EQ(d.omega.back().z(), -2.72276672e-03);
#ifdef NDEBUG  // optimised builds only: sanitizers and -O0 make it several times slower
  EXPECT_LT(seconds, 1.0) << "reading 32k particles took " << seconds << " s (about 0.04 s expected)";
#else
  (void)seconds;
#endif
}

}  // namespace
