#include "coreg/registration/pairs.hpp"

#include <algorithm>
#include <cstdint>
#include <thread>

#include "coreg/core/error.hpp"
#include "coreg/core/id_index.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg {
namespace {

std::string list_ids(const std::vector<std::string>& ids) {
  std::string s;
  const std::size_t shown = std::min<std::size_t>(ids.size(), 20);
  for (std::size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + ids[i];
  if (ids.size() > shown) s += ", ... (" + std::to_string(ids.size()) + " in all)";
  return s;
}

// For each source id the index of the first equal target id, or `none`: through a table
// indexed by the number itself where both sets hold numeric ids no larger than 4 entries a
// point (16 bytes a point at most; a million lookups in id order then read it in order),
// otherwise through an IdIndex.
template <typename Found>
void find_partners(const IdList& source, const IdList& target, Found&& found) {
  std::vector<std::uint32_t> ks, kt;
  if (numeric_ids(source, ks) && numeric_ids(target, kt)) {
    std::uint32_t top = 0;
    for (const auto* k : {&ks, &kt})
      for (const std::uint32_t v : *k) top = std::max(top, v);
    if (top <= 4 * (source.size() + target.size()) + 1024) {
      constexpr std::uint32_t kFree = 0xffffffffu;
      std::vector<std::uint32_t> at;
      reserve_huge(at, std::size_t{top} + 1);
      at.assign(std::size_t{top} + 1, kFree);
      for (std::size_t j = 0; j < kt.size(); ++j)
        if (at[kt[j]] == kFree) at[kt[j]] = static_cast<std::uint32_t>(j);
      kt = {};
      for (std::size_t i = 0; i < ks.size(); ++i)
        found(i, at[ks[i]] == kFree ? IdIndex::npos : std::size_t{at[ks[i]]});
      return;
    }
  }
  const IdIndex in_target(target);
  in_target.find_each(source, found);
}

// Pairing by order is for files without ids; where both have ids, row i must carry the same id
// in both, or the rows do not belong together.
void check_order_ids(const PointSet& source, const PointSet& target, const std::string& source_flag,
                     const std::string& target_flag) {
  if (!source.has_ids() || !target.has_ids()) return;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (source.ids[i] == target.ids[i]) continue;
    auto line = [&](const PointSet& s) {
      return i < s.lines.size() ? s.source + ":" + std::to_string(s.lines[i]) : s.source;
    };
    throw InputError(target_flag + " " + line(target), 0, "id",
                     "pairing by order, point " + std::to_string(i + 1) + " has id '" +
                         std::string(target.ids[i]).substr(0, 80) + "' here but '" +
                         std::string(source.ids[i]).substr(0, 80) + "' in " + source_flag + " " +
                         line(source) + ": the files list different points in row " +
                         std::to_string(i + 1) +
                         "; pair them by id (the default), or read no ids from one of them");
  }
}

// `take_source`/`take_target`: the same sets, whose coordinates and ids may be moved into the
// pairs (null: copied).
// The sets' line numbers serve their readers' messages only: gone once those are checked.
void forget_lines(PointSet* take_source, PointSet* take_target) {
  if (take_source) take_source->lines = {};
  if (take_target) take_target->lines = {};
}

void check_order(const PointSet& source, const PointSet& target, const std::string& source_flag,
                 const std::string& target_flag) {
  if (source.size() != target.size())
    throw InputError(source_flag + " " + source.source + " has " + std::to_string(source.size()) +
                     " points, " + target_flag + " " + target.source + " has " +
                     std::to_string(target.size()) + "; pairing by order needs the same number");
  check_order_ids(source, target, source_flag, target_flag);
}

// Row i with row i: the ids are the source's (or the row numbers).
Pairs pair_by_order(PointSet* take_source, PointSet* take_target, const PointSet& source,
                    const PointSet& target) {
  Pairs p;
  if (take_source && take_source->has_ids()) {
    p.ids = std::move(take_source->ids);
  } else {
    p.ids.reserve(source.size());
    for (std::size_t i = 0; i < source.size(); ++i)
      if (source.has_ids())
        p.ids.push_back(source.ids[i]);
      else
        p.ids.push_back(std::to_string(i + 1));
  }
  p.source = take_source ? std::move(take_source->xyz) : source.xyz;
  p.target = take_target ? std::move(take_target->xyz) : target.xyz;
  return p;
}

constexpr std::uint32_t kNone = 0xffffffffu;

// partner[i]: the target index of source point i, or kNone; the ids in one set only.
struct Partners {
  std::vector<std::uint32_t> partner;
  std::size_t matched = 0;
  std::vector<std::string> only_source, only_target;
};

Partners find_partners_by_id(const PointSet& source, const PointSet& target) {
  Partners m;
  reserve_huge(m.partner, source.size());
  m.partner.assign(source.size(), kNone);
  std::vector<bool> used(target.size(), false);
  find_partners(source.ids, target.ids, [&](std::size_t i, std::size_t j) {
    if (j == IdIndex::npos) {
      m.only_source.emplace_back(source.ids[i]);
      return;
    }
    m.partner[i] = static_cast<std::uint32_t>(j);
    used[j] = true;
    ++m.matched;
  });
  if (m.matched < target.size())
    for (std::size_t j = 0; j < target.size(); ++j)
      if (!used[j]) m.only_target.emplace_back(target.ids[j]);
  return m;
}

void refuse_unpaired(const Partners& m, const PointSet& source, const PointSet& target,
                     const std::string& source_flag, const std::string& target_flag) {
  if (m.only_source.empty() && m.only_target.empty()) return;
  std::string msg = "points without a partner (pair them, or skip them with {allow_unpaired}):";
  if (!m.only_source.empty())
    msg += " only in " + source_flag + " " + source.source + ": " + list_ids(m.only_source) + ";";
  if (!m.only_target.empty())
    msg += " only in " + target_flag + " " + target.source + ": " + list_ids(m.only_target) + ";";
  msg.pop_back();
  throw InputError(msg);
}

// The target's columns gathered into the source's order. Not in place: following a
// permutation's cycles reads one column after another at addresses known only from the last
// (about 70 ns each here, a million in a row); a gather knows every address at once, at the cost
// of the target's coordinates once more while it runs.
Eigen::Matrix3Xd gather_targets(const Partners& m, const Eigen::Matrix3Xd& from) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(m.matched));
  prefer_huge_pages(out.data(), sizeof(double) * 3 * m.matched);
  if (m.matched == m.partner.size()) {
    parallel_chunks(m.matched,
                            hardware_threads(),
                            std::size_t{1} << 16, [&](std::size_t b, std::size_t e) {
                              for (std::size_t i = b; i < e; ++i)
                                out.col(static_cast<Eigen::Index>(i)) =
                                    from.col(static_cast<Eigen::Index>(m.partner[i]));
                            });
    return out;
  }
  Eigen::Index k = 0;
  for (std::size_t i = 0; i < m.partner.size(); ++i)
    if (m.partner[i] != kNone) out.col(k++) = from.col(static_cast<Eigen::Index>(m.partner[i]));
  return out;
}

// The same ids in both sets. The index and the target's ids are gone before any coordinates are
// gathered, so that pairing a million points by id costs the two files, 4 bytes a point and the
// target's coordinates once more.
Pairs pair_by_id(PointSet* take_source, PointSet* take_target, const PointSet& source,
                 const PointSet& target, bool allow_unpaired, const std::string& source_flag,
                 const std::string& target_flag, PairingReport* report) {
  for (const auto* s : {&source, &target})
    if (!s->has_ids())
      throw InputError((s == &source ? source_flag : target_flag) + " " + s->source +
                       ": has no id column, so points cannot be paired by id; name it with "
                       "{id_column}, or pair by file order with {pair_by} order");
  Partners m = find_partners_by_id(source, target);
  if (!allow_unpaired) refuse_unpaired(m, source, target, source_flag, target_flag);
  if (report) {
    report->only_in_source = std::move(m.only_source);
    report->only_in_target = std::move(m.only_target);
  }
  if (take_target) take_target->ids = IdList();
  Pairs p;
  p.target = gather_targets(m, target.xyz);
  if (take_target) take_target->xyz = Eigen::Matrix3Xd();
  if (take_source && m.matched == source.size()) {
    // Every source point paired, in its order: its coordinates and ids are the pairs'.
    p.source = std::move(take_source->xyz);
    p.ids = std::move(take_source->ids);
    return p;
  }
  p.ids.reserve(m.matched);
  p.source.resize(3, static_cast<Eigen::Index>(m.matched));
  Eigen::Index k = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (m.partner[i] == kNone) continue;
    p.source.col(k++) = source.xyz.col(static_cast<Eigen::Index>(i));
    p.ids.push_back(source.ids[i]);
  }
  return p;
}

Pairs pair_impl(PointSet* take_source, PointSet* take_target, const PointSet& source,
                const PointSet& target, PairBy by, bool allow_unpaired,
                const std::string& source_flag, const std::string& target_flag,
                PairingReport* report) {
  if (by == PairBy::Order) {
    check_order(source, target, source_flag, target_flag);
    forget_lines(take_source, take_target);
    return pair_by_order(take_source, take_target, source, target);
  }
  forget_lines(take_source, take_target);
  return pair_by_id(take_source, take_target, source, target, allow_unpaired, source_flag,
                    target_flag, report);
}

}  // namespace

Pairs pair_points(const PointSet& source, const PointSet& target, PairBy by, bool allow_unpaired,
                  const std::string& source_flag, const std::string& target_flag,
                  PairingReport* report) {
  return pair_impl(nullptr, nullptr, source, target, by, allow_unpaired, source_flag, target_flag,
                   report);
}

Pairs pair_points(PointSet&& source, PointSet&& target, PairBy by, bool allow_unpaired,
                  const std::string& source_flag, const std::string& target_flag,
                  PairingReport* report) {
  return pair_impl(&source, &target, source, target, by, allow_unpaired, source_flag, target_flag,
                   report);
}

Eigen::Matrix3Xd select_columns(const Eigen::Matrix3Xd& m, const std::vector<bool>& keep) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(std::count(keep.begin(), keep.end(), true)));
  Eigen::Index k = 0;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) out.col(k++) = m.col(static_cast<Eigen::Index>(i));
  return out;
}

}  // namespace coreg
