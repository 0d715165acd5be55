#pragma once
// Warnings from inside the libraries (a file read with a repair, a result with a caveat): one
// sink, so that the command line prints them on stderr and another host (Python, a GUI) routes
// them where its user looks. The default sink writes "warning: MESSAGE" to stderr.
#include <functional>
#include <string>

namespace coreg {

using WarningSink = std::function<void(const std::string& message)>;

/// Sends `message` to the current sink. Thread-safe.
void warn(const std::string& message);

/// Replaces the sink (null: the default); returns the previous one.
WarningSink set_warning_sink(WarningSink sink);

}  // namespace coreg
