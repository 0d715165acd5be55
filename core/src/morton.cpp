#include "coreg/core/morton.hpp"

#include <algorithm>
#include <limits>

namespace coreg {
namespace {

// Spreads the low 21 bits of v to every third bit (bit k to bit 3k).
std::uint64_t spread(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

std::vector<std::uint32_t> morton_order(const std::vector<float>& xyz) {
  const std::size_t n = xyz.size() / 3;
  float lo[3], hi[3];
  for (int d = 0; d < 3; ++d) {
    lo[d] = std::numeric_limits<float>::max();
    hi[d] = std::numeric_limits<float>::lowest();
  }
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], xyz[3 * i + d]);
      hi[d] = std::max(hi[d], xyz[3 * i + d]);
    }
  // One 64-bit key a point, the code above its index: as many bits an axis as the index
  // leaves (21 up to 2 million points, 10 at 2^32), one integer sort.
  int index_bits = 1;
  while (index_bits < 64 && (std::uint64_t{1} << index_bits) < n) ++index_bits;
  const int axis_bits = std::min(21, (64 - index_bits) / 3);
  const double cells = static_cast<double>((std::uint64_t{1} << axis_bits) - 1);
  double scale[3];
  for (int d = 0; d < 3; ++d) {
    const double span = static_cast<double>(hi[d]) - static_cast<double>(lo[d]);
    scale[d] = span > 0 ? cells / span : 0.0;
  }
  std::vector<std::uint64_t> keyed(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t code = 0;
    for (std::size_t d = 0; d < 3; ++d) {
      const double u =
          (static_cast<double>(xyz[3 * i + d]) - static_cast<double>(lo[d])) * scale[d];
      code |= spread(static_cast<std::uint64_t>(std::clamp(u, 0.0, cells))) << d;
    }
    keyed[i] = code << index_bits | i;
  }
  std::sort(keyed.begin(), keyed.end());
  const std::uint64_t mask = (std::uint64_t{1} << index_bits) - 1;
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(keyed[i] & mask);
  return order;
}

}  // namespace coreg
