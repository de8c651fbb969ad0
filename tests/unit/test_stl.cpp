#include <sandshot/geometry/stl.hpp>

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

using namespace sandshot;
using namespace sandshot::geometry;
namespace fs = std::filesystem;

namespace {

// Each test writes its files into its own fresh directory, removed afterwards.
class StlFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("sandshot_stl_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
    return path(name);
  }
  // The message read_stl throws for `file` (empty if it does not throw).
  static std::string error_of(const std::string& file, const StlTransform& t = {}) {
    try {
      read_stl(file, t);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

// A binary STL: 80-byte header, uint32 count, then per facet normal, 3 vertices (float32 LE), uint16.
std::string binary_stl(const std::string& header, const std::vector<std::array<float, 9>>& tris, std::uint32_t count) {
  std::string s(80, '\0');
  std::memcpy(s.data(), header.data(), std::min<std::size_t>(header.size(), 80));
  auto put32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  };
  put32(count);
  for (const auto& t : tris) {
    for (int i = 0; i < 3; ++i) put32(std::bit_cast<std::uint32_t>(0.0f));  // stored normal: ignored
    for (float f : t) put32(std::bit_cast<std::uint32_t>(f));
    s.push_back('\0');
    s.push_back('\0');
  }
  return s;
}

const std::vector<std::array<float, 9>> kTris = {
    {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f},
    {0.125f, -2.5f, 3.f, 1.75f, 0.5f, -1.f, -0.3f, 0.7f, 0.1f},
    {1e-3f, 2e-3f, 3e-3f, 4e-3f, 1e-3f, 0.f, 0.f, 0.f, 5e-3f},
};

}  // namespace

TEST_F(StlFile, AsciiRoundTripIsExact) {
  std::vector<Primitive> tris = {
      make_triangle(Vec3(0.1, 0.2, 0.3), Vec3(1.0 / 3.0, -2e-7, 5.5), Vec3(-1e5, 2.0 / 7.0, 0)),
      make_triangle(Vec3(0, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)),
  };
  write_stl(path("a.stl"), tris, "part");
  const auto back = read_stl(path("a.stl"));
  ASSERT_EQ(back.size(), tris.size());
  for (std::size_t k = 0; k < tris.size(); ++k) {
    EXPECT_EQ(back[k].kind, PrimitiveKind::triangle);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(back[k].vertices[i], tris[k].vertices[i]) << "triangle " << k;
    EXPECT_NEAR((back[k].normal - tris[k].normal).norm(), 0.0, 1e-15);
  }
  EXPECT_NEAR((back[1].normal - Vec3::UnitX()).norm(), 0.0, 1e-15);  // right-hand rule
}

TEST_F(StlFile, AsciiIgnoresStoredNormalAndAcceptsSeveralSolids) {
  const std::string file = write_text("n.stl",
                                      "solid one\n"
                                      "  facet normal 0 0 -1\n    outer loop\n"
                                      "      vertex 0 0 0\n      vertex 1 0 0\n      vertex 0 1 0\n"
                                      "    endloop\n  endfacet\n"
                                      "endsolid one\n"
                                      "solid two\r\n"
                                      "facet normal 9 9 9\r\nouter loop\r\nvertex 0 0 1\r\nvertex +1e0 0 1\r\nvertex 0 1.0E0 1\r\n"
                                      "endloop\r\nendfacet\r\nendsolid\r\n");
  const auto t = read_stl(file);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR((t[0].normal - Vec3::UnitZ()).norm(), 0.0, 1e-15);  // from the vertex order, not the file
  EXPECT_EQ(t[1].vertices[1], Vec3(1, 0, 1));
  EXPECT_EQ(t[1].vertices[2], Vec3(0, 1, 1));
}

TEST_F(StlFile, BinaryWithSolidHeaderReadsBackIdentical) {
  // The header begins with "solid", as some exporters write: only the size check tells it is binary.
  const std::string file = write_text("b.stl", binary_stl("solid exported by a CAD tool", kTris, 3));
  const auto t = read_stl(file);
  ASSERT_EQ(t.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k)
    for (int i = 0; i < 3; ++i)
      for (int d = 0; d < 3; ++d)
        EXPECT_EQ(t[k].vertices[i][d], static_cast<double>(kTris[k][3 * i + d])) << k << " " << i << " " << d;
  EXPECT_NEAR((t[0].normal - Vec3::UnitZ()).norm(), 0.0, 1e-15);
}

TEST_F(StlFile, ScaleThenTranslate) {
  const std::string file = write_text("s.stl", binary_stl("mm", kTris, 3));
  StlTransform tr;
  tr.scale = 1e-3;
  tr.translate = Vec3(1, -2, 0.5);
  const auto t = read_stl(file, tr);
  ASSERT_EQ(t.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k)
    for (int i = 0; i < 3; ++i)
      for (int d = 0; d < 3; ++d)
        EXPECT_NEAR(t[k].vertices[i][d], 1e-3 * static_cast<double>(kTris[k][3 * i + d]) + tr.translate[d], 1e-15);
  // The same through the ASCII path.
  write_stl(path("s2.stl"), {make_triangle(Vec3(0, 0, 0), Vec3(1000, 0, 0), Vec3(0, 2000, 0))}, "mm");
  const auto u = read_stl(path("s2.stl"), tr);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_NEAR((u[0].vertices[1] - Vec3(2, -2, 0.5)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((u[0].vertices[2] - Vec3(1, 0, 0.5)).norm(), 0.0, 1e-15);
}

TEST_F(StlFile, MissingAndEmptyFiles) {
  EXPECT_EQ(error_of(path("nope.stl")), path("nope.stl") + ": cannot open");
  EXPECT_EQ(error_of(write_text("e.stl", "")), path("e.stl") + ": empty");
  EXPECT_EQ(error_of(write_text("w.stl", "  \n\n")), path("w.stl") + ": empty");
  EXPECT_EQ(error_of(write_text("z.stl", "solid x\nendsolid x\n")), path("z.stl") + ": no facets");
  EXPECT_EQ(error_of(write_text("z0.stl", binary_stl("", {}, 0))), path("z0.stl") + ": no facets");
}

TEST_F(StlFile, TruncatedBinary) {
  std::string data = binary_stl("solid but binary", kTris, 3);
  data.resize(data.size() - 20);
  const std::string file = write_text("t.stl", data);
  EXPECT_EQ(error_of(file), file + ": truncated binary STL (expected 234 bytes, got 214)");
  const std::string stub = write_text("t2.stl", std::string(40, '\0'));
  EXPECT_EQ(error_of(stub), stub + ": truncated binary STL (expected at least 84 bytes, got 40)");
}

TEST_F(StlFile, MalformedAsciiNamesTheLine) {
  const std::string head = "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n";
  // Line 5: a misspelt keyword; a bad number; a missing coordinate; a truncated file.
  EXPECT_EQ(error_of(write_text("m1.stl", head + "   vertx 1 0 0\n")),
            path("m1.stl") + ": line 5: expected 'vertex', got 'vertx 1 0 0'");
  EXPECT_EQ(error_of(write_text("m2.stl", head + "   vertex 1 0 zero\n")), path("m2.stl") + ": line 5: bad number 'zero'");
  EXPECT_EQ(error_of(write_text("m3.stl", head + "   vertex 1 0\n")),
            path("m3.stl") + ": line 5: expected 3 numbers after 'vertex'");
  EXPECT_EQ(error_of(write_text("m4.stl", head)),
            path("m4.stl") + ": line 5: unexpected end of file, expected 'vertex' inside loop");
  EXPECT_EQ(error_of(write_text("m5.stl", "hello\n")), path("m5.stl") + ": line 1: expected 'solid', got 'hello'");
  EXPECT_EQ(error_of(write_text("m6.stl",
                                head + "vertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n")),
            path("m6.stl") + ": line 9: unexpected end of file, expected 'facet' or 'endsolid'");
}

TEST_F(StlFile, DegenerateTrianglesRejectedWithIndexOrLine) {
  auto tris = kTris;
  tris[1] = {0.f, 0.f, 0.f, 1.f, 1.f, 1.f, 2.f, 2.f, 2.f};  // collinear: zero area
  const std::string bin = write_text("d.stl", binary_stl("binary", tris, 3));
  EXPECT_EQ(error_of(bin), bin + ": triangle 2: degenerate (zero-area) triangle");
  const std::string ascii =
      write_text("d.stl.txt",
                 "solid x\n"
                 "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
                 "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 0 0\nendloop\nendfacet\n"
                 "endsolid x\n");
  EXPECT_EQ(error_of(ascii), ascii + ": line 9: degenerate (zero-area) triangle");
}
