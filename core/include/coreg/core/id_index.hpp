#pragma once
// Ids looked up by value: an open-addressing table (linear probing, at least two 4-byte slots an
// id) over an IdList that it does not copy. A std::unordered_map or std::map would take a
// node (about 64 bytes) an id: 64 MB for a million points.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

#include "coreg/core/id_list.hpp"

namespace coreg {

/// Ids that are all plain decimal numbers (digits only, no leading zero, at most 9 digits: equal
/// as numbers exactly when equal as text) into `out`, as numbers; false (and `out` unspecified)
/// for any other id. Tables indexed by the number itself then stand in for an IdIndex.
bool numeric_ids(const IdList& ids, std::vector<std::uint32_t>& out);

/// {i, j}: ids[j] == ids[i], i < j, with the smallest such j; {npos, npos} when all differ
/// (IdIndex::duplicate(), by a table indexed by the number for numeric ids).
std::pair<std::size_t, std::size_t> first_duplicate(const IdList& ids);

class IdIndex {
 public:
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);

  /// Indexes `ids` (which must outlive this), in order; of equal ids the first is kept, and the
  /// first id met again is remembered (duplicate()).
  IdIndex(IdList&&) = delete;  // the ids must outlive the index
  explicit IdIndex(const IdList& ids) : ids_(ids) {
    if (ids.size() >= kEmpty) throw std::length_error("IdIndex: more than 2^32 - 2 ids");
    std::size_t slots = 16;
    while (slots < 2 * ids.size()) slots <<= 1;
    mask_ = slots - 1;
    slot_.assign(slots, kEmpty);
    Ahead ahead(*this, ids);
    for (std::size_t j = 0; j < ids.size(); ++j) {
      std::size_t h = ahead.next(j);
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
  std::size_t find(std::string_view id) const { return find_from(id, hash(id) & mask_); }

  /// find() of every key in turn: found(i, index or npos). A million lookups are bound by cache
  /// misses (table slot, then the id's offsets, then its characters), so the keys ahead have
  /// theirs fetched while this one is compared.
  template <typename Found>
  void find_each(const IdList& keys, Found&& found) const {
    Ahead ahead(*this, keys);
    for (std::size_t i = 0; i < keys.size(); ++i) found(i, find_from(keys[i], ahead.next(i)));
  }

  /// {i, j}: ids[j] == ids[i], i < j, with the smallest such j; {npos, npos} when all differ.
  /// {i, j}: ids[j] == ids[i], i < j, with the smallest such j; {npos, npos} when all differ.
  std::pair<std::size_t, std::size_t> duplicate() const { return duplicate_; }

 private:
  static constexpr std::uint32_t kEmpty = 0xffffffffu;
  // std::hash (libstdc++: MurmurHash2 of the bytes). A full-avalanche hash (MurmurHash3's
  // finaliser over the bytes as words) measured 3x slower on a million ids numbered 1 to N: for
  // such ids std::hash keeps neighbours near each other in the table, and lookups in id order
  // hit the cache.
  static std::size_t hash(std::string_view s) { return std::hash<std::string_view>()(s); }

  std::size_t find_from(std::string_view id, std::size_t h) const {
    for (; slot_[h] != kEmpty; h = (h + 1) & mask_)
      if (ids_[slot_[h]] == id) return slot_[h];
    return npos;
  }

  // The home slots of keys[i] in turn (next(i), i = 0, 1, ...), each hashed kAhead keys before
  // it is asked for and its slot prefetched then; kAhead / 2 keys ahead the id in that slot has
  // its offsets prefetched, kAhead / 4 ahead its characters.
  class Ahead {
   public:
    static constexpr std::size_t kAhead = 16;
    Ahead(const IdIndex& index, const IdList& keys) : index_(index), keys_(keys) {
      for (std::size_t i = 0; i < kAhead && i < keys.size(); ++i) start(i);
    }
    std::size_t next(std::size_t i) {
      const std::size_t h = home_[i % kAhead];
      touch(i + kAhead / 2, false);
      touch(i + kAhead / 4, true);
      if (i + kAhead < keys_.size()) start(i + kAhead);
      return h;
    }

   private:
    void start(std::size_t i) {
      home_[i % kAhead] = hash(keys_[i]) & index_.mask_;
      __builtin_prefetch(index_.slot_.data() + home_[i % kAhead]);
    }
    void touch(std::size_t i, bool chars) {
      if (i >= keys_.size()) return;
      const std::uint32_t s = index_.slot_[home_[i % kAhead]];
      if (s == kEmpty) return;
      if (chars)
        index_.ids_.prefetch_chars(s);
      else
        index_.ids_.prefetch_offsets(s);
    }
    const IdIndex& index_;
    const IdList& keys_;
    std::size_t home_[kAhead] = {};
  };

  const IdList& ids_;
  std::size_t mask_ = 0;
  std::vector<std::uint32_t> slot_;
  std::pair<std::size_t, std::size_t> duplicate_{npos, npos};
};

}  // namespace coreg
