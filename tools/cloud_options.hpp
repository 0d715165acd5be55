#pragma once
// The flags of point-cloud registration (coreg register and coreg compare): PCL's parameters with
// PCL's meaning, in mm.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "coreg/registration/cloud.hpp"
#include "coreg/registration/global.hpp"

namespace coreg::cli {

struct CloudOptions {
  CloudSettings settings;
  std::string reject = "none";
  std::string robust = "none";
  RejectorOptions rejector;
  /// Adds every flag; `with_reject` false leaves --reject to the caller (compare takes it per
  /// method).
  void add_to(CLI::App& cmd, bool with_reject, const std::string& group);
  /// The settings for `method` (validated), --reject applied.
  CloudSettings read(CloudMethod method) const;
};

/// The flags of global registration's coarse stages (coreg register and coreg compare).
struct GlobalOptions {
  GlobalSettings settings;
  std::string refine = "point-to-plane";
  bool no_cross_check = false;
  void add_to(CLI::App& cmd, const std::string& group);
  /// The settings the flags give.
  GlobalSettings read() const;
  /// Every flag add_to declares, for refusing them where they do not apply.
  static std::vector<std::string> flags();
};

}  // namespace coreg::cli
