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

/// Makes every heap block of 1 MiB or more a mapping of its own, returned to the kernel when it
/// is freed. glibc does so above its mmap threshold, but raises that threshold to the size of
/// each such block freed (up to 32 MiB): once the readers' first large buffer is gone, buffers
/// of a few MiB come from the heap and stay resident after they are freed (in `coreg
/// compensate` 5-12 MB more at its peak). Process-wide and for good, so a command that reads
/// and pairs large files calls it, not the library: a loop that allocates a large block each
/// pass (PCL's ICP copies its correspondences every iteration) would pay the kernel's page
/// faults for each. Nothing outside glibc.
void release_large_blocks_when_freed() noexcept;

/// v.reserve(n), a large new buffer in huge pages (prefer_huge_pages()); nothing when v has
/// room for n already.
template <typename T, typename A>
void reserve_huge(std::vector<T, A>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  prefer_huge_pages(v.data(), v.capacity() * sizeof(T));
}

/// m.resize(rows, cols) for an Eigen matrix, its contents left undefined, a large new buffer in
/// huge pages (prefer_huge_pages()); nothing when m has that shape already.
template <typename Matrix>
void resize_huge(Matrix& m, std::ptrdiff_t rows, std::ptrdiff_t cols) {
  if (m.rows() == rows && m.cols() == cols) return;
  m.resize(rows, cols);
  prefer_huge_pages(m.data(), static_cast<std::size_t>(m.size()) * sizeof(*m.data()));
}

/// v.resize(n), a large new buffer in huge pages (reserve_huge()).
template <typename T, typename A>
void resize_huge(std::vector<T, A>& v, std::size_t n) {
  reserve_huge(v, n);
  v.resize(n);
}

}  // namespace coreg
