#pragma once
// Large buffers and the kernel's pages.
#include <cstddef>
#include <vector>

namespace coreg {

/// Asks the kernel to back the buffer [data, data + bytes) with transparent huge pages (2 MiB)
/// where it can, before the buffer is first written: a million points fill about 40 MB, which
/// in 4 KiB pages is 10,000 page faults (a fifth of `coreg compensate`'s time on a VM), in huge
/// pages 20. Advice only: where the kernel has no THP, or keeps it off, nothing changes. Buffers
/// under 2 MiB are left alone (a huge page would mostly hold nothing).
void prefer_huge_pages(void* data, std::size_t bytes) noexcept;

/// v.reserve(n), a large new buffer in huge pages (prefer_huge_pages()); nothing when v has
/// room for n already.
template <typename T, typename A>
void reserve_huge(std::vector<T, A>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  prefer_huge_pages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace coreg
