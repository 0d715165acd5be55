#pragma once
// Shared by coreg_io's readers (private): fast_float reads 1e400 as infinity, so a non-finite
// value is a NaN or an infinity only when the text spells one out; otherwise it is out of range.
#include <algorithm>
#include <cctype>
#include <string>
#include <string_view>

namespace coreg::detail {

inline bool spells_nonfinite(std::string_view s) {
  std::string l(s);
  std::transform(l.begin(), l.end(), l.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return l.find("nan") != std::string::npos || l.find("inf") != std::string::npos;
}

}  // namespace coreg::detail
