#pragma once
// Library messages name settings in API terms: a setting appears as {name} ("{min_kept} lowers
// the floor"), and each host names it its way (name_parameters, parameters.hpp): the command
// line by its flag (--min-kept), Python by its keyword (min_kept=).

namespace coreg {

/// The version of coreg, for results ("0.1.0").
const char* coreg_version();

}  // namespace coreg
