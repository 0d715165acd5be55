#include "coreg/core/memory.hpp"

#include <sys/mman.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdint>

namespace coreg {

void prefer_huge_pages(void* data, std::size_t bytes) noexcept {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kPage = 4096;
  if (!data || bytes < (std::size_t{2} << 20)) return;
  // The whole pages inside the buffer (madvise wants a page-aligned start); the kernel then
  // uses huge pages for the 2 MiB-aligned parts of that range.
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

void release_large_blocks_when_freed() noexcept {
#if defined(__GLIBC__)
  // A threshold the program sets is never moved by glibc again.
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
#endif
}

}  // namespace coreg
