#include "coreg/io/transform_file.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/core/progress.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {
namespace {

constexpr double kRigidTolerance = 1e-6;

// Checks that the 4x4 matrix is rigid and returns it with its rotation projected onto SO(3)
// (a change of at most kRigidTolerance, the rounding of the written digits).
Eigen::Isometry3d rigid_from_matrix(const Eigen::Matrix4d& M, const std::string& where) {
  if (!M.allFinite()) throw InputError(where + ": the matrix has a non-finite entry");
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError(where + ": the last row of the matrix is not 0 0 0 1");
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double defect = rotation_defect(R);
  if (defect > kRigidTolerance)
    throw InputError(where +
                     ": not a rigid transform: the rotation part is off orthonormal with "
                     "det +1 by " +
                     format_number(defect) + " (tolerance 1e-6)");
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = M.topRightCorner<3, 1>();
  for (int k = 0; k < 3; ++k)
    within(T.translation()[k], kMaxCoordinateMm, "mm", "translation", where, 0,
           "translation " + std::string(1, static_cast<char>('x' + k)));
  return T;
}

// X, Y, Z (mm) and A, B, C (deg) within their plausible bounds.
Eigen::Isometry3d checked_kuka(const Eigen::Matrix<double, 6, 1>& p, const std::string& where) {
  const char* names[6] = {"X", "Y", "Z", "A", "B", "C"};
  for (int k = 0; k < 6; ++k)
    within(p[k], k < 3 ? kMaxCoordinateMm : kMaxAngleDeg, k < 3 ? "mm" : "deg",
           k < 3 ? "translation" : "angle", where, 0, names[k]);
  return pose_from_kuka(p);
}

bool is_transform_object(const nlohmann::json& v) {
  return v.is_object() && (v.contains("matrix") || v.contains("translation_mm"));
}

Eigen::Isometry3d from_text(const std::string& text, const std::string& path) {
  // KRL form: {X 1.0, Y 2.0, Z 3.0, A 4.0, B 5.0, C 6.0} (E6POS, FRAME, POS; an optional
  // "E6POS:" type prefix; other components such as S, T and E1 are ignored).
  if (const auto open = text.find('{'); open != std::string::npos) {
    const auto close = text.find('}', open);
    if (close == std::string::npos)
      throw InputError(path, 0, "", "the KRL frame's '{' is not closed by '}'");
    std::size_t line =
        1 + static_cast<std::size_t>(
                std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(open), '\n'));
    std::string body = text.substr(open + 1, close - open - 1);
    if (const auto colon = body.find(':'); colon != std::string::npos) body.erase(0, colon + 1);
    std::map<char, double> v;
    TextFormat fmt;
    fmt.decimal = Decimal::Point;
    std::size_t start = 0;
    while (start <= body.size()) {
      const std::size_t end = std::min(body.find(',', start), body.size());
      const std::string item = body.substr(start, end - start);
      const std::size_t item_line =
          line + static_cast<std::size_t>(std::count(item.begin(), item.end(), '\n'));
      std::istringstream words(item);
      std::string name, value, extra;
      words >> name >> value;
      if (!name.empty()) {
        if (value.empty() || (words >> extra))
          throw InputError(path, item_line, name,
                           "expected NAME VALUE in the KRL frame, found " + quote_text(item));
        if (name.size() == 1 && std::string("XYZABCxyzabc").find(name) != std::string::npos) {
          const char key = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
          if (v.count(key)) throw InputError(path, item_line, name, "given twice in the KRL frame");
          v[key] = parse_number(value, fmt, path, item_line, std::string(1, key));
        }
      }
      line = item_line;
      start = end + 1;
    }
    Eigen::Matrix<double, 6, 1> p;
    const char keys[6] = {'X', 'Y', 'Z', 'A', 'B', 'C'};
    for (int k = 0; k < 6; ++k) {
      if (!v.count(keys[k]))
        throw InputError(path, 0, std::string(1, keys[k]), "missing in the KRL frame");
      p[k] = v[keys[k]];
    }
    return checked_kuka(p, path);
  }
  std::vector<double> nums;
  std::istringstream in(text);
  std::string line;
  std::size_t line_no = 0;
  TextFormat fmt;
  fmt.decimal = Decimal::Point;
  while (std::getline(in, line)) {
    ++line_no;
    if (const auto h = line.find('#'); h != std::string::npos) line.resize(h);
    for (char& c : line)
      if (c == ',' || c == ';' || c == '[' || c == ']') c = ' ';
    std::istringstream ls(line);
    std::string tok;
    while (ls >> tok)
      nums.push_back(
          parse_number(tok, fmt, path, line_no, "value " + std::to_string(nums.size() + 1)));
  }
  if (nums.size() == 6) {
    Eigen::Matrix<double, 6, 1> p;
    for (int k = 0; k < 6; ++k) p[k] = nums[static_cast<std::size_t>(k)];
    return checked_kuka(p, path);
  }
  if (nums.size() == 16 || nums.size() == 12) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (std::size_t i = 0; i < nums.size(); ++i)
      M(static_cast<Eigen::Index>(i / 4), static_cast<Eigen::Index>(i % 4)) = nums[i];
    return rigid_from_matrix(M, path);
  }
  throw InputError(
      path, 0, "",
      "expected a 4x4 matrix (16 numbers), a 3x4 matrix (12) or X Y Z A B C (6); found " +
          std::to_string(nums.size()) + " numbers");
}

}  // namespace

Eigen::Isometry3d transform_from_json(const nlohmann::json& value, const std::string& where) {
  const nlohmann::json* v = &value;
  if (!is_transform_object(*v) && v->is_object()) {
    const nlohmann::json* found = nullptr;
    std::size_t count = 0;
    for (const auto& [key, member] : v->items())
      if (is_transform_object(member)) {
        found = &member;
        ++count;
      }
    if (count > 1) throw InputError(where + ": holds several transforms; give a file with one");
    if (found) v = found;
  }
  if (!is_transform_object(*v))
    throw InputError(
        where + ": no transform: expected \"matrix\" or \"translation_mm\" and \"rotation_deg\"");
  std::optional<Eigen::Isometry3d> from_matrix;
  std::optional<Eigen::Isometry3d> from_angles;
  if (v->contains("matrix")) {
    const auto& m = (*v)["matrix"];
    if (!m.is_array() || m.size() != 4)
      throw InputError(where + ": \"matrix\" must be 4 rows of 4 numbers");
    Eigen::Matrix4d M;
    for (std::size_t r = 0; r < 4; ++r) {
      if (!m[r].is_array() || m[r].size() != 4)
        throw InputError(where + ": \"matrix\" row " + std::to_string(r + 1) +
                         " must hold 4 numbers");
      for (std::size_t c = 0; c < 4; ++c) {
        if (!m[r][c].is_number())
          throw InputError(where + ": \"matrix\"[" + std::to_string(r) + "][" + std::to_string(c) +
                           "] is not a number");
        M(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = m[r][c].get<double>();
      }
    }
    from_matrix = rigid_from_matrix(M, where);
  }
  if (v->contains("translation_mm") || v->contains("rotation_deg")) {
    if (!v->contains("translation_mm") || !v->contains("rotation_deg"))
      throw InputError(where + ": \"translation_mm\" and \"rotation_deg\" go together");
    const Eigen::Vector3d t = json_vec3((*v)["translation_mm"], where + ": translation_mm");
    const Eigen::Vector3d r = json_vec3((*v)["rotation_deg"], where + ": rotation_deg");
    for (int k = 0; k < 3; ++k) {
      within(t[k], kMaxCoordinateMm, "mm", "translation", where, 0,
             "translation_mm[" + std::to_string(k) + "]");
      within(r[k], kMaxAngleDeg, "deg", "angle", where, 0,
             "rotation_deg[" + std::to_string(k) + "]");
    }
    from_angles = pose_from_deg(t, r);
  }
  if (from_matrix && from_angles) {
    const double d = (from_matrix->matrix() - from_angles->matrix()).cwiseAbs().maxCoeff();
    if (d > 1e-6 * std::max(1.0, from_matrix->translation().cwiseAbs().maxCoeff()))
      throw InputError(where + ": \"matrix\" and \"translation_mm\"/\"rotation_deg\" disagree by " +
                       format_number(d));
    return *from_angles;
  }
  return from_matrix ? *from_matrix : *from_angles;
}

nlohmann::json parse_json(const std::string& text, const std::string& path) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number such as 1e400.
    throw InputError(path, 0, "", std::string("not valid JSON: ") + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_json(ss.str(), path);
}

namespace {

using Event = nlohmann::json::parse_event_t;

// A file read a block at a time, each block's end reported as the progress of "reading".
class ReadingProgress : public std::streambuf {
 public:
  ReadingProgress(std::filebuf& file, std::size_t size) : file_(file), progress_("reading", size) {}

 protected:
  int_type underflow() override {
    const std::streamsize got = file_.sgetn(block_, sizeof block_);
    if (got <= 0) return traits_type::eof();
    setg(block_, block_, block_ + got);
    progress_(done_ += static_cast<std::size_t>(got));
    return traits_type::to_int_type(block_[0]);
  }

 private:
  std::filebuf& file_;
  ProgressStep progress_;
  std::size_t done_ = 0;
  char block_[1 << 16];
};

// The file parsed as it is read, `keep` deciding (nlohmann's parser callback) what goes into
// the tree; InputError when it cannot be opened or parsed.
nlohmann::json parse_file(const std::string& path, const nlohmann::json::parser_callback_t& keep) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  const auto size = static_cast<std::size_t>(std::max<std::streamoff>(0, in.tellg()));
  in.seekg(0);
  ReadingProgress blocks(*in.rdbuf(), size);
  try {
    return nlohmann::json::parse(std::istreambuf_iterator<char>(&blocks),
                                 std::istreambuf_iterator<char>(), keep);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, "", std::string("not valid JSON: ") + e.what());
  }
}

}  // namespace

nlohmann::json read_json_file(const std::string& path, const std::string& key,
                              const JsonElement& element) {
  bool in_array = false, at_key = false;
  std::size_t index = 0;
  // The parser's callback sees every event with its depth (the top-level keys at 1); an element
  // it is told to drop is never added to the tree.
  const auto keep = [&](int depth, Event event, nlohmann::json& parsed) {
    if (depth == 1 && event == Event::key) at_key = parsed == key;
    if (depth == 1 && event == Event::array_start) in_array = at_key;
    if (depth == 1 && event == Event::array_end) in_array = false;
    if (!in_array || depth != 2 ||
        (event != Event::object_end && event != Event::array_end && event != Event::value))
      return true;
    element(index++, parsed);
    return false;
  };
  return parse_file(path, keep);
}

Eigen::Isometry3d read_transform(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) throw InputError(path, 0, "", "the file is empty");
  if (text[first] == '{' && text.find('"') != std::string::npos)
    return transform_from_json(parse_json(text, path), path);
  return from_text(text, path);
}

nlohmann::json transform_to_json(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  const Eigen::Vector3d r = rotation_to_deg(T.linear());
  const auto k = pose_to_kuka(T);
  nlohmann::json m = nlohmann::json::array();
  for (int i = 0; i < 4; ++i)
    m.push_back({T.matrix()(i, 0), T.matrix()(i, 1), T.matrix()(i, 2), T.matrix()(i, 3)});
  return {{"translation_mm", {t.x(), t.y(), t.z()}},
          {"rotation_deg", {r.x(), r.y(), r.z()}},
          {"kuka_xyzabc", {k[0], k[1], k[2], k[3], k[4], k[5]}},
          {"matrix", m}};
}

Eigen::Isometry3d read_transform(const std::string& path, const std::string& key) {
  // Only `key` is kept: a compensation's JSON with a million pairs is read in its own size.
  const nlohmann::json j = parse_file(path, [&](int depth, Event event, nlohmann::json& parsed) {
    return depth != 1 || event != Event::key || parsed == key;
  });
  if (!j.is_object() || !j.contains(key))
    throw InputError(path + ": " + quote_text(key) + ": no such key");
  return transform_from_json(j.at(key), path + ": " + key);
}

std::string transform_matrix_text(const Eigen::Isometry3d& T) {
  std::ostringstream s;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) s << (j ? " " : "") << format_number(T.matrix()(i, j));
    s << '\n';
  }
  return s.str();
}

}  // namespace coreg
