#pragma once
// One vocabulary for paired (estimation.hpp) and cloud (cloud.hpp) registration, as Open3D's
// ICPConvergenceCriteria and RegistrationResult are one for all its methods: the criteria an
// iterative registration stops by, and the core every result reports. Lengths are in the data's
// unit (mm for coreg's measurement files), angles in degrees.
#include <Eigen/Geometry>
#include <limits>
#include <string>

#include "coreg/registration/posedness.hpp"

namespace coreg {

enum class Termination {
  Converged,              ///< closed form solved, or an iterative solver met its criterion
  MaxIterations,          ///< stopped at the iteration (or rejection-round) cap
  Degenerate,             ///< the geometry cannot fix a rigid transform (see message)
  TooFewCorrespondences,  ///< fewer than 3 pairs (or ICP correspondences) left
  Failed,                 ///< the solver returned no usable transform (see message)
  TooManyRejected,        ///< rejection kept fewer pairs than its floor (see message)
};
std::string termination_name(Termination t);

/// When an iterative registration stops: at `max_iterations`, or converged when a step moved
/// the points by at most `translation_epsilon_mm` and turned them by at most
/// `rotation_epsilon_deg`. Nearest neighbours farther than `max_correspondence_distance_mm` are
/// not correspondences (infinity: every one is).
struct ConvergenceCriteria {
  int max_iterations = 50;
  double max_correspondence_distance_mm = std::numeric_limits<double>::infinity();
  double translation_epsilon_mm = 0;
  double rotation_epsilon_deg = 0;
};

/// What every registration reports, whatever its method.
struct RegistrationOutcome {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();  ///< target = T * source
  Termination termination = Termination::Failed;
  std::string detail;  ///< which criterion, or what failed, in words
  int iterations = 0;  ///< of the iterative solver (0 for closed forms)
  /// How well the correspondences determine T (from the fit's covariance); judged for usable
  /// results.
  Posedness posedness;
  /// A transform to use: converged, or stopped at the cap (which the result says).
  bool usable() const {
    return termination == Termination::Converged || termination == Termination::MaxIterations;
  }
};

}  // namespace coreg
