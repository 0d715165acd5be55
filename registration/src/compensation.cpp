#include "coreg/registration/compensation.hpp"

#include "coreg/io/error.hpp"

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

CompensationResult compensate(const Pairs& pairs, const Eigen::Isometry3d& B,
                              const EstimationSettings& settings) {
  CompensationResult r;
  r.B_T_T_B_W = B;
  r.e_before = cooperative_errors(pairs);
  if (pairs.size() > 0) r.before = deviation_stats(r.e_before);
  r.fit = estimate_rigid(pairs.source, pairs.target, settings);
  if (!r.fit.usable()) return r;
  const Eigen::Isometry3d& C = r.fit.T_target_source;
  r.T_C = compensation_from_c(C, B);
  r.B_T_T_B_W_corrected = B * r.T_C;
  r.e_after = pairs.source - C.inverse() * pairs.target;
  r.after_all = deviation_stats(r.e_after);
  r.after = deviation_stats(select_columns(r.e_after, r.fit.inlier));
  r.reduction = reduction(r.before, r.after);
  return r;
}

}  // namespace coreg
