#pragma once
// Point ids, compactly: every id's characters in one buffer and one 4-byte end offset an id. A
// million ids of about 7 characters take 11 MB here, 32 MB as std::strings (each 32 bytes even
// when short). Reads as a random-access range of std::string_view.
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <iterator>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "coreg/core/memory.hpp"

namespace coreg {

class IdList {
 public:
  /// The most characters all ids together may have (the offsets are 32-bit).
  static constexpr std::size_t max_chars = 0xffffffffu;

  class const_iterator {
   public:
    using iterator_category = std::random_access_iterator_tag;
    using value_type = std::string_view;
    using difference_type = std::ptrdiff_t;
    using pointer = void;
    using reference = std::string_view;
    const_iterator() = default;
    const_iterator(const IdList* list, std::size_t i) : list_(list), i_(i) {}
    std::string_view operator*() const { return (*list_)[i_]; }
    std::string_view operator[](difference_type k) const {
      return (*list_)[i_ + static_cast<std::size_t>(k)];
    }
    const_iterator& operator++() { return ++i_, *this; }
    const_iterator operator++(int) { return {list_, i_++}; }
    const_iterator& operator--() { return --i_, *this; }
    const_iterator operator--(int) { return {list_, i_--}; }
    const_iterator& operator+=(difference_type k) {
      i_ += static_cast<std::size_t>(k);
      return *this;
    }
    const_iterator& operator-=(difference_type k) {
      i_ -= static_cast<std::size_t>(k);
      return *this;
    }
    friend const_iterator operator+(const_iterator a, difference_type k) { return a += k; }
    friend const_iterator operator+(difference_type k, const_iterator a) { return a += k; }
    friend const_iterator operator-(const_iterator a, difference_type k) { return a -= k; }
    friend difference_type operator-(const const_iterator& a, const const_iterator& b) {
      return static_cast<difference_type>(a.i_) - static_cast<difference_type>(b.i_);
    }
    friend bool operator==(const const_iterator& a, const const_iterator& b) {
      return a.i_ == b.i_;
    }
    friend bool operator!=(const const_iterator& a, const const_iterator& b) {
      return a.i_ != b.i_;
    }
    friend bool operator<(const const_iterator& a, const const_iterator& b) { return a.i_ < b.i_; }
    friend bool operator>(const const_iterator& a, const const_iterator& b) { return a.i_ > b.i_; }
    friend bool operator<=(const const_iterator& a, const const_iterator& b) {
      return a.i_ <= b.i_;
    }
    friend bool operator>=(const const_iterator& a, const const_iterator& b) {
      return a.i_ >= b.i_;
    }

   private:
    const IdList* list_ = nullptr;
    std::size_t i_ = 0;
  };
  using iterator = const_iterator;
  using value_type = std::string_view;
  using size_type = std::size_t;

  IdList() = default;
  IdList(std::initializer_list<std::string_view> ids) {
    for (std::string_view id : ids) push_back(id);
  }
  IdList(const std::vector<std::string>& ids) {  // NOLINT: a list of ids converts
    for (const std::string& id : ids) push_back(id);
  }

  std::size_t size() const { return ends_.size(); }
  bool empty() const { return ends_.empty(); }
  /// All ids' characters together.
  std::size_t chars() const { return chars_.size(); }

  std::string_view operator[](std::size_t i) const {
    const std::size_t begin = i == 0 ? 0 : ends_[i - 1];
    return {chars_.data() + begin, ends_[i] - begin};
  }

  /// Hints that id i is read soon: its end offsets, or (reading them) its characters.
  void prefetch_offsets(std::size_t i) const { __builtin_prefetch(ends_.data() + (i ? i - 1 : 0)); }
  void prefetch_chars(std::size_t i) const {
    __builtin_prefetch(chars_.data() + (i ? ends_[i - 1] : 0));
  }

  /// Appends `id`; std::length_error when all ids together would exceed max_chars (readers
  /// check first, see fits()).
  void push_back(std::string_view id) {
    if (!fits(id.size())) throw std::length_error("IdList: more than 4 GiB of id characters");
    chars_.append(id.data(), id.size());
    ends_.push_back(static_cast<std::uint32_t>(chars_.size()));
  }
  /// Appends all of `other`'s ids; std::length_error when they do not fit (see fits()).
  void append(const IdList& other) {
    if (!fits(other.chars())) throw std::length_error("IdList: more than 4 GiB of id characters");
    const auto base = static_cast<std::uint32_t>(chars_.size());
    chars_.append(other.chars_);
    ends_.reserve(ends_.size() + other.ends_.size());
    for (const std::uint32_t e : other.ends_) ends_.push_back(base + e);
  }
  /// Whether an id of `n` more characters still fits.
  bool fits(std::size_t n) const { return n <= max_chars - chars_.size(); }

  /// Room for `ids` ids of `chars` characters in all (large buffers in huge pages).
  void reserve(std::size_t ids, std::size_t chars = 0) {
    ends_.reserve(ids);
    if (ends_.empty()) prefer_huge_pages(ends_.data(), ends_.capacity() * sizeof(std::uint32_t));
    if (chars) {
      chars_.reserve(chars);
      if (chars_.empty()) prefer_huge_pages(chars_.data(), chars_.capacity());
    }
  }
  /// Returns the unused capacity of both buffers.
  void shrink_to_fit() {
    chars_.shrink_to_fit();
    ends_.shrink_to_fit();
  }
  void clear() {
    chars_.clear();
    ends_.clear();
  }

  const_iterator begin() const { return {this, 0}; }
  const_iterator end() const { return {this, size()}; }

  std::vector<std::string> to_strings() const { return {begin(), end()}; }

  friend bool operator==(const IdList& a, const IdList& b) {
    return a.ends_ == b.ends_ && a.chars_ == b.chars_;
  }
  friend bool operator!=(const IdList& a, const IdList& b) { return !(a == b); }
  friend bool operator==(const IdList& a, const std::vector<std::string>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < b.size(); ++i)
      if (a[i] != b[i]) return false;
    return true;
  }
  friend bool operator==(const std::vector<std::string>& b, const IdList& a) { return a == b; }

 private:
  std::string chars_;
  std::vector<std::uint32_t> ends_;
};

}  // namespace coreg
