#pragma once
// What each parameter of a job means, said once for every host: the command line's --help and
// Python's docstrings are made from it, so a setting has one name, one unit and one meaning
// everywhere. A parameter is named SCOPE.NAME: the settings or the job it belongs to and its name
// there ("cloud.max_iterations", "compensate.json"); a host names it by NAME alone (the command
// line --max-iterations, Python max_iterations=). A description names other parameters as
// {name} (messages.hpp), so each host shows them its own way.
#include <functional>
#include <string>
#include <vector>

namespace coreg {

/// The description of parameter `key` (SCOPE.NAME). std::logic_error for an unknown key: a
/// host that asks for one has a typo, not bad input.
const std::string& parameter_help(const std::string& key);

/// What job `job` does ("register", "calibrate kinematics"), in the same terms: the command's
/// description and the Python function's docstring. std::logic_error for an unknown job.
const std::string& job_help(const std::string& job);

/// Whether `key` (SCOPE.NAME) is a parameter.
bool is_parameter(const std::string& key);

/// NAME of SCOPE.NAME.
std::string parameter_name(const std::string& key);

/// Whether `name` is the NAME of some parameter.
bool is_parameter_name(const std::string& name);

/// `message` with every {name} of a parameter replaced by `name_of(name)`; other braces stay.
std::string name_parameters(std::string message,
                            const std::function<std::string(const std::string&)>& name_of);

/// Every key, sorted: for the test that each one is used and said in API terms.
std::vector<std::string> parameter_keys();

}  // namespace coreg
