#pragma once
// Ids looked up by value: an open-addressing table (linear probing, at least two 4-byte slots an
// id) over a vector of ids that it does not copy. A std::unordered_map or std::map would take a
// node (about 64 bytes) an id: 64 MB for a million points.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace coreg {

class IdIndex {
 public:
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);

  /// Indexes `ids` (which must outlive this), in order; of equal ids the first is kept, and the
  /// first id met again is remembered (duplicate()).
  explicit IdIndex(const std::vector<std::string>& ids) : ids_(ids) {
    if (ids.size() >= kEmpty) throw std::length_error("IdIndex: more than 2^32 - 2 ids");
    std::size_t slots = 16;
    while (slots < 2 * ids.size()) slots <<= 1;
    mask_ = slots - 1;
    slot_.assign(slots, kEmpty);
    for (std::size_t j = 0; j < ids.size(); ++j) {
      std::size_t h = hash_(ids[j]) & mask_;
      for (; slot_[h] != kEmpty; h = (h + 1) & mask_)
        if (ids_[slot_[h]] == ids[j]) break;
      if (slot_[h] == kEmpty) {
        slot_[h] = static_cast<std::uint32_t>(j);
      } else if (duplicate_.second == npos) {
        duplicate_ = {slot_[h], j};
      }
    }
  }

  /// The index of the (first) id equal to `id`, or npos.
  std::size_t find(const std::string& id) const {
    for (std::size_t h = hash_(id) & mask_; slot_[h] != kEmpty; h = (h + 1) & mask_)
      if (ids_[slot_[h]] == id) return slot_[h];
    return npos;
  }

  /// {i, j}: ids[j] == ids[i], i < j, with the smallest such j; {npos, npos} when all differ.
  std::pair<std::size_t, std::size_t> duplicate() const { return duplicate_; }

 private:
  static constexpr std::uint32_t kEmpty = 0xffffffffu;
  const std::vector<std::string>& ids_;
  std::hash<std::string> hash_;
  std::size_t mask_ = 0;
  std::vector<std::uint32_t> slot_;
  std::pair<std::size_t, std::size_t> duplicate_{npos, npos};
};

}  // namespace coreg
