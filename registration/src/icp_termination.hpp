#pragma once
// What PCL's ICP convergence state means, in coreg's terms (private to coreg_registration).
// PCL's ICP calls a run "converged" when it stopped at its iteration cap; this says which it was.
// PCL tests the cap before the epsilons, so `last_step_small` says whether the last step met
// them as well (then the run converged at the cap).
#include <pcl/registration/default_convergence_criteria.h>
#include <string>

#include "coreg/registration/estimation.hpp"

namespace coreg::detail {

template <typename Scalar>
void icp_termination(typename pcl::registration::DefaultConvergenceCriteria<Scalar>::Ptr crit,
                     const std::string& name, int iterations, int max_iterations,
                     bool last_step_small, Termination& termination, std::string& detail) {
  using State = typename pcl::registration::DefaultConvergenceCriteria<Scalar>::ConvergenceState;
  const State state =
      crit ? crit->getConvergenceState() : State::CONVERGENCE_CRITERIA_NOT_CONVERGED;
  const std::string its = " after " + std::to_string(iterations) + " iterations";
  switch (state) {
    case State::CONVERGENCE_CRITERIA_TRANSFORM:
      termination = Termination::Converged;
      detail = name + ": the last step moved less than the translation and rotation epsilons" + its;
      break;
    case State::CONVERGENCE_CRITERIA_ABS_MSE:
      termination = Termination::Converged;
      detail = name + ": the mean squared error stopped changing (absolute)" + its;
      break;
    case State::CONVERGENCE_CRITERIA_REL_MSE:
      termination = Termination::Converged;
      detail = name + ": the mean squared error stopped changing (relative)" + its;
      break;
    case State::CONVERGENCE_CRITERIA_ITERATIONS:
      if (last_step_small) {
        termination = Termination::Converged;
        detail = name +
                 ": the last step, at the iteration cap, moved less than the translation "
                 "and rotation epsilons" +
                 its;
        break;
      }
      [[fallthrough]];
    case State::CONVERGENCE_CRITERIA_FAILURE_AFTER_MAX_ITERATIONS:
      termination = Termination::MaxIterations;
      detail = name + " stopped at its iteration cap (" + std::to_string(max_iterations) +
               ") before it converged";
      break;
    case State::CONVERGENCE_CRITERIA_NO_CORRESPONDENCES:
      termination = Termination::TooFewCorrespondences;
      detail =
          name + " found fewer than 3 correspondences within the maximum correspondence distance";
      break;
    default:
      termination = Termination::Failed;
      detail = name + " did not converge";
  }
}

}  // namespace coreg::detail
