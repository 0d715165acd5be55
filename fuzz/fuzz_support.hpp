#pragma once
// Shared by the libFuzzer targets: each input is written to one file in a per-process scratch
// folder and handed to a reader. coreg::InputError is the reader's answer to bad input and is
// fine; any other exception escapes LLVMFuzzerTestOneInput (std::terminate, with the throw site
// on the stack) and a broken invariant on success aborts: both are findings.
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"

namespace coreg::fuzz {

/// Reports a finding and aborts (libFuzzer saves the input as a crash).
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

inline void check(bool ok, const std::string& what) {
  if (!ok) finding(what);
}

/// A scratch folder of this process (mkdtemp under $TMPDIR or /tmp, made on first use and
/// removed at exit with the file in it) and the one path `name` in it that every input reuses.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& name) {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/coreg-fuzz-XXXXXX";
    if (!mkdtemp(templ.data())) {
      std::perror("coreg fuzz: mkdtemp");
      std::abort();
    }
    dir_ = templ;
    path_ = dir_ + "/" + name;
  }
  ~ScratchFile() {
    std::remove(path_.c_str());
    rmdir(dir_.c_str());
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& dir() const { return dir_; }

  /// Replaces the file's content with the bytes; returns the path. The old file is removed
  /// first: rewriting it in place ("wb" truncates) makes ext4 flush it on close (auto_da_alloc),
  /// about 3 ms per input instead of 40 us.
  const std::string& write(const std::uint8_t* data, std::size_t size) const {
    std::remove(path_.c_str());
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
      std::perror(("coreg fuzz: writing " + path_).c_str());
      std::abort();
    }
    return path_;
  }

 private:
  std::string dir_;
  std::string path_;
};

/// Runs the reader; InputError ends the input (returns false; its message goes to stderr when
/// COREG_FUZZ_VERBOSE is set, to check what a seed or reproducer does), everything else escapes.
template <class Reader>
bool read_or_input_error(Reader&& reader) {
  static const bool verbose = std::getenv("COREG_FUZZ_VERBOSE") != nullptr;
  try {
    reader();
    if (verbose) std::fprintf(stderr, "read without error\n");
    return true;
  } catch (const InputError& e) {
    if (verbose) std::fprintf(stderr, "InputError: %s\n", e.what());
    return false;
  }
}

/// Options of read_points from one input byte: bit 0 drop_nonfinite, bit 1 metres (x1000).
inline PointReadOptions point_options(std::uint8_t b) {
  PointReadOptions o;
  o.drop_nonfinite = (b & 1) != 0;
  o.unit_to_mm = (b & 2) != 0 ? 1000.0 : 1.0;
  return o;
}

/// A text format from one input byte: bits 0-1 the delimiter (detected, ',', ';', tab), bits 2-3
/// the decimal mark (auto, point, comma), bits 4-5 the header mode (auto, yes, no).
inline TextFormat text_format(std::uint8_t b) {
  static const char delimiters[4] = {0, ',', ';', '\t'};
  TextFormat f;
  f.delimiter = delimiters[b & 3];
  const int decimal = (b >> 2) & 3;
  f.decimal = decimal == 1 ? Decimal::Point : decimal == 2 ? Decimal::Comma : Decimal::Auto;
  const int header = (b >> 4) & 3;
  f.header = header == 1 ? HeaderMode::Yes : header == 2 ? HeaderMode::No : HeaderMode::Auto;
  return f;
}

/// Line numbers (or PCD/PLY point indices) start at 1 and grow strictly; ids, when present, are
/// one per row, non-empty and unique.
template <typename Line>
void check_rows(const std::vector<Line>& lines, const IdList& ids, std::size_t n,
                const char* what) {
  const std::string w(what);
  check(n > 0, w + ": read without error but holds no rows");
  check(lines.size() == n, w + ": " + std::to_string(lines.size()) + " line numbers for " +
                               std::to_string(n) + " rows");
  for (std::size_t i = 0; i < lines.size(); ++i)
    check(lines[i] >= 1 && (i == 0 || lines[i] > lines[i - 1]),
          w + ": line numbers not increasing from 1 at row " + std::to_string(i + 1));
  if (ids.empty()) return;
  check(ids.size() == n,
        w + ": " + std::to_string(ids.size()) + " ids for " + std::to_string(n) + " rows");
  const std::set<std::string_view> unique(ids.begin(), ids.end());
  check(unique.size() == ids.size(), w + ": ids are not unique");
}

/// What read_points promises: at least one point, every coordinate finite, one line number per
/// point, ids unique (and non-empty) when present, normals one per point (finite) or none.
inline void check_points(const PointSet& ps, const PointReadOptions& o) {
  check_rows(ps.lines, ps.ids, ps.size(), "read_points");
  check(ps.xyz.rows() == 3, "read_points: xyz does not have 3 rows");
  for (Eigen::Index c = 0; c < ps.xyz.cols(); ++c)
    for (Eigen::Index k = 0; k < 3; ++k)
      check(std::isfinite(ps.xyz(k, c)),
            "read_points: coordinate " + std::string(1, "xyz"[k]) + " of point " +
                std::to_string(c + 1) + " is not finite (" + std::to_string(ps.xyz(k, c)) + ")");
  for (const auto& id : ps.ids) check(!id.empty(), "read_points: an empty id");
  if (ps.has_normals()) {
    check(ps.normals.cols() == ps.xyz.cols(), "read_points: normals and points differ in count");
    check(ps.normals.allFinite(), "read_points: a normal is not finite");
  }
  check(o.drop_nonfinite || ps.nonfinite_removed == 0,
        "read_points: points removed without drop_nonfinite");
}

/// A rigid transform: finite, last row 0 0 0 1, rotation orthonormal with det +1.
inline void check_rigid(const Eigen::Isometry3d& T, const std::string& what) {
  check(T.matrix().allFinite(), what + ": a non-finite entry");
  check((T.matrix().row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() == 0,
        what + ": last row is not 0 0 0 1");
  const Eigen::Matrix3d R = T.linear();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  check(orth < 1e-9 && std::abs(R.determinant() - 1) < 1e-9,
        what + ": rotation not orthonormal with det +1 (off by " + std::to_string(orth) + ")");
}

}  // namespace coreg::fuzz
