#include "coreg/registration/geometry.hpp"

#include <algorithm>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <limits>
#include <cmath>

#include "coreg/io/text_table.hpp"
#include "coreg/registration/statistics.hpp"

namespace coreg {
namespace {

// sum += (x_i - cx)(y_i - cy)^T over columns [b, b + m): nine running sums, as scalars (the
// compiler keeps them in registers; Eigen's product of 3 x m blocks packed each block first,
// ten times slower).
void add_products(const Eigen::Matrix3Xd& x, const Eigen::Vector3d& cx, const Eigen::Matrix3Xd& y,
                  const Eigen::Vector3d& cy, Eigen::Index b, Eigen::Index m, Eigen::Matrix3d& sum) {
  double s[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (Eigen::Index i = b; i < b + m; ++i) {
    const double u[3] = {x(0, i) - cx[0], x(1, i) - cx[1], x(2, i) - cx[2]};
    const double v[3] = {y(0, i) - cy[0], y(1, i) - cy[1], y(2, i) - cy[2]};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) s[3 * r + c] += u[r] * v[c];
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) sum(r, c) += s[3 * r + c];
}

// The sum over columns [0, n) of what add(begin, count, sum) adds for a run of columns (a
// centred sum of at most 4,096 columns: no centred copy of a million points), on the
// machine's cores: a Sum (anything with +=) a block of detail::kStatsBlock columns, the blocks'
// sums added in order, so the same on any number of threads.
template <typename Sum, typename Add>
Sum sum_in_blocks(Eigen::Index n, const Sum& zero, const Add& add) {
  constexpr Eigen::Index kRun = 4096;
  const auto block = static_cast<Eigen::Index>(detail::kStatsBlock);
  const auto blocks = static_cast<std::size_t>((n + block - 1) / block);
  std::vector<Sum> part(blocks, zero);
  detail::for_each_block(blocks, [&](std::size_t k) {
    const Eigen::Index end = std::min(n, static_cast<Eigen::Index>(k + 1) * block);
    for (Eigen::Index b = static_cast<Eigen::Index>(k) * block; b < end; b += kRun)
      add(b, std::min(kRun, end - b), part[k]);
  });
  Sum sum = zero;
  for (const Sum& p : part) sum += p;
  return sum;
}

struct CrossAndSpread {
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();  // sum of (t - mt)(s - ms)^T
  double spread = 0;                                // sum of |s - ms|^2
  CrossAndSpread& operator+=(const CrossAndSpread& o) {
    cross += o.cross;
    spread += o.spread;
    return *this;
  }
};

}  // namespace

GeometryCheck check_geometry(const Eigen::Matrix3Xd& points, const std::string& what) {
  GeometryCheck g;
  g.n = static_cast<std::size_t>(points.cols());
  if (!points.allFinite()) {
    g.kind = GeometryKind::Coincident;
    g.message = what + ": non-finite coordinates";
    return g;
  }
  if (g.n == 0) {
    g.kind = GeometryKind::TooFew;
    g.message = what + ": no points; a rigid transform needs at least 3 not on one line";
    return g;
  }
  const Eigen::Vector3d c = points.rowwise().mean();
  const Eigen::Matrix3d scatter =
      sum_in_blocks(points.cols(), Eigen::Matrix3d::Zero().eval(),
                    [&](Eigen::Index b, Eigen::Index m, Eigen::Matrix3d& sum) {
                      add_products(points, c, points, c, b, m, sum);
                    }) /
      static_cast<double>(g.n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  g.spread_mm = Eigen::Vector3d(std::sqrt(ev[2]), std::sqrt(ev[1]), std::sqrt(ev[0]));
  if (g.spread_mm[0] <= 1e-9) {
    g.kind = GeometryKind::Coincident;
    g.message =
        what + ": " +
        (g.n == 1 ? std::string("the one point") : "all " + std::to_string(g.n) + " points") +
        " coincide (RMS spread " + format_number(g.spread_mm[0]) + " mm)";
  } else if (g.n < 3 || g.spread_mm[1] <= 1e-6 * g.spread_mm[0]) {
    g.kind = GeometryKind::Collinear;
    g.message = what + ": the " + std::to_string(g.n) +
                " points lie on one line (RMS spread across it " + format_number(g.spread_mm[1]) +
                " mm, along it " + format_number(g.spread_mm[0]) +
                " mm); the rotation about that line is undetermined";
  }
  g.nearly_collinear = g.ok() && g.spread_mm[1] < 1e-3 * g.spread_mm[0];
  return g;
}

double similarity_scale(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target) {
  const Eigen::Index n = source.cols();
  if (n == 0 || target.cols() != n) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d ms = source.rowwise().mean(), mt = target.rowwise().mean();
  const CrossAndSpread sums =
      sum_in_blocks(n, CrossAndSpread{}, [&](Eigen::Index b, Eigen::Index m, CrossAndSpread& sum) {
        add_products(target, mt, source, ms, b, m, sum.cross);
        double spread = 0;
        for (Eigen::Index i = b; i < b + m; ++i) spread += (source.col(i) - ms).squaredNorm();
        sum.spread += spread;
      });
  const Eigen::Matrix3d& cross = sums.cross;
  const double var = sums.spread;
  if (!(var > 0)) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double d = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Vector3d sv = svd.singularValues();
  return (sv[0] + sv[1] + d * sv[2]) / var;
}

}  // namespace coreg
