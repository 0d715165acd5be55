#pragma once
// A synthetic paper-like cell without kinematics, for the tests of the analysis and the
// compensation: its true T_C is exactly the paper's t_C, r_C (docs/frames.md), because every
// robot error has its rigid part removed, so fitted transforms have an exact reference. (The
// shipped datasets/paper-cell comes from coreg simulate, with kinematics.)
//
// The common workspace is a 500 x 400 x 400 mm box between the robots with its corners cut off
// (grid step 50 mm, Figure 4 order, 472 points). Each robot reaches a
// commanded point p with a smooth position error e_r(p) (scale, sag and a waviness term, the
// non-rigid part that no T_C can absorb: its rigid part is removed), the workpiece robot's true
// base is B_T_T_B_W * T_C, and the tracker adds Gaussian noise. Every random number comes from one
// seeded std::mt19937_64 (its sequence is fixed by the C++ standard) through coreg's own
// transforms, so the same seed gives the same files on every platform.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace coreg::testcell {

struct Settings {
  std::uint64_t seed = 472;
  double tracker_noise_mm = 0.0;   ///< standard deviation per axis
  double robot_error_scale = 0.0;  ///< 0: rigid (only T_C); 1: the paper-like robot errors
  double outlier_fraction = 0.0;   ///< share of workpiece measurements moved
  double outlier_min_mm = 3.0;
  double outlier_max_mm = 10.0;
  int decimals = 4;  ///< decimals of the coordinates written (a tracker's 0.1 um); -1: all digits
};

struct Cell {
  Settings settings;
  Eigen::Isometry3d S_T_B_T;     ///< tool robot base in the tracker frame (as calibrated: exact)
  Eigen::Isometry3d B_T_T_B_W;   ///< the nominal (calibrated) base-to-base transform: t_B, r_B
  Eigen::Isometry3d T_C;         ///< the true compensation: t_C, r_C (in B_W)
  std::vector<std::string> ids;  ///< "P001" ... in path order
  Eigen::Matrix3Xd grid_b_t;     ///< commanded positions, B_T frame (mm)
  Eigen::Matrix3Xd tool_s;       ///< measured tool reflector positions, S frame (mm)
  Eigen::Matrix3Xd workpiece_s;  ///< measured workpiece reflector positions, S frame (mm)
  std::vector<std::string> outlier_ids;
  Eigen::Isometry3d S_T_B_W() const { return S_T_B_T * B_T_T_B_W; }
  /// C = B_T_T_B_W * T_C * inverse(B_T_T_B_W): p_W = C * p_T in B_T for a rigid cell.
  Eigen::Isometry3d C() const { return B_T_T_B_W * T_C * B_T_T_B_W.inverse(); }
};

Cell make_cell(const Settings& settings);

/// The grid of Figure 4 over the cell's box: z outer, y middle, x inner with its direction
/// toggled on every row; a point is kept when it lies in the common-workspace ellipsoid.
Eigen::Matrix3Xd paper_grid();

/// Writes tool.csv, workpiece.csv, S_T_B_T.json, S_T_B_W.json, B_T_T_B_W.json, targets.csv and
/// truth.json into `folder` (each atomically).
void write_cell(const Cell& cell, const std::string& folder);

}  // namespace coreg::testcell
