// Fits the paper's compensation from three-and-more pairs through the installed coreg library
// and prints T_C (translation mm, rotation deg): "-1.81 6.96 1.41 0.16 0 0.12" expected.
#include <cmath>
#include <coreg/core/pose.hpp>
#include <coreg/registration/compensation.hpp>
#include <cstdio>

int main() {
  const Eigen::Isometry3d B = coreg::pose_from_deg({3.18, -1319.28, 0.17}, {0.0, 0.01, 0.26});
  const Eigen::Isometry3d T_C = coreg::pose_from_deg({-1.81, 6.96, 1.41}, {0.16, 0.0, 0.12});
  coreg::Pairs pairs;
  pairs.source.resize(3, 8);
  for (int i = 0; i < 8; ++i)
    pairs.source.col(i) =
        Eigen::Vector3d(300 + 100 * (i & 1), -800 + 200 * ((i >> 1) & 1), 200 + 300 * (i >> 2));
  pairs.target = (B * T_C * B.inverse()) * pairs.source;
  for (int i = 0; i < 8; ++i) pairs.ids.push_back(std::to_string(i + 1));
  const coreg::CompensationResult r = coreg::compensate(pairs, B, {});
  if (!r.fit.usable()) return 1;
  const Eigen::Vector3d t = r.T_C.translation();
  const Eigen::Vector3d a = coreg::rotation_to_deg(r.T_C.linear());
  // Rounded to 1e-6 (adding +0.0 turns a rounded -0 into 0).
  auto r6 = [](double v) { return std::round(v * 1e6) / 1e6 + 0.0; };
  std::printf("%.6f %.6f %.6f %.6f %.6f %.6f\n", r6(t.x()), r6(t.y()), r6(t.z()), r6(a.x()),
              r6(a.y()), r6(a.z()));
  return 0;
}
