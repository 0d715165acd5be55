#include "coreg/registration/rejection.hpp"

#include <algorithm>
#include <mutex>
#include <stdexcept>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "rejectors/rejectors.hpp"

namespace coreg {
namespace {

std::mutex g_mutex;

std::vector<RejectorKind>& registry() {
  // coreg's own rules, each in its own file under src/rejectors/: a new one is a file and a
  // line here.
  static std::vector<RejectorKind> kinds = {
      detail::distance_rejector(),
      detail::median_rejector(),
      detail::ransac_rejector(),
      detail::trimmed_rejector(),
  };
  return kinds;
}

std::string kinds_list() {
  std::string s = "none";
  for (const RejectorKind& k : registry()) s += ", " + k.kind + ":" + k.value;
  return s;
}

}  // namespace

std::vector<bool> Rejector::keep(const Eigen::VectorXd& residual_mm) const {
  return std::vector<bool>(static_cast<std::size_t>(residual_mm.size()), true);
}

std::vector<bool> Rejector::keep_pairs(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd&,
                                       bool& found) const {
  found = true;
  return std::vector<bool>(static_cast<std::size_t>(source.cols()), true);
}

void register_rejector(RejectorKind kind) {
  const std::lock_guard<std::mutex> lock(g_mutex);
  for (const RejectorKind& k : registry())
    if (k.kind == kind.kind)
      throw std::logic_error("register_rejector: '" + kind.kind + "' is registered already");
  if (kind.kind.empty() || kind.kind == "none" || !kind.make)
    throw std::logic_error("register_rejector: a rule needs a kind other than none and a factory");
  registry().push_back(std::move(kind));
}

std::vector<RejectorKind> rejector_kinds() {
  const std::lock_guard<std::mutex> lock(g_mutex);
  return registry();
}

std::shared_ptr<const Rejector> make_rejector(const std::string& spec,
                                              const RejectorOptions& options) {
  if (spec.empty() || spec == "none") return nullptr;
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  RejectorKind found;
  {
    const std::lock_guard<std::mutex> lock(g_mutex);
    for (const RejectorKind& k : registry())
      if (k.kind == kind) found = k;
    if (!found.make)
      throw InputError("--reject: " + quote_text(spec) + " is not one of " + kinds_list());
  }
  if (colon == std::string::npos)
    throw InputError("--reject " + spec + ": needs a value, e.g. " + found.example);
  TextFormat f;
  f.decimal = Decimal::Point;
  const double value = parse_number(spec.substr(colon + 1), f, "--reject", 0, "");
  return found.make(value, spec, options);
}

}  // namespace coreg
