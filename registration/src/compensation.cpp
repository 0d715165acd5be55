#include "coreg/registration/compensation.hpp"

#include <algorithm>

#include "coreg/core/error.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg {

Frames resolve_frames(const BaseInputs& in, bool need_base_transform) {
  Frames f;
  if (in.frame == MeasuredFrame::S) {
    if (!in.S_T_B_T)
      throw InputError(
          "the measured positions are in the tracker frame S: give the tool robot's base with "
          "--tool-base S_T_B_T, or say --frame B_T if they are already in its base frame");
    f.B_T_T_S = in.S_T_B_T->inverse();
  }
  if (in.B_T_T_B_W && in.S_T_B_W)
    throw InputError("give either --base B_T_T_B_W or --workpiece-base S_T_B_W (Eq. 7), not both");
  // In B_T the tool robot's base is used only for Eq. 7; alone it would be ignored.
  if (in.frame == MeasuredFrame::B_T && in.S_T_B_T && !in.S_T_B_W)
    throw InputError(
        "--tool-base: has no effect with --frame B_T (the positions are in the tool robot's base "
        "already) unless --workpiece-base needs it for Eq. 7; leave it out");
  if (in.B_T_T_B_W) {
    f.B_T_T_B_W = *in.B_T_T_B_W;
  } else if (in.S_T_B_W) {
    if (!in.S_T_B_T)
      throw InputError(
          "--workpiece-base needs --tool-base too: B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W (Eq. 7)");
    f.B_T_T_B_W = in.S_T_B_T->inverse() * *in.S_T_B_W;
  }
  if (need_base_transform && !f.B_T_T_B_W)
    throw InputError(
        "the compensation needs the base-to-base transform: give --base B_T_T_B_W, or "
        "--tool-base S_T_B_T and --workpiece-base S_T_B_W");
  return f;
}

Eigen::Matrix3Xd cooperative_errors(const Pairs& p) {
  return p.source - p.target;
}

Eigen::Isometry3d compensation_from_c(const Eigen::Isometry3d& C, const Eigen::Isometry3d& B) {
  return B.inverse() * C * B;
}

Eigen::Isometry3d workpiece_target(const Eigen::Isometry3d& T_C, const Eigen::Isometry3d& B,
                                   const Eigen::Isometry3d& B_T_T_P) {
  return T_C.inverse() * B.inverse() * B_T_T_P;
}

namespace {

// fn(c) for every column c < n, on the machine's cores (each column written by one of them).
template <typename Fn>
void for_columns(std::size_t n, const Fn& fn) {
  parallel_chunks(n, hardware_threads(), std::size_t{1} << 16, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) fn(static_cast<Eigen::Index>(i));
  });
}

}  // namespace

CompensationResult compensate(const Pairs& pairs, const Eigen::Isometry3d& B,
                              const EstimationSettings& settings, bool keep_deviations,
                              const PairCovariances* covariances) {
  CompensationResult r;
  r.B_T_T_B_W = B;
  const std::size_t n = pairs.size();
  const Eigen::Matrix3Xd& p_T = pairs.source;
  const Eigen::Matrix3Xd& p_W = pairs.target;
  auto e = [&](std::size_t i) -> Eigen::Vector3d {
    const auto c = static_cast<Eigen::Index>(i);
    return p_T.col(c) - p_W.col(c);
  };
  if (keep_deviations) {
    resize_huge(r.e_before, 3, static_cast<Eigen::Index>(n));
    for_columns(n, [&](Eigen::Index c) { r.e_before.col(c) = e(static_cast<std::size_t>(c)); });
  }
  if (n > 0) r.before = deviation_stats_of(n, e);
  r.fit = estimate_rigid(p_T, p_W, settings, covariances);
  if (!r.fit.usable()) return r;
  const Eigen::Isometry3d& C = r.fit.T_target_source;
  r.T_C = compensation_from_c(C, B);
  r.B_T_T_B_W_corrected = B * r.T_C;
  const Eigen::Isometry3d C_inv = C.inverse();
  const Eigen::Matrix3d R = C_inv.linear();
  const Eigen::Vector3d d = C_inv.translation();
  auto e_after = [&](std::size_t i) -> Eigen::Vector3d {
    const auto c = static_cast<Eigen::Index>(i);
    return p_T.col(c) - (R * p_W.col(c) + d);
  };
  if (keep_deviations) {
    resize_huge(r.e_after, 3, static_cast<Eigen::Index>(n));
    for_columns(n,
                [&](Eigen::Index c) { r.e_after.col(c) = e_after(static_cast<std::size_t>(c)); });
  }
  r.after_all = deviation_stats_of(n, e_after);
  // Every pair an inlier (no rejection, or none rejected): the same sums in the same order.
  const bool all_in =
      std::all_of(r.fit.inlier.begin(), r.fit.inlier.end(), [](bool b) { return b; });
  r.after = all_in ? r.after_all : deviation_stats_of(n, e_after, &r.fit.inlier);
  r.reduction = reduction(r.before, r.after);
  return r;
}

}  // namespace coreg
