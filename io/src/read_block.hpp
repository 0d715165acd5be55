#pragma once
// Shared by coreg_io's text readers (private): how much to read at a time.
#include <algorithm>
#include <cstddef>
#include <cstdio>

namespace coreg::detail {

// 64 KiB, or the size of the rest of the file plus one when that is smaller (so that a small
// file costs no big buffer, and its first read already meets the end). Leaves the position as
// it was; a stream that cannot seek gets 64 KiB.
inline std::size_t read_block(std::FILE* f) {
  constexpr std::size_t kBlock = std::size_t{1} << 16;
  const long at = std::ftell(f);
  if (at < 0 || std::fseek(f, 0, SEEK_END) != 0) return kBlock;
  const long end = std::ftell(f);
  std::fseek(f, at, SEEK_SET);
  if (end < at) return kBlock;
  return std::min(kBlock, static_cast<std::size_t>(end - at) + 1);
}

}  // namespace coreg::detail
