// Reading point files in the forms trackers and tools write, and transforms in every form.
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <sys/mman.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "../io/src/pcd_header.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/id_index.hpp"
#include "coreg/core/id_list.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "support/mappings.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("coreg_io_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::string error_of(const std::string& path, const PointReadOptions& o = {}) {
    try {
      read_points(path, o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  }
  fs::path dir_;
};

TEST_F(Files, CsvWithHeaderIdsAndComments) {
  const auto p = write(
      "a.csv", "# exported by a tracker\nid,x,y,z\nP1,1.5,-2,3e2\n\n# mid comment\nP2,4,5,6\n");
  const PointSet s = read_points(p, {});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.ids, (std::vector<std::string>{"P1", "P2"}));
  EXPECT_EQ(s.xyz.col(0), Eigen::Vector3d(1.5, -2, 300));
  EXPECT_EQ(s.lines, (std::vector<std::uint32_t>{3, 6}));
  // A UTF-8 byte-order mark (as spreadsheet exports write) is not part of the first header name.
  const auto bom = write("bom.csv", "\xEF\xBB\xBFid,x,y,z\nP1,1,2,3\n");
  EXPECT_EQ(read_points(bom, {}).ids, (std::vector<std::string>{"P1"}));
}

TEST_F(Files, SemicolonsDecimalCommasCrlfAndColumnsByName) {
  const auto p =
      write("b.csv",
            "Timestamp;Goal x;Goal y;Goal z;measurement_x;measurement_y;measurement_z\r\n"
            "1;0,365141;-0,000212669;1,4273;2361,9831;-1368,5474;119,39713\r\n"
            "2;0,8;0,6;0,9;1685,2797;-1665,3456;-415,81103\r\n");
  PointReadOptions o;
  o.columns = {"Goal x", "Goal y", "goal z"};
  o.id_column = "Timestamp";
  o.unit_to_mm = 1000;
  const PointSet d = read_points(p, o);
  EXPECT_EQ(d.ids, (std::vector<std::string>{"1", "2"}));
  EXPECT_DOUBLE_EQ(d.xyz(0, 0), 365.141);
  EXPECT_DOUBLE_EQ(d.xyz(1, 0), -0.212669);
  EXPECT_DOUBLE_EQ(d.xyz(2, 1), 900);
  // "_x" suffix columns are found without --columns when they are the only candidates...
  o = {};
  o.columns = {"5", "6", "7"};  // 1-based indices
  o.id_column = "none";
  const PointSet m = read_points(p, o);
  EXPECT_FALSE(m.has_ids());
  EXPECT_DOUBLE_EQ(m.xyz(0, 1), 1685.2797);
  // ... and two candidates for x are an error that names both.
  EXPECT_EQ(
      error_of(p),
      p + ": columns 'Goal x' (2), 'measurement_x' (5) all look like x; choose with --columns");
}

TEST_F(Files, TabsBlanksAndHeaderlessFiles) {
  const auto t = write("t.tsv", "id\tx\ty\tz\nA\t1\t2\t3\n");
  EXPECT_EQ(read_points(t, {}).xyz.col(0), Eigen::Vector3d(1, 2, 3));
  const auto w = write("w.txt", "  1.0   2.0 3.0\n4 5 6\n");
  const PointSet s = read_points(w, {});
  EXPECT_FALSE(s.has_ids());
  EXPECT_EQ(s.xyz.col(1), Eigen::Vector3d(4, 5, 6));
  const auto four = write("f.txt", "7 1 2 3\n8 4 5 6\n");
  EXPECT_EQ(read_points(four, {}).ids, (std::vector<std::string>{"7", "8"}));
  const auto tab_comma = write("tc.tsv", "x\ty\tz\n1,5\t2,25\t-3,125\n");
  EXPECT_EQ(read_points(tab_comma, {}).xyz.col(0), Eigen::Vector3d(1.5, 2.25, -3.125));
}

TEST_F(Files, ErrorsNameFileLineAndField) {
  const auto bad = write("bad.csv", "id,x,y,z\nP1,1,2,3\nP2,1,abc,3\n");
  EXPECT_EQ(error_of(bad), bad + ":3: field 'y': 'abc' is not a number");
  const auto nan = write("nan.csv", "id,x,y,z\nP1,nan,2,3\n");
  EXPECT_EQ(error_of(nan), nan + ":2: field 'x': 'nan' is not a finite number");
  const auto inf = write("inf.csv", "id,x,y,z\nP1,1,-inf,3\n");
  EXPECT_EQ(error_of(inf), inf + ":2: field 'y': '-inf' is not a finite number");
  const auto shortrow = write("short.csv", "id,x,y,z\nP1,1,2\n");
  const std::string shifted =
      ": the row has 3 fields, the header 4: a delimiter too many or too few (or one inside a "
      "field without quotes)";
  EXPECT_EQ(error_of(shortrow), shortrow + ":2" + shifted);
  // A field too many would shift every column after it: refused, on the fast path (a later
  // row) as on the general one.
  const auto longrow = write("long.csv", "id,x,y,z\nP1,1,2,3\nP2,1,7,2,3\nP3,1,2,3\n");
  EXPECT_EQ(error_of(longrow),
            longrow +
                ":3: the row has 5 fields, the header 4: a delimiter too many or too few "
                "(or one inside a field without quotes)");
  const auto blanks = write("blanks.txt", "1 2 3\n4 5 6 7\n");
  EXPECT_EQ(error_of(blanks),
            blanks +
                ":2: the row has 4 fields, the first row 3: a delimiter too many or too "
                "few (or one inside a field without quotes)");
  // A column beyond every row is named as such.
  PointReadOptions far;
  far.columns = {"2", "3", "9"};
  EXPECT_EQ(error_of(bad, far),
            bad + ":2: field 'z': missing: the row has 4 fields, column 9 is needed");
  const auto empty = write("empty.csv", "");
  EXPECT_EQ(error_of(empty), empty + ": the file is empty");
  const auto only_header = write("h.csv", "# nothing measured\nid,x,y,z\n");
  EXPECT_EQ(error_of(only_header), only_header + ": the file has no data rows");
  const auto dup = write("dup.csv", "id,x,y,z\nP1,1,2,3\nP1,4,5,6\n");
  EXPECT_EQ(error_of(dup), dup + ":3: field 'id': id 'P1' appears twice (first on line 2)");
  const auto nox = write("nox.csv", "id,a,b,c\nP1,1,2,3\n");
  EXPECT_EQ(error_of(nox), nox + ": no column named x in the header; choose with --columns");
  PointReadOptions o;
  o.columns = {"x", "y", "w"};
  const auto ok = write("ok.csv", "id,x,y,z\nP1,1,2,3\n");
  EXPECT_EQ(error_of(ok, o),
            ok + ": --columns: no column named 'w'; the header has 'id', 'x', 'y', 'z'");
  EXPECT_EQ(error_of((dir_ / "missing.csv").string()),
            (dir_ / "missing.csv").string() + ": cannot open the file");
}

TEST_F(Files, PcdInEveryEncodingAndPly) {
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back({1.25f, -2.5f, 3.0f});
  c.push_back({4.0f, 5.5f, -6.75f});
  const std::string base = (dir_ / "c").string();
  pcl::io::savePCDFileASCII(base + "_ascii.pcd", c);
  pcl::io::savePCDFileBinary(base + "_bin.pcd", c);
  pcl::io::savePCDFileBinaryCompressed(base + "_cmp.pcd", c);
  pcl::io::savePLYFileASCII(base + "_ascii.ply", c);
  pcl::io::savePLYFileBinary(base + "_bin.ply", c);
  for (const char* f : {"_ascii.pcd", "_bin.pcd", "_cmp.pcd", "_ascii.ply", "_bin.ply"}) {
    const PointSet s = read_points(base + f, {});
    ASSERT_EQ(s.size(), 2u) << f;
    EXPECT_EQ(s.xyz.col(0), Eigen::Vector3d(1.25, -2.5, 3.0)) << f;
    EXPECT_EQ(s.xyz.col(1), Eigen::Vector3d(4.0, 5.5, -6.75)) << f;
  }
  PointReadOptions m;
  m.unit_to_mm = 1000;
  EXPECT_DOUBLE_EQ(read_points(base + "_bin.pcd", m).xyz(0, 0), 1250.0);
  c.push_back({std::nanf(""), 0.f, 0.f});
  c.is_dense = false;
  pcl::io::savePCDFileBinary(base + "_nan.pcd", c);
  EXPECT_EQ(error_of(base + "_nan.pcd"), base + "_nan.pcd: field 'x': point 3 is not finite (nan)");
  const auto empty = write("e.pcd", "");
  EXPECT_EQ(error_of(empty), empty + ": the file is empty");
}

// The scanner reads in 64 KiB blocks: rows that straddle a block's end, a line longer than a
// block and a last line without a newline come out as a plain split of the whole text gives them.
TEST_F(Files, RowsAcrossReadBlocksAreWhole) {
  std::string text = "id,x,y,z\n";
  std::vector<std::array<std::string, 4>> expected;
  std::mt19937_64 g(11);
  for (int i = 0; i < 60000; ++i) {
    // A long id now and then, so that the block ends fall inside rows of every kind.
    std::string id = "P" + std::to_string(i);
    if (i == 30000) id += std::string(1500000, 'x');
    if (i % 977 == 0) id += std::string(static_cast<std::size_t>(g() % 300), 'y');
    const std::array<std::string, 4> row{id, std::to_string(i) + ".25", std::to_string(-i),
                                         std::to_string(g() % 1000) + ".5"};
    text += row[0] + "," + row[1] + "," + row[2] + "," + row[3] + (i + 1 < 60000 ? "\n" : "");
    expected.push_back(row);
  }
  ASSERT_GT(text.size(), std::size_t{3} << 20);
  const TextTable t = read_text_table(write("blocks.csv", text), {});
  ASSERT_EQ(t.rows.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    ASSERT_EQ(t.rows[i].line, i + 2);
    ASSERT_EQ(t.rows[i].fields.size(), 4u) << "row " << i;
    for (std::size_t k = 0; k < 4; ++k) ASSERT_EQ(t.rows[i].fields[k], expected[i][k]) << i;
  }
  const PointSet ps = read_points((dir_ / "blocks.csv").string(), {});
  ASSERT_EQ(ps.size(), expected.size());
  EXPECT_EQ(ps.ids[30000].size(), 1500006u);
  EXPECT_EQ(ps.xyz(0, 59999), 59999.25);
  EXPECT_EQ(ps.lines.back(), 60001u);
}

// The one-pass reading of common rows against the general path on every row: random files
// with rows of every kind (clean ones, and blanks around fields, signs, "nan", "inf", 1e400,
// decimal commas, quotes, comments, missing, extra and empty fields, CR, control bytes,
// duplicate ids) in every delimiter, with and without header, ids and unit, and the same files
// read in parts on several threads: the same points, ids, lines and counts to the bit, or the
// same error.
TEST_F(Files, FastRowsReadAsTheGeneralPathReads) {
  std::mt19937_64 g(2026);
  const std::vector<std::string> odd = {
      " 1.5", "1.5 ", "+2",  "nan", "-NaN",   "inf", "1e400", "1,5", "\"3\"", "",      "1.5e",
      "0x10", "1\t",  "\t2", "4 5", "1e-400", "-0",  ".5",    "5.",  "1e5",   "1\x01", "#7"};
  int errors = 0, files = 0;
  for (int f = 0; f < 400; ++f) {
    const char delim = ",;\t "[g() % 4];
    const bool header = g() % 2;
    const int layout = static_cast<int>(g() % 3);  // id,x,y,z | x,y,z | z,extra,id,y,x
    std::vector<std::string> names = layout == 0 ? std::vector<std::string>{"id", "x", "y", "z"}
                                     : layout == 1
                                         ? std::vector<std::string>{"x", "y", "z"}
                                         : std::vector<std::string>{"z", "w", "id", "y", "x"};
    const std::string d(1, delim);
    std::string text;
    if (header) {
      for (std::size_t k = 0; k < names.size(); ++k) text += (k ? d : "") + names[k];
      text += "\n";
    }
    const int rows = 1 + static_cast<int>(g() % (f % 4 == 0 ? 60 : 12));
    for (int r = 0; r < rows; ++r) {
      std::vector<std::string> fields;
      for (const auto& nm : names) {
        if (nm == "id")
          fields.push_back("P" + std::to_string(g() % 40));
        else if (nm == "w")
          fields.push_back(g() % 2 ? "w" : "");
        else
          fields.push_back(std::to_string(static_cast<int>(g() % 2000) - 1000) + "." +
                           std::to_string(g() % 10000));
      }
      const unsigned kind = static_cast<unsigned>(g() % 10);
      if (kind == 0) fields[g() % fields.size()] = odd[g() % odd.size()];
      if (kind == 1) fields.pop_back();
      if (kind == 2) fields.push_back(g() % 2 ? "9" : " x ");
      std::string line;
      for (std::size_t k = 0; k < fields.size(); ++k) line += (k ? d : "") + fields[k];
      if (kind == 3) line = (g() % 2 ? "# " : "  ") + line;
      if (kind == 4) line += "\r";
      if (kind == 5) line = g() % 2 ? "" : "   ";
      if (kind == 6) line = " " + line + " ";
      text += line + (r + 1 < rows || g() % 2 ? "\n" : "");
    }
    const std::string path = write("f" + std::to_string(f) + ".csv", text);
    PointReadOptions fast, general;
    fast.unit_to_mm = general.unit_to_mm = g() % 4 == 0 ? 1000.0 : 1.0;
    fast.drop_nonfinite = general.drop_nonfinite = g() % 2;
    if (layout == 2 && !header) fast.columns = general.columns = {"5", "4", "1"};
    if (layout == 2 && !header) fast.id_column = general.id_column = "3";
    general.fast_rows = false;
    general.threads = fast.threads = 1;
    // The same file in parts of a few bytes on 2 to 5 threads: parts that start on any line,
    // rows of every kind at their starts, parts without a row.
    PointReadOptions parts = fast;
    parts.threads = 2 + g() % 4;
    parts.part_bytes = 1 + g() % 24;
    std::string e_fast, e_general, e_parts;
    PointSet a, b, c;
    try {
      a = read_points(path, fast);
    } catch (const InputError& e) {
      e_fast = e.what();
    }
    try {
      b = read_points(path, general);
    } catch (const InputError& e) {
      e_general = e.what();
    }
    try {
      c = read_points(path, parts);
    } catch (const InputError& e) {
      e_parts = e.what();
    }
    ++files;
    ASSERT_EQ(e_fast, e_general) << text;
    ASSERT_EQ(e_parts, e_general) << text;
    if (!e_fast.empty()) {
      ++errors;
      continue;
    }
    for (const PointSet* x : {&a, &c}) {
      ASSERT_EQ(x->size(), b.size()) << text;
      for (Eigen::Index i = 0; i < b.xyz.cols(); ++i)
        for (Eigen::Index k = 0; k < 3; ++k)
          ASSERT_EQ(std::memcmp(&x->xyz(k, i), &b.xyz(k, i), sizeof(double)), 0) << text;
      EXPECT_EQ(x->ids, b.ids) << text;
      EXPECT_EQ(x->lines, b.lines) << text;
      EXPECT_EQ(x->nonfinite_removed, b.nonfinite_removed) << text;
    }
  }
  // Both outcomes are exercised.
  EXPECT_GT(errors, files / 5);
  EXPECT_LT(errors, files * 4 / 5);
}

// IdList against the std::vector<std::string> it replaces: the same ids in the same order, empty
// and long ids (past std::string's 15 in-place characters) included, and its size in bytes.
TEST(IdList, HoldsWhatAVectorOfStringsHolds) {
  std::mt19937_64 g(7);
  std::vector<std::string> ids;
  IdList list;
  std::size_t chars = 0;
  for (std::size_t i = 0; i < 3000; ++i) {
    std::string id(g() % 40, 'a');
    for (char& c : id) c = static_cast<char>('!' + g() % 94);
    chars += id.size();
    ids.push_back(id);
    list.push_back(id);
  }
  ASSERT_EQ(list.size(), ids.size());
  EXPECT_EQ(list.chars(), chars);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(list[i], ids[i]) << i;
  EXPECT_EQ(list.to_strings(), ids);
  EXPECT_TRUE(list == ids);
  EXPECT_EQ(IdList(ids), list);
  std::size_t i = 0;
  for (std::string_view id : list) EXPECT_EQ(id, ids[i++]);
  EXPECT_EQ(i, ids.size());
  EXPECT_EQ(std::distance(list.begin(), list.end()), static_cast<std::ptrdiff_t>(ids.size()));
  EXPECT_TRUE(IdList().empty());
  EXPECT_TRUE((IdList{"a", "", "bc"} == std::vector<std::string>{"a", "", "bc"}));
  EXPECT_FALSE((IdList{"ab", "c"} == IdList{"a", "bc"}));
  EXPECT_TRUE(list.fits(IdList::max_chars - list.chars()));
  EXPECT_FALSE(list.fits(IdList::max_chars - list.chars() + 1));
}

// IdIndex against std::map: every lookup, and the duplicate a reader reports (the one whose
// second copy comes first), on ids with many near-equal spellings.
TEST(IdIndex, FindsWhatAMapFindsAndTheFirstDuplicate) {
  std::mt19937_64 g(12);
  for (const std::size_t n : {0, 1, 7, 5000}) {
    std::vector<std::string> ids;
    for (std::size_t i = 0; i < n; ++i) ids.push_back("p" + std::to_string(g() % (3 * n + 1)));
    std::map<std::string, std::size_t> first;
    std::pair<std::size_t, std::size_t> dup{IdIndex::npos, IdIndex::npos};
    for (std::size_t j = 0; j < n; ++j) {
      const auto [it, fresh] = first.emplace(ids[j], j);
      if (!fresh && dup.second == IdIndex::npos) dup = {it->second, j};
    }
    const IdList list(ids);
    const IdIndex index(list);
    EXPECT_EQ(index.duplicate(), dup) << "n=" << n;
    EXPECT_EQ(first_duplicate(list), dup) << "n=" << n;
    // Plain numbers (the table indexed by the number), and with one spelled "0..." (the index).
    std::vector<std::string> numbers;
    for (const auto& id : ids) numbers.push_back(id.substr(1));
    EXPECT_EQ(first_duplicate(IdList(numbers)), dup) << "n=" << n;
    if (n > 0) {
      numbers.push_back("0" + numbers[0]);
      EXPECT_EQ(first_duplicate(IdList(numbers)), dup) << "n=" << n;
    }
    std::vector<std::uint32_t> values;
    EXPECT_EQ(numeric_ids(IdList(numbers), values), n == 0);
    EXPECT_TRUE(numeric_ids(IdList{"0", "12", "999999999"}, values));
    EXPECT_EQ(values, (std::vector<std::uint32_t>{0, 12, 999999999}));
    EXPECT_FALSE(numeric_ids(IdList{"1000000000"}, values));  // 10 digits: may not fit
    EXPECT_FALSE(numeric_ids(IdList{"+1"}, values));
    EXPECT_FALSE(numeric_ids(IdList{""}, values));
    IdList queries;
    for (std::size_t q = 0; q < 3 * n + 5; ++q) {
      const std::string id = "p" + std::to_string(q);
      queries.push_back(id);
      const auto it = first.find(id);
      EXPECT_EQ(index.find(id), it == first.end() ? IdIndex::npos : it->second) << id;
    }
    // The batched lookup answers every key as find() does, in order.
    std::size_t next = 0;
    index.find_each(queries, [&](std::size_t i, std::size_t j) {
      EXPECT_EQ(i, next++);
      EXPECT_EQ(j, index.find(queries[i])) << queries[i];
    });
    EXPECT_EQ(next, queries.size());
  }
}

// coreg writes its binary PCD header itself (coreg_io does not link PCL); byte for byte PCL's.
TEST(PcdHeader, IsPclsOwn) {
  for (const bool normals : {false, true})
    for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{4294967295u}}) {
      pcl::PCLPointCloud2 cloud;
      for (const char* name : {"x", "y", "z", "normal_x", "normal_y", "normal_z"}) {
        if (!normals && cloud.fields.size() == 3) break;
        pcl::PCLPointField f;
        f.name = name;
        f.offset = static_cast<pcl::uindex_t>(8 * cloud.fields.size());
        f.datatype = pcl::PCLPointField::FLOAT64;
        f.count = 1;
        cloud.fields.push_back(f);
      }
      cloud.width = static_cast<pcl::uindex_t>(n);
      cloud.height = 1;
      cloud.point_step = static_cast<pcl::uindex_t>(8 * cloud.fields.size());
      cloud.row_step = static_cast<pcl::uindex_t>(cloud.point_step * n);
      cloud.is_dense = true;
      const std::string pcl = pcl::PCDWriter().generateHeaderBinary(
                                  cloud, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity()) +
                              "DATA binary\n";
      EXPECT_EQ(detail::pcd_header_double(n, normals), pcl) << n << " " << normals;
    }
}

TEST(Pose, AnglesFollowConventions) {
  // r = (alpha, beta, gamma): R = Rz(gamma) Ry(beta) Rx(alpha).
  const Eigen::Matrix3d Rz90 = rotation_from_deg({0, 0, 90});
  EXPECT_TRUE(Rz90.isApprox((Eigen::Matrix3d() << 0, -1, 0, 1, 0, 0, 0, 0, 1).finished(), 1e-15));
  const Eigen::Matrix3d R = rotation_from_deg({10, 20, 30});
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(30 * test::kPi / 180, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(20 * test::kPi / 180, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(10 * test::kPi / 180, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_TRUE(R.isApprox(expected, 1e-15));
  std::mt19937_64 g(5);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d a(test::uniform(g, -180, 180), test::uniform(g, -89.9, 89.9),
                            test::uniform(g, -180, 180));
    EXPECT_LT((rotation_to_deg(rotation_from_deg(a)) - a).cwiseAbs().maxCoeff(), 1e-9)
        << a.transpose();
  }
  // Gimbal lock keeps the rotation, not the angles.
  for (const double beta : {90.0, -90.0}) {
    const Eigen::Matrix3d L = rotation_from_deg({25, beta, 40});
    EXPECT_TRUE(rotation_from_deg(rotation_to_deg(L)).isApprox(L, 1e-12));
  }
  // KUKA: A = gamma, B = beta, C = alpha.
  Eigen::Matrix<double, 6, 1> k;
  k << 1, 2, 3, 30, 20, 10;
  const Eigen::Isometry3d T = pose_from_kuka(k);
  EXPECT_TRUE(T.linear().isApprox(R, 1e-15));
  EXPECT_LT((pose_to_kuka(T) - k).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(Files, TransformsInEveryForm) {
  const Eigen::Isometry3d T = pose_from_deg({3.18, -1319.28, 0.17}, {0.0, 0.01, 0.26});
  const auto json = write("t.json", transform_to_json(T).dump());
  EXPECT_TRUE(test::near_transform(read_transform(json), T, 1e-15, 1e-12));
  const auto angles =
      write("a.json", R"({"translation_mm":[3.18,-1319.28,0.17],"rotation_deg":[0.0,0.01,0.26]})");
  EXPECT_TRUE(test::near_transform(read_transform(angles), T, 1e-15, 1e-12));
  const auto wrapped = write(
      "w.json",
      R"({"S_T_B_T":{"translation_mm":[3.18,-1319.28,0.17],"rotation_deg":[0.0,0.01,0.26]}})");
  EXPECT_TRUE(test::near_transform(read_transform(wrapped), T, 1e-15, 1e-12));
  std::ostringstream m;
  m.precision(17);
  m << T.matrix() << "\n";
  const auto mat = write("m.txt", m.str());
  EXPECT_TRUE(test::near_transform(read_transform(mat), T, 1e-15, 1e-12));
  const auto kuka = write("k.txt", "3.18 -1319.28 0.17 0.26 0.01 0.0\n");
  EXPECT_TRUE(test::near_transform(read_transform(kuka), T, 1e-15, 1e-12));
  const auto krl = write("k.src", "{X 3.18, Y -1319.28, Z 0.17, A 0.26, B 0.01, C 0.0}\n");
  EXPECT_TRUE(test::near_transform(read_transform(krl), T, 1e-15, 1e-12));
  auto err = [](const std::string& p) -> std::string {
    try {
      read_transform(p);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  const auto scaled = write("s.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_EQ(err(scaled), scaled +
                             ": not a rigid transform: the rotation part is off orthonormal with "
                             "det +1 by 3 (tolerance 1e-6)");
  const auto mirror = write("r.txt", "-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_EQ(err(mirror), mirror +
                             ": not a rigid transform: the rotation part is off orthonormal with "
                             "det +1 by 2 (tolerance 1e-6)");
  const auto five = write("f.txt", "1 2 3 4 5\n");
  EXPECT_EQ(err(five), five +
                           ": expected a 4x4 matrix (16 numbers), a 3x4 matrix (12) or X Y Z A B C "
                           "(6); found 5 numbers");
  const auto word = write("x.txt", "1 2 three 4 5 6\n");
  EXPECT_EQ(err(word), word + ":1: field 'value 3': 'three' is not a number");
  const auto disagree = write(
      "d.json",
      R"({"translation_mm":[0,0,0],"rotation_deg":[0,0,0],"matrix":[[1,0,0,1],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})");
  EXPECT_EQ(err(disagree),
            disagree + ": \"matrix\" and \"translation_mm\"/\"rotation_deg\" disagree by 1");
}

TEST_F(Files, AtomicWritesLeaveNoPartialFile) {
  const std::string p = (dir_ / "out.txt").string();
  write_file_atomic(p, [](std::ostream& o) { o << "first\n"; });
  EXPECT_THROW(write_file_atomic(p,
                                 [](std::ostream& o) {
                                   o << "half";
                                   throw InputError("interrupted");
                                 }),
               InputError);
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "first");  // the old file is still there, whole
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}),
            1);  // no temp file
  EXPECT_THROW(check_not_an_input(p, {p}, "--json"), InputError);
}

// A text field goes in quotes exactly when a reader would split or drop it otherwise, and every
// field written reads back as itself (RFC 4180: a quote doubled inside quotes).
TEST_F(Files, TextFieldsAreQuotedAndReadBack) {
  EXPECT_EQ(csv_field("P001"), "P001");
  EXPECT_EQ(csv_field("a b"), "a b");
  EXPECT_EQ(csv_field("P,1"), "\"P,1\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("#1"), "\"#1\"");
  EXPECT_EQ(csv_field(" x"), "\" x\"");
  EXPECT_EQ(csv_field(""), "\"\"");
  EXPECT_THROW(csv_field("a\nb"), InputError);
  const std::vector<std::string> ids = {"P,1", "say \"hi\"", "#1", " x ", "a;b", "\"", "t\tu"};
  std::string text = "id,x,y,z\n";
  for (std::size_t i = 0; i < ids.size(); ++i)
    text += csv_field(ids[i]) + "," + std::to_string(i) + ",0,0\n";
  const std::string f = write("quoted.csv", text);
  const PointSet p = read_points(f, {});
  ASSERT_EQ(p.size(), ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ(std::string(p.ids[i]), ids[i]);
    EXPECT_EQ(p.xyz(0, static_cast<Eigen::Index>(i)), static_cast<double>(i));
  }
  const TextTable t = read_text_table(f, {});
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(t.rows[i].fields[0], ids[i]);
}

// Every file of a transaction appears at its commit, none without it; a transaction opened
// inside another joins it; a staged folder replaces its target whole.
TEST_F(Files, ATransactionPutsEveryOutputInPlaceAtItsCommit) {
  const std::string a = (dir_ / "a.txt").string(), b = (dir_ / "b.txt").string();
  write_file_atomic(a, [](std::ostream& o) { o << "earlier a\n"; });
  auto text = [](const std::string& f) {
    std::ifstream in(f);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  {
    OutputTransaction outputs;
    write_file_atomic(a, [](std::ostream& o) { o << "new a\n"; });
    write_file_atomic(b, [](std::ostream& o) { o << "new b\n"; });
    EXPECT_EQ(text(a), "earlier a\n");  // staged, not yet in place
    EXPECT_FALSE(fs::exists(b));
  }  // no commit: an exception on the way
  EXPECT_EQ(text(a), "earlier a\n");
  EXPECT_FALSE(fs::exists(b));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}), 1);
  {
    OutputTransaction outputs;
    {
      OutputTransaction inner;  // joins: its commit leaves the outer one to put files in place
      write_file_atomic(b, [](std::ostream& o) { o << "new b\n"; });
      inner.commit();
    }
    EXPECT_FALSE(fs::exists(b));
    write_file_atomic(a, [](std::ostream& o) { o << "new a\n"; });
    outputs.commit();
  }
  EXPECT_EQ(text(a), "new a\n");
  EXPECT_EQ(text(b), "new b\n");
  const fs::path folder = dir_ / "maps";
  fs::create_directories(folder / "own");
  write_file_atomic((folder / "map_old.png").string(), [](std::ostream& o) { o << "old\n"; });
  write_file_atomic((folder / "own" / "x").string(), [](std::ostream& o) { o << "x\n"; });
  {
    OutputTransaction outputs;
    const fs::path staging = stage_folder(folder.string(), {"map_*.png"}, "-o");
    EXPECT_EQ(staging.parent_path(), fs::weakly_canonical(dir_));
    write_file_atomic((staging / "map_new.png").string(), [](std::ostream& o) { o << "new\n"; });
    EXPECT_TRUE(fs::exists(folder / "map_old.png"));
    outputs.commit();
    EXPECT_FALSE(fs::exists(staging));
  }
  EXPECT_FALSE(fs::exists(folder / "map_old.png"));  // an earlier output
  EXPECT_EQ(text((folder / "map_new.png").string()), "new\n");
  EXPECT_EQ(text((folder / "own" / "x").string()), "x\n");  // the folder's other files stay
  EXPECT_THROW(stage_folder(folder.string(), {}, "-o"), std::logic_error);  // no transaction
}

}  // namespace
}  // namespace coreg

namespace {

using coreg::test::has_flag;
using coreg::test::vm_flags_at;

}  // namespace

// The advice reaches the kernel: the mapping holding a large buffer is marked "hg" (madvise
// MADV_HUGEPAGE) and keeps the buffer's bytes; a buffer under 2 MiB is left as it was.
TEST(Memory, LargeBuffersAskForHugePages) {
  if (!std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled") ||
      !std::filesystem::exists("/proc/self/smaps"))
    GTEST_SKIP() << "this kernel has no transparent huge pages (or no /proc/self/smaps)";
  std::vector<std::uint32_t> big;
  coreg::reserve_huge(big, std::size_t{4} << 20);  // 16 MiB
  ASSERT_GE(big.capacity(), std::size_t{4} << 20);
  const std::string before = vm_flags_at(big.data() + (std::size_t{2} << 20));
  ASSERT_FALSE(before.empty());
  EXPECT_TRUE(has_flag(before, "hg")) << before;
  for (std::uint32_t i = 0; i < (std::uint32_t{4} << 20); ++i) big.push_back(i * 2654435761u);
  for (std::uint32_t i = 0; i < (std::uint32_t{4} << 20); i += 4099)
    ASSERT_EQ(big[i], i * 2654435761u);
  // A second reserve of a vector with room already changes nothing (its pages may be in use).
  const auto* data = big.data();
  coreg::reserve_huge(big, 1000);
  EXPECT_EQ(big.data(), data);

  // Its own mapping, so that no earlier advice to a heap it might share can show.
  const std::size_t small = std::size_t{1} << 20;
  void* m = mmap(nullptr, small, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(m, MAP_FAILED);
  std::memset(m, 'x', small);
  coreg::prefer_huge_pages(m, small);
  EXPECT_FALSE(has_flag(vm_flags_at(static_cast<char*>(m) + small / 2), "hg"));
  EXPECT_EQ(std::count(static_cast<char*>(m), static_cast<char*>(m) + small, 'x'),
            static_cast<std::ptrdiff_t>(small));
  munmap(m, small);
  coreg::prefer_huge_pages(nullptr, std::size_t{1} << 30);  // nothing to advise
}

#if defined(__GLIBC__)
// AddressSanitizer's allocator stands in for glibc's (GCC says so by __SANITIZE_ADDRESS__, clang
// by __has_feature).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kGlibcMalloc = false;
#elif defined(__has_feature)
constexpr bool kGlibcMalloc = !__has_feature(address_sanitizer);
#else
constexpr bool kGlibcMalloc = true;
#endif

// Once a block of 8 MiB is freed, a block of 4 MiB still gets a mapping of its own (glibc would
// have raised its threshold past 4 MiB and served it from the heap, kept after its free), and
// gives it back when it is freed.
TEST(Memory, LargeBlocksStayMappingsOfTheirOwn) {
  if (!kGlibcMalloc) GTEST_SKIP() << "AddressSanitizer's allocator is not glibc's malloc";
  coreg::release_large_blocks_when_freed();
  auto* eight = static_cast<volatile char*>(std::malloc(std::size_t{8} << 20));
  ASSERT_NE(eight, nullptr);
  eight[12345] = 'x';
  std::free(const_cast<char*>(eight));
  const std::size_t mapped = mallinfo2().hblkhd;
  auto* four = static_cast<volatile char*>(std::malloc(std::size_t{4} << 20));
  ASSERT_NE(four, nullptr);
  four[12345] = 'y';
  EXPECT_GE(mallinfo2().hblkhd, mapped + (std::size_t{4} << 20));
  std::free(const_cast<char*>(four));
  EXPECT_EQ(mallinfo2().hblkhd, mapped);
}
#endif

namespace coreg {
namespace {

// A 5.8 MB file read on one thread and in parts on 2 to 4 (parts of 1 MiB, the default): every
// point, id and line number as written, a comment line, a blank line and a "nan" row in later
// parts included (the scanner takes over after each and counts them as one pass would).
// A header name that carries a unit ("X [m]", "x (mm)", "Y/cm") is that axis in that unit; the
// three must agree, and agree with a unit the caller gave. Reference: the numbers times the
// unit's factor (exact in binary here).
TEST_F(Files, HeaderNamesWithUnitsAreReadInTheirUnit) {
  const auto m = write("m.csv", "id,X [m],Y [m],Z [m]\nP1,1.5,-0.25,2\nP2,0.125,4,8\n");
  const PointSet a = read_points(m, {});
  EXPECT_EQ(a.ids, (std::vector<std::string>{"P1", "P2"}));
  EXPECT_EQ(a.xyz.col(0), Eigen::Vector3d(1500, -250, 2000));
  EXPECT_EQ(a.xyz.col(1), Eigen::Vector3d(125, 4000, 8000));
  const auto mm = write("mm.csv", "point (-),x (mm),y (mm),z (mm)\nQ,1,2,3\n");
  EXPECT_EQ(read_points(mm, {}).xyz.col(0), Eigen::Vector3d(1, 2, 3));
  const auto cm = write("cm.tsv", "name\tpos_x/cm\tpos_y/cm\tpos_z/cm\nQ\t1\t2\t3\n");
  EXPECT_EQ(read_points(cm, {}).xyz.col(0), Eigen::Vector3d(10, 20, 30));
  PointReadOptions given;
  given.unit_to_mm = 1000;
  given.unit_given = true;
  EXPECT_EQ(read_points(m, given).xyz.col(0), Eigen::Vector3d(1500, -250, 2000));  // agrees
  given.unit_to_mm = 1;
  EXPECT_EQ(error_of(m, given),
            m + ": field 'X [m]': the header says m but {unit} says mm; give the file's unit once");
  const auto mixed = write("mixed.csv", "x [m],y [mm],z [m]\n1,2,3\n");
  EXPECT_EQ(error_of(mixed), mixed +
                                 ": field 'y [mm]': the header gives the axes different "
                                 "units; coreg reads one unit a file");
  const auto some = write("some.csv", "x [m],y,z\n1,2,3\n");
  EXPECT_EQ(error_of(some), some +
                                ": the header gives a unit for some of x [m], y, z only; give "
                                "it for all three or for none");
  // A name with a slash or brackets that hold no unit is a name.
  const auto plain = write("plain.csv", "x,y,z,r/g,t (s)\n1,2,3,4,5\n");
  EXPECT_EQ(read_points(plain, {}).xyz.col(0), Eigen::Vector3d(1, 2, 3));
}

TEST_F(Files, LargeFileReadInPartsGivesEveryPointItsLine) {
  std::string text = "id,x,y,z\n";
  std::vector<std::uint32_t> lines;
  std::vector<double> expect;
  std::size_t line = 1;
  const std::size_t n = 200000;
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 120000) text += "# a comment in the second half\n", ++line;
    if (i == 150000) text += "\n", ++line;
    if (i == 170000) text += "x170000,nan,0,0\n", ++line;  // dropped (drop_nonfinite)
    // Numbers with an exact binary value: the reference is the number itself.
    const double x = static_cast<double>(i) * 0.25, y = -static_cast<double>(i % 977) * 0.5,
                 z = 1e3 + static_cast<double>(i % 13) * 0.125;
    text += "P" + std::to_string(i) + "," + format_number(x) + "," + format_number(y) + "," +
            format_number(z) + "\n";
    lines.push_back(static_cast<std::uint32_t>(++line));
    expect.insert(expect.end(), {x, y, z});
  }
  const std::string path = write("large.csv", text);
  ASSERT_GT(text.size(), std::size_t{5} << 20);
  for (const std::size_t threads : {1, 2, 3, 4}) {
    PointReadOptions o;
    o.drop_nonfinite = true;
    o.threads = threads;
    const PointSet ps = read_points(path, o);
    ASSERT_EQ(ps.size(), n) << threads;
    EXPECT_EQ(ps.nonfinite_removed, 1u);
    EXPECT_EQ(std::memcmp(ps.xyz.data(), expect.data(), expect.size() * sizeof(double)), 0)
        << threads;
    EXPECT_EQ(ps.lines, lines) << threads;
    ASSERT_EQ(ps.ids.size(), n);
    for (std::size_t i = 0; i < n; i += 997) ASSERT_EQ(ps.ids[i], "P" + std::to_string(i));
    EXPECT_EQ(ps.ids[n - 1], "P" + std::to_string(n - 1));
  }
  // An error in a later part is the one a single pass reports, on its line.
  std::string bad = text;
  const std::size_t at = bad.find("\nP180000,") + 1;
  bad.insert(at, "P-bad,1,2\n");
  const std::string bad_path = write("bad.csv", bad);
  for (const std::size_t threads : {1, 3}) {
    PointReadOptions o;
    o.drop_nonfinite = true;
    o.threads = threads;
    EXPECT_EQ(error_of(bad_path, o),
              bad_path + ":" + std::to_string(lines[180000]) +
                  ": the row has 3 fields, the header 4: a delimiter too many or too few (or one "
                  "inside a field without quotes)")
        << threads;
  }
}

// NUL bytes padding each line's end (a real tracker export does so) are read away, with one
// warning that counts the lines; a NUL inside a line is still no text.
TEST_F(Files, NulPaddingAtLineEndsIsReadAwayWithAWarning) {
  std::vector<std::string> said;
  const WarningSink old = set_warning_sink([&](const std::string& m) { said.push_back(m); });
  using namespace std::string_literals;  // literals that keep their NUL bytes
  const std::string p = write("nul.csv", "id,x,y,z\0\0\n"s + "P1,1,2,3\0\0\0\r\n"s + "P2,4,5,6" +
                                             std::string(40, '\0') + "\n");
  const PointSet ps = read_points(p, {});
  set_warning_sink(old);
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps.xyz(2, 1), 6.0);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_EQ(said[0], p + ": 3 lines ended in NUL bytes (padding); read without them");
  const std::string inner = write("inner.csv", "id,x,y,z\nP1,1,2\0,3\n"s);
  EXPECT_EQ(error_of(inner), inner + ":2: holds a binary byte (0): not a text file");
}

// A column that holds the id and x at once (--id-column 1 on a file of x,y,z): each row reads
// its x from the text as a number, whether the row is the first or a later one.
TEST_F(Files, AColumnCanBeIdAndCoordinate) {
  PointReadOptions o;
  o.id_column = "1";
  const PointSet ps = read_points(write("a.csv", "1,2,3\n4,5,6\n"), o);
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps.xyz(0, 1), 4.0);
  EXPECT_EQ(ps.ids[1], "4");
  const std::string p = write("b.csv", "1;1,5;,220\nP2;4;5\n");
  EXPECT_EQ(error_of(p, o), p + ":2: field 'x': 'P2' is not a number");
}

}  // namespace
}  // namespace coreg
