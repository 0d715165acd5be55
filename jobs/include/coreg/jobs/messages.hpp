#pragma once
// Library messages name settings in API terms: a setting appears as {key} ("{min_kept} lowers
// the floor"), and each host names it its way: the command line by its flag (--min-kept),
// Python by its keyword (min_kept=). Keys a host does not know stay as they are.
#include <map>
#include <string>

namespace coreg {

/// `message` with every {key} of `names` replaced by its name.
std::string name_settings(std::string message, const std::map<std::string, std::string>& names);

/// The version of coreg, for results ("0.1.0").
const char* coreg_version();

}  // namespace coreg
