// The regression corpus of malformed files (tests/corpus/malformed, written by
// tests/corpus/make.py): each is refused by the coreg binary with exit code 2, its exact message,
// and nothing written; the odd-but-valid files of tests/corpus/quirks read right, and every PCD
// file PCL writes (and the real ones in ../shared/datasets/pcl) reads exactly as PCL reads it.
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <utility>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

const std::string kCorpus = std::string(COREG_SOURCE_DIR) + "/tests/corpus";

struct Case {
  Case(std::string f, std::string m, std::string fl = "")
      : file(std::move(f)), message(std::move(m)), flags(std::move(fl)) {}
  std::string file;     ///< in tests/corpus/malformed
  std::string message;  ///< what follows "coreg: error: FILE" on stderr
  std::string flags;    ///< more flags for the command
};

std::ostream& operator<<(std::ostream& o, const Case& c) {
  return o << c.file;
}

// Point files: read as the SOURCE of `coreg register`.
const Case kPointFiles[] = {
    // text
    {"empty.csv", ": the file is empty"},
    {"only-header.csv", ": the file has no data rows"},
    {"not-a-number.csv", ":3: field 'x': 'foo' is not a number"},
    {"out-of-range.csv", ":2: field 'x': '1e400' is out of the range of a double"},
    {"infinite.csv", ":2: field 'y': '-inf' is not a finite number"},
    {"duplicate-ids.csv", ":4: field 'id': id 'P1' appears twice (first on line 2)"},
    {"mixed-delimiters.csv",
     ":3: the row has 1 fields, the header 4: a delimiter too many or too few (or one inside a "
     "field without quotes)"},
    {"short-row.csv",
     ":3: the row has 3 fields, the header 4: a delimiter too many or too few (or one inside a "
     "field without quotes)"},
    {"long-row.csv",
     ":3: the row has 5 fields, the header 4: a delimiter too many or too few (or one inside a "
     "field without quotes)"},
    {"unclosed-quote.csv", ":2: a quote (\") is not closed; fields in quotes end with a quote"},
    {"binary-garbage.csv", ":1: holds a binary byte (0): not a text file"},
    {"all-nan.csv", ": none of the 2 points is finite"},
    {"metres-beyond-double.csv",
     ":2: field 'x': 1e+306 times 1000 is out of the range of a double in mm", "--unit m"},
    // PCD
    {"empty.pcd", ": the file is empty"},
    {"truncated-header.pcd", ":10: the header ends without a DATA line (truncated file?)"},
    {"missing-data-line.pcd",
     ":11: '1.5' is not a PCD header keyword (VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, "
     "VIEWPOINT, POINTS, DATA); the header ends with DATA"},
    {"negative-width.pcd",
     ":7: field 'WIDTH': '-5' is not a count (a whole number from 0 to 4294967295)"},
    {"points-not-width-x-height.pcd", ":10: field 'POINTS': 3 is not WIDTH x HEIGHT = 2 x 1 = 2"},
    {"huge-points-binary.pcd",
     ":11: field 'DATA': the binary data ends after 12 of the 48000000000 bytes that 4000000000 "
     "points of 12 bytes need (truncated file?)"},
    {"huge-points-ascii.pcd",
     ":10: field 'POINTS': 4000000000 rows of 3 values cannot fit in the 24 bytes of data "
     "(truncated file?)"},
    {"ascii-foo-bar-baz.pcd", ":13: field 'x': 'foo' is not a number"},
    {"ascii-1e400.pcd", ":13: field 'x': '1e400' is out of the range of a double"},
    {"ascii-too-few-rows.pcd",
     ": the data ends after 2 points of the 3 the header gives (truncated file?)"},
    {"ascii-too-many-rows.pcd",
     ":13: more rows than the 1 point the header gives (POINTS or WIDTH x HEIGHT is wrong)"},
    {"ascii-short-row.pcd",
     ":13: field 'z': missing: the row has 2 of the 3 values FIELDS and COUNT give"},
    {"ascii-long-row.pcd", ":12: the row has more than the 3 values FIELDS and COUNT give"},
    {"size-count-mismatch.pcd", ":4: field 'SIZE': 2 entries for 3 FIELDS"},
    {"float16.pcd",
     ":4: field 'SIZE': TYPE F with SIZE 2 for field 'y': floating point fields are 4 or 8 bytes"},
    {"unknown-type.pcd", ":5: field 'TYPE': 'D' for field 'z' is not I, U or F"},
    {"count-zero.pcd", ":6: field 'COUNT': 0 for field 'y'"},
    {"no-z.pcd", ":3: field 'FIELDS': the file has no field z"},
    {"duplicate-field.pcd", ":3: field 'FIELDS': field 'x' appears twice"},
    {"unknown-data.pcd", ":11: field 'DATA': 'text' is not ascii, binary or binary_compressed"},
    {"binary-truncated.pcd",
     ":11: field 'DATA': the binary data ends after 20 of the 24 bytes that 2 points of 12 bytes "
     "need (truncated file?)"},
    {"binary-trailing.pcd",
     ":11: field 'DATA': 4 bytes after the last of the 2 points of 12 bytes: the header does not "
     "describe the data"},
    {"compressed-lie.pcd",
     ":11: field 'DATA': a compressed block of 10 bytes cannot unpack to 100663296 (LZF expands at "
     "most 88 times)"},
    {"compressed-corrupt.pcd",
     ":11: field 'DATA': the compressed data is corrupt (LZF gave 0 of 24 bytes)"},
    {"compressed-truncated.pcd",
     ":11: field 'DATA': the compressed block of 60 bytes ends after 6 (truncated file?)"},
    {"binary-garbage.pcd",
     ":1: the header holds a binary byte (0): not a text header, or the file is truncated"},
    {"ply-named-pcd.pcd", ":1: a PLY file named .pcd"},
    // PLY
    {"empty.ply", ": the file is empty"},
    {"not-ply.ply", ":1: not a PLY file: the first line is not 'ply'"},
    {"huge-vertex-count.ply",
     ":4: field 'element': vertex 4294967297 rows of 12 bytes cannot fit in the 24 bytes of data "
     "(truncated file?)"},
    {"huge-vertex-count-ascii.ply",
     ":4: field 'element': vertex 4294967297 rows of 3 values cannot fit in the 24 bytes of data "
     "(truncated file?)"},
    {"list-in-vertex.ply",
     ":8: field 'property': list 'idx' in element vertex: a vertex has fixed-size properties only "
     "(lists belong to faces)"},
    {"binary-truncated.ply",
     ":4: field 'element': vertex 3 rows of 12 bytes cannot fit in the 24 bytes of data "
     "(truncated file?)"},
    {"binary-trailing.ply",
     ": 4 bytes after the last element: the header does not describe the data"},
    {"ascii-foo-bar-baz.ply", ":10: field 'x': 'foo' is not a number"},
    {"ascii-1e400.ply", ":10: field 'y': '1e400' is out of the range of a double"},
    {"ascii-too-few-rows.ply",
     ": the data ends in row 3 of the 3 of element vertex (truncated file?)"},
    {"ascii-too-many-rows.ply",
     ":10: data after the last element (the header's element counts are too small?)"},
    {"missing-end-header.ply", ":7: the header ends without end_header (truncated file?)"},
    {"bad-format.ply",
     ":2: field 'format': expected 'format ascii|binary_little_endian|binary_big_endian 1.0'"},
    {"unknown-type.ply",
     ":6: field 'property': 'float16' is not a PLY type (char, uchar, short, ushort, int, uint, "
     "float, double or int8 ... float64)"},
    {"no-vertex.ply", ": field 'element': the file has no element vertex"},
    {"no-z.ply", ":4: field 'element': element vertex has no property z"},
    {"ascii-two-rows-on-one-line.ply",
     ":9: the row of element vertex has more values than its 3 properties give"},
    {"ascii-row-split-over-lines.ply",
     ":9: field 'z': missing: the row of element vertex ends after 2 values"},
    {"vertical-tab.ply", ":9: holds a binary byte (11): not ASCII data"},
    {"face-list-truncated.ply",
     ": the binary data ends in row 1 of the 1 of element face (truncated file?)"},
};

// Transform files: read as `coreg register --initial`.
const Case kTransformFiles[] = {
    {"empty-transform.txt", ": the file is empty"},
    {"garbage-transform.txt", ":1: field 'value 1': 'hello' is not a number"},
    {"not-rigid.txt",
     ": not a rigid transform: the rotation part is off orthonormal with det +1 by 3 "
     "(tolerance 1e-6)"},
    {"fifteen-numbers.txt",
     ": expected a 4x4 matrix (16 numbers), a 3x4 matrix (12) or X Y Z A B C (6); found 15 "
     "numbers"},
    {"nan-matrix.txt", ":1: field 'value 4': 'nan' is not a finite number"},
    {"krl-1e400.txt", ":1: field 'X': '1e400' is out of the range of a double"},
    {"krl-missing-z.txt", ": field 'Z': missing in the KRL frame"},
    {"krl-unclosed.txt", ": the KRL frame's '{' is not closed by '}'"},
    {"broken.json",
     ": not valid JSON: [json.exception.parse_error.101] parse error at line 1, column 32: "
     "syntax error while parsing array - unexpected end of input; expected ']'"},
    {"number-overflow.json",
     ": not valid JSON: [json.exception.out_of_range.406] number overflow parsing '1e400'"},
    {"matrix-not-numbers.json", ": \"matrix\"[0][3] is not a number"},
};

class Malformed : public test::FolderTest, public ::testing::WithParamInterface<Case> {
 protected:
  // Runs `args` (with FILE copied from the corpus into the folder) and checks exit code 2, the
  // exact message and that the folder holds afterwards just what it held before.
  void expect_refused(const std::string& args) {
    const Case& c = GetParam();
    fs::copy_file(kCorpus + "/malformed/" + c.file, path(c.file));
    write("good.csv", "id,x,y,z\nP1,0,0,0\nP2,100,0,0\nP3,0,100,0\nP4,0,0,100\n");
    std::set<std::string> before;
    for (const auto& e : fs::directory_iterator(dir_)) before.insert(e.path().filename().string());
    const test::Run r = coreg(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err, "coreg: error: " + c.file + c.message + "\n");
    std::set<std::string> after;
    for (const auto& e : fs::directory_iterator(dir_)) after.insert(e.path().filename().string());
    EXPECT_EQ(after, before) << "an output (or a temporary file) was left behind";
  }
};

class MalformedPoints : public Malformed {};
class MalformedTransforms : public Malformed {};

TEST_P(MalformedPoints, RefusedWithExactMessageAndNothingWritten) {
  expect_refused("register " + GetParam().file +
                 " good.csv --json out.json -o out.csv --distances d.csv --matrix m.txt " +
                 GetParam().flags);
}

TEST_P(MalformedTransforms, RefusedWithExactMessageAndNothingWritten) {
  expect_refused("register good.csv good.csv --initial " + GetParam().file +
                 " --json out.json -o out.csv");
}

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  std::string s = info.param.file;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(Corpus, MalformedPoints, ::testing::ValuesIn(kPointFiles), case_name);
INSTANTIATE_TEST_SUITE_P(Corpus, MalformedTransforms, ::testing::ValuesIn(kTransformFiles),
                         case_name);

// Every file of the corpus has its case (a new file without one fails here).
TEST(Corpus, EveryMalformedFileHasACase) {
  std::set<std::string> cased;
  for (const auto& c : kPointFiles) cased.insert(c.file);
  for (const auto& c : kTransformFiles) cased.insert(c.file);
  for (const auto& e : fs::directory_iterator(kCorpus + "/malformed"))
    EXPECT_TRUE(cased.count(e.path().filename().string())) << e.path();
  for (const auto& f : cased) EXPECT_TRUE(fs::exists(kCorpus + "/malformed/" + f)) << f;
}

// Odd but valid files: each holds (1.5, 2.5, 3.5) and (4.5, 5.5, 6.5).
TEST(Corpus, QuirksReadRight) {
  const char* files[] = {"bom-crlf-no-final-newline.csv",
                         "semicolons-decimal-commas.csv",
                         "whitespace-tabs-comments.txt",
                         "crlf-header.pcd",
                         "nan-rows.pcd",
                         "big-endian-doubles-with-faces.ply",
                         "faces-before-vertices.ply"};
  for (const char* f : files) {
    PointReadOptions o;
    o.drop_nonfinite = true;
    const PointSet s = read_points(kCorpus + "/quirks/" + f, o);
    ASSERT_EQ(s.size(), 2u) << f;
    EXPECT_EQ(s.xyz.col(0), Eigen::Vector3d(1.5, 2.5, 3.5)) << f;
    EXPECT_EQ(s.xyz.col(1), Eigen::Vector3d(4.5, 5.5, 6.5)) << f;
  }
  PointReadOptions o;
  o.drop_nonfinite = true;
  EXPECT_EQ(read_points(kCorpus + "/quirks/nan-rows.pcd", o).nonfinite_removed, 1u);
  EXPECT_EQ(read_points(kCorpus + "/quirks/nan-rows.pcd", o).lines,
            (std::vector<std::uint32_t>{12, 14}));
  const auto bom = read_points(kCorpus + "/quirks/bom-crlf-no-final-newline.csv", {});
  EXPECT_EQ(bom.ids, (std::vector<std::string>{"P1", "P2"}));
}

// coreg's doubles as PCL's floats: binary floats widen exactly (so they must come back exactly);
// ASCII text coreg reads as double, PCL as float, so the double rounds to PCL's float.
Eigen::Vector3f as_pcl(const Eigen::Vector3d& v, bool ascii) {
  const Eigen::Vector3f f = v.cast<float>();
  if (!ascii && f.cast<double>() != v) return Eigen::Vector3f::Constant(std::nanf(""));
  return f;
}

// The reference: PCL's own reader on the files PCL's own writers make, in every encoding, with
// fields coreg skips (rgb, intensity, curvature), normals and NaN points. Exact equality.
class AgainstPcl : public test::FolderTest {};

TEST_F(AgainstPcl, EveryPclEncodingReadsAsPclReadsIt) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-5000.f, 5000.f);
  pcl::PointCloud<pcl::PointXYZRGBNormal> c;
  for (int i = 0; i < 1000; ++i) {
    pcl::PointXYZRGBNormal p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = i % 97 == 5 ? std::nanf("") : u(rng);
    p.normal_x = u(rng) / 5000.f;
    p.normal_y = u(rng) / 5000.f;
    p.normal_z = u(rng) / 5000.f;
    p.rgb = u(rng);
    p.curvature = u(rng);
    c.push_back(p);
  }
  c.is_dense = false;
  pcl::io::savePCDFileASCII(path("a.pcd"), c);
  pcl::io::savePCDFileBinary(path("b.pcd"), c);
  pcl::io::savePCDFileBinaryCompressed(path("c.pcd"), c);
  pcl::io::savePLYFileASCII(path("a.ply"), c);
  pcl::io::savePLYFileBinary(path("b.ply"), c);
  for (const char* f : {"a.pcd", "b.pcd", "c.pcd", "a.ply", "b.ply"}) {
    pcl::PointCloud<pcl::PointXYZRGBNormal> ref;
    const bool ply = std::string(f).find(".ply") != std::string::npos;
    const bool ascii = f[0] == 'a';
    ASSERT_EQ(ply ? pcl::io::loadPLYFile(path(f), ref) : pcl::io::loadPCDFile(path(f), ref), 0)
        << f;
    PointReadOptions o;
    o.drop_nonfinite = true;
    const PointSet s = read_points(path(f), o);
    std::size_t k = 0, nan = 0;
    for (const auto& p : ref) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        ++nan;
        continue;
      }
      ASSERT_LT(k, s.size()) << f;
      ASSERT_TRUE(s.has_normals()) << f;
      const auto i = static_cast<Eigen::Index>(k);
      EXPECT_EQ(as_pcl(s.xyz.col(i), ascii), Eigen::Vector3f(p.x, p.y, p.z)) << f << " " << k;
      EXPECT_EQ(as_pcl(s.normals.col(i), ascii),
                Eigen::Vector3f(p.normal_x, p.normal_y, p.normal_z))
          << f << " " << k;
      ++k;
    }
    EXPECT_EQ(k, s.size()) << f;
    EXPECT_EQ(nan, s.nonfinite_removed) << f;
    EXPECT_EQ(nan, 11u) << f;
  }
}

TEST(SharedDatasets, PclTestCloudsReadAsPclReadsThem) {
  const std::string dir = std::string(COREG_SHARED_DATASETS) + "/pcl";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " is missing: PCL's test clouds are not here";
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".pcd") continue;
    pcl::PointCloud<pcl::PointXYZ> ref;
    ASSERT_EQ(pcl::io::loadPCDFile(e.path().string(), ref), 0) << e.path();
    PointReadOptions o;
    o.drop_nonfinite = true;
    const PointSet s = read_points(e.path().string(), o);
    std::size_t k = 0;
    for (const auto& p : ref) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      ASSERT_LT(k, s.size());
      ASSERT_EQ(as_pcl(s.xyz.col(static_cast<Eigen::Index>(k)), true),
                Eigen::Vector3f(p.x, p.y, p.z))
          << e.path() << " point " << k;
      ++k;
    }
    EXPECT_EQ(k, s.size()) << e.path();
    EXPECT_EQ(ref.size(), s.size() + s.nonfinite_removed) << e.path();
    ++files;
  }
  EXPECT_EQ(files, 9u);
}

}  // namespace
}  // namespace coreg
