#include "coreg/core/id_index.hpp"

#include <algorithm>
#include <atomic>

#include "coreg/core/memory.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg {
namespace {

// The id as a number, or false: digits only, at most 9 of them, no leading zero.
bool id_number(std::string_view s, std::uint32_t& v) {
  if (s.empty() || s.size() > 9 || (s[0] == '0' && s.size() > 1)) return false;
  v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
    v = 10 * v + static_cast<std::uint32_t>(c - '0');
  }
  return true;
}

}  // namespace

bool numeric_ids(const IdList& ids, std::vector<std::uint32_t>& out) {
  reserve_huge(out, ids.size());
  out.resize(ids.size());
  // In blocks on every core; the first id that is no number stops them all.
  std::atomic<bool> numeric{true};
  parallel_chunks(ids.size(), hardware_threads(), std::size_t{1} << 16,
                  [&](std::size_t b, std::size_t e) {
                    for (std::size_t i = b; i < e && numeric.load(std::memory_order_relaxed); ++i)
                      if (!id_number(ids[i], out[i])) numeric = false;
                  });
  return numeric;
}

std::pair<std::size_t, std::size_t> first_duplicate(const IdList& ids) {
  std::vector<std::uint32_t> k;
  if (numeric_ids(ids, k)) {
    std::uint32_t top = 0;
    for (const std::uint32_t v : k) top = std::max(top, v);
    if (top <= 4 * ids.size() + 1024) {  // at most 16 bytes a point
      constexpr std::uint32_t kFree = 0xffffffffu;
      std::vector<std::uint32_t> first;
      reserve_huge(first, std::size_t{top} + 1);
      first.assign(std::size_t{top} + 1, kFree);
      for (std::size_t j = 0; j < k.size(); ++j) {
        if (first[k[j]] != kFree) return {first[k[j]], j};
        first[k[j]] = static_cast<std::uint32_t>(j);
      }
      return {IdIndex::npos, IdIndex::npos};
    }
  }
  return IdIndex(ids).duplicate();
}

}  // namespace coreg
