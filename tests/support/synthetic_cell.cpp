#include "support/synthetic_cell.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>

#include "coreg/io/output_file.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg::testcell {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Portable draws from mt19937_64 (std::*_distribution differ between standard libraries).
struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint64_t seed) : g(seed) {}
  double uniform() {  // [0, 1)
    return static_cast<double>(g() >> 11) * (1.0 / 9007199254740992.0);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {  // Box-Muller
    double u1 = 0;
    while (u1 <= 0) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  Eigen::Vector3d unit() {
    const double z = normal();  // z, y, x: one order on every compiler (GCC's before)
    const double y = normal();
    const double x = normal();
    Eigen::Vector3d v(x, y, z);
    return v.normalized();
  }
};

// A robot's smooth position error at commanded point p (its own base frame, mm): a scale
// error about the shoulder, a sag that grows with the square of the horizontal reach, and a
// waviness in the A1 angle, as link-length, elasticity and gear errors leave them.
struct RobotError {
  Eigen::Vector3d shoulder{25.0, 0.0, 400.0};
  double scale = 0;                                    // mm per mm
  double sag = 0;                                      // mm per mm^2
  Eigen::Vector3d wave_amp = Eigen::Vector3d::Zero();  // mm
  Eigen::Vector3d wave_phase = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator()(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - shoulder;
    const double phi = std::atan2(d.y(), d.x());
    const double rho = std::hypot(d.x(), d.y());
    const double th = std::atan2(d.z(), rho);
    Eigen::Vector3d e = scale * d;
    e.z() -= sag * rho * rho;
    e.x() += wave_amp.x() * std::sin(3.0 * phi + wave_phase.x());
    e.y() += wave_amp.y() * std::sin(2.0 * th + wave_phase.y());
    e.z() += wave_amp.z() * std::sin(3.0 * th + 2.0 * phi + wave_phase.z());
    return e;
  }
};

RobotError draw_robot_error(Rng& rng, double k) {
  // Sized so that the rigid compensation leaves about the paper's mean eps' of 0.39 mm.
  RobotError e;
  e.scale = k * rng.uniform(-1.0e-3, 1.0e-3);
  e.sag = k * rng.uniform(0.7e-6, 1.6e-6);
  e.wave_amp =
      k * Eigen::Vector3d(rng.uniform(0.5, 1.0), rng.uniform(0.5, 1.0), rng.uniform(0.65, 1.15));
  e.wave_phase =
      Eigen::Vector3d(rng.uniform(0, 2 * kPi), rng.uniform(0, 2 * kPi), rng.uniform(0, 2 * kPi));
  return e;
}

void write_points_csv(const std::string& path, const std::vector<std::string>& ids,
                      const Eigen::Matrix3Xd& xyz, const std::string& comment, int decimals) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << "# " << comment << "\n";
    out << "id,x,y,z\n";
    auto num = [&](double v) {
      if (decimals < 0) return format_number(v);
      std::ostringstream o;
      o << std::fixed << std::setprecision(decimals) << v;
      return o.str();
    };
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      out << ids[i] << ',' << num(xyz(0, c)) << ',' << num(xyz(1, c)) << ',' << num(xyz(2, c))
          << '\n';
    }
  });
}

void write_json(const std::string& path, const nlohmann::json& j) {
  write_file_atomic(path, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
}

// The errors e_i at points p_i without their rigid part: the small motion (t, w) that best
// explains them, e_i ~ t + w x p_i, is fitted by least squares and subtracted. What a rigid T_C
// could absorb belongs to T_C, so the cell's true T_C is exactly the paper's.
Eigen::Matrix3Xd without_rigid_part(const Eigen::Matrix3Xd& p, const Eigen::Matrix3Xd& e) {
  const auto n = p.cols();
  Eigen::MatrixXd A(3 * n, 6);
  Eigen::VectorXd b(3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d q = p.col(i);
    Eigen::Matrix3d skew;
    skew << 0, q.z(), -q.y(), -q.z(), 0, q.x(), q.y(), -q.x(), 0;  // w x q = skew * w
    A.block<3, 3>(3 * i, 0).setIdentity();
    A.block<3, 3>(3 * i, 3) = skew;
    b.segment<3>(3 * i) = e.col(i);
  }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  Eigen::Matrix3Xd out = e;
  for (Eigen::Index i = 0; i < n; ++i)
    out.col(i) -= x.head<3>() + x.tail<3>().cross(Eigen::Vector3d(p.col(i)));
  return out;
}

}  // namespace

Eigen::Matrix3Xd paper_grid() {
  const Eigen::Vector3d lo(250, -860, 150);
  const Eigen::Vector3d hi(750, -460, 550);
  const double step = 50;
  // The box's corners are out of reach: a point is kept when it lies inside an ellipsoid a little
  // larger than the box (semi-axes 1.1175 x the half sides, centre 12.5 mm further out in x and
  // 10 mm higher), sized so that the grid has the paper's 472 points.
  const Eigen::Vector3d centre = 0.5 * (lo + hi) + Eigen::Vector3d(12.5, 0, 10);
  const Eigen::Vector3d half = 0.5 * (hi - lo);
  const double k = 1.1175;
  std::vector<Eigen::Vector3d> pts;
  const int nx = static_cast<int>(std::lround((hi.x() - lo.x()) / step));
  const int ny = static_cast<int>(std::lround((hi.y() - lo.y()) / step));
  const int nz = static_cast<int>(std::lround((hi.z() - lo.z()) / step));
  bool toggle = true;
  for (int iz = 0; iz <= nz; ++iz)
    for (int iy = 0; iy <= ny; ++iy) {
      for (int j = 0; j <= nx; ++j) {
        const int ix = toggle ? j : nx - j;
        const Eigen::Vector3d p(lo.x() + ix * step, lo.y() + iy * step, lo.z() + iz * step);
        if (((p - centre).cwiseQuotient(half)).squaredNorm() <= k * k) pts.push_back(p);
      }
      toggle = !toggle;
    }
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = pts[i];
  return m;
}

Cell make_cell(const Settings& s) {
  Cell c;
  c.settings = s;
  c.S_T_B_T = pose_from_deg({-1512.4, 683.9, -262.1}, {0.31, -0.22, 178.6});
  c.B_T_T_B_W = pose_from_deg({3.18, -1319.28, 0.17}, {0.00, 0.01, 0.26});
  c.T_C = pose_from_deg({-1.81, 6.96, 1.41}, {0.16, 0.00, 0.12});
  c.grid_b_t = paper_grid();
  const auto n = c.grid_b_t.cols();
  for (Eigen::Index i = 0; i < n; ++i) {
    std::ostringstream id;
    id << 'P' << std::setw(3) << std::setfill('0') << (i + 1);
    c.ids.push_back(id.str());
  }
  Rng rng(s.seed);
  const RobotError tool_err = draw_robot_error(rng, s.robot_error_scale);
  const RobotError work_err = draw_robot_error(rng, s.robot_error_scale);
  const Eigen::Isometry3d B_true = c.B_T_T_B_W * c.T_C;
  const Eigen::Isometry3d B_nom_inv = c.B_T_T_B_W.inverse();
  c.tool_s.resize(3, n);
  c.workpiece_s.resize(3, n);
  const Eigen::Matrix3Xd q =
      B_nom_inv * c.grid_b_t;  // the workpiece robot's commanded points (B_W)
  Eigen::Matrix3Xd e_t(3, n), e_w(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    e_t.col(i) = tool_err(c.grid_b_t.col(i));
    e_w.col(i) = work_err(q.col(i));
  }
  e_t = without_rigid_part(c.grid_b_t, e_t);
  e_w = without_rigid_part(q, e_w);
  for (Eigen::Index i = 0; i < n; ++i) {
    c.tool_s.col(i) = c.S_T_B_T * Eigen::Vector3d(c.grid_b_t.col(i) + e_t.col(i));
    c.workpiece_s.col(i) = c.S_T_B_T * (B_true * Eigen::Vector3d(q.col(i) + e_w.col(i)));
  }
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index k = 0; k < 3; ++k) {
      c.tool_s(k, i) += s.tracker_noise_mm * rng.normal();
      c.workpiece_s(k, i) += s.tracker_noise_mm * rng.normal();
    }
  // Outliers: a seeded choice of distinct points, each moved in a random direction.
  const auto n_out =
      static_cast<Eigen::Index>(std::lround(s.outlier_fraction * static_cast<double>(n)));
  std::vector<bool> moved(static_cast<std::size_t>(n), false);
  for (Eigen::Index k = 0; k < n_out;) {
    const auto i = static_cast<Eigen::Index>(rng.uniform() * static_cast<double>(n));
    if (moved[static_cast<std::size_t>(i)]) continue;
    moved[static_cast<std::size_t>(i)] = true;
    c.workpiece_s.col(i) += rng.uniform(s.outlier_min_mm, s.outlier_max_mm) * rng.unit();
    ++k;
  }
  for (Eigen::Index i = 0; i < n; ++i)
    if (moved[static_cast<std::size_t>(i)])
      c.outlier_ids.push_back(c.ids[static_cast<std::size_t>(i)]);
  return c;
}

void write_cell(const Cell& c, const std::string& dir) {
  const std::string seed = "seed " + std::to_string(c.settings.seed);
  write_points_csv(
      dir + "/tool.csv", c.ids, c.tool_s,
      "tool robot reflector, measured by the tracker, frame S, mm; coreg-make-paper-cell " + seed,
      c.settings.decimals);
  write_points_csv(
      dir + "/workpiece.csv", c.ids, c.workpiece_s,
      "workpiece robot reflector, measured by the tracker, frame S, mm; coreg-make-paper-cell " +
          seed,
      c.settings.decimals);
  write_json(dir + "/S_T_B_T.json", transform_to_json(c.S_T_B_T));
  write_json(dir + "/S_T_B_W.json", transform_to_json(c.S_T_B_W()));
  write_json(dir + "/B_T_T_B_W.json", transform_to_json(c.B_T_T_B_W));
  // A short process path of the tool robot (B_T frame): the part's corners, tool pointing down.
  write_file_atomic(dir + "/targets.csv", [&](std::ostream& out) {
    out << "# tool robot target poses B_T_T_P, KUKA X,Y,Z (mm) A,B,C (deg)\n";
    out << "id,X,Y,Z,A,B,C\n";
    out << "T1,450,-610,300,0,90,0\nT2,550,-610,300,0,90,0\nT3,550,-710,300,0,90,0\n"
           "T4,450,-710,300,0,90,0\nT5,500,-660,400,30,60,-15\n";
  });
  nlohmann::json truth = {{"generator", "coreg-make-paper-cell"},
                          {"seed", c.settings.seed},
                          {"tracker_noise_mm", c.settings.tracker_noise_mm},
                          {"robot_error_scale", c.settings.robot_error_scale},
                          {"outlier_fraction", c.settings.outlier_fraction},
                          {"outlier_ids", c.outlier_ids},
                          {"n_points", c.ids.size()},
                          {"T_C", transform_to_json(c.T_C)},
                          {"C_in_B_T", transform_to_json(c.C())},
                          {"B_T_T_B_W_true", transform_to_json(c.B_T_T_B_W * c.T_C)}};
  write_json(dir + "/truth.json", truth);
}

}  // namespace coreg::testcell
