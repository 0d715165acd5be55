#pragma once
// coreg's own rejection rules, one file each (rejection.cpp lists them). They do their work
// through PCL's rejectors (pcl_backend.hpp), which the cloud ICP family also runs in its loop.
#include <cmath>
#include <string>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/rejection.hpp"

namespace coreg::detail {

RejectorKind distance_rejector();
RejectorKind median_rejector();
RejectorKind ransac_rejector();
RejectorKind trimmed_rejector();

/// A residual for a reason text: 4 decimals (mm).
inline std::string residual_text(double mm) {
  return format_number(std::round(mm * 1e4) / 1e4);
}

}  // namespace coreg::detail
