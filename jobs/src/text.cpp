#include "coreg/jobs/text.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {

std::string stats_table(const std::string& title, const DeviationStats& s, bool primed) {
  std::ostringstream o;
  o << title << " (" << s.n << " pairs; mm; sigma is the sample standard deviation, N - 1)\n";
  o << std::setw(8) << "" << std::setw(11) << "mean" << std::setw(11) << "min" << std::setw(11)
    << "max" << std::setw(11) << "sigma" << '\n';
  const std::string p = primed ? "'" : "";
  auto row = [&](const std::string& name, const ComponentStats& c) {
    o << std::setw(8) << std::left << name << std::right << std::fixed << std::setprecision(4)
      << std::setw(11) << c.mean << std::setw(11) << c.min << std::setw(11) << c.max
      << std::setw(11) << (std::isfinite(c.std) ? format_fixed(c.std, 4) : "-") << '\n';
  };
  row("x" + p + "_e", s.x);
  row("y" + p + "_e", s.y);
  row("z" + p + "_e", s.z);
  row("eps" + p, s.eps);
  return o.str();
}

std::string pose_line(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  const Eigen::Vector3d r = rotation_to_deg(T.linear());
  std::ostringstream o;
  o << std::fixed << std::setprecision(4) << "t = (" << t.x() << ", " << t.y() << ", " << t.z()
    << ") mm, r = (" << r.x() << ", " << r.y() << ", " << r.z() << ") deg";
  return o.str();
}

}  // namespace coreg
