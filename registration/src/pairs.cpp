#include "coreg/registration/pairs.hpp"

#include <algorithm>

#include "coreg/io/error.hpp"
#include "coreg/io/id_index.hpp"

namespace coreg {
namespace {

std::string list_ids(const std::vector<std::string>& ids) {
  std::string s;
  const std::size_t shown = std::min<std::size_t>(ids.size(), 20);
  for (std::size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + ids[i];
  if (ids.size() > shown) s += ", ... (" + std::to_string(ids.size()) + " in all)";
  return s;
}

// `take_source`/`take_target`: the same sets, whose coordinates and ids may be moved into the
// pairs (null: copied).
Pairs pair_impl(PointSet* take_source, PointSet* take_target, const PointSet& source,
                const PointSet& target, PairBy by, bool allow_unpaired,
                const std::string& source_flag, const std::string& target_flag,
                PairingReport* report) {
  Pairs p;
  if (by == PairBy::Order) {
    if (source.size() != target.size())
      throw InputError(source_flag + " " + source.source + " has " + std::to_string(source.size()) +
                       " points, " + target_flag + " " + target.source + " has " +
                       std::to_string(target.size()) + "; pairing by order needs the same number");
    if (take_source && take_source->has_ids()) {
      p.ids = std::move(take_source->ids);
    } else {
      p.ids.reserve(source.size());
      for (std::size_t i = 0; i < source.size(); ++i)
        p.ids.push_back(source.has_ids() ? source.ids[i] : std::to_string(i + 1));
    }
    p.source = take_source ? std::move(take_source->xyz) : source.xyz;
    p.target = take_target ? std::move(take_target->xyz) : target.xyz;
    return p;
  }
  for (const auto* s : {&source, &target})
    if (!s->has_ids())
      throw InputError((s == &source ? source_flag : target_flag) + " " + s->source +
                       ": has no id column, so points cannot be paired by id; name it with "
                       "--id-column, or pair by file order with --pair-by order");
  const IdIndex in_target(target.ids);
  std::vector<std::size_t> si;
  std::vector<std::size_t> ti;
  std::vector<std::string> only_source;
  std::vector<bool> used(target.size(), false);
  for (std::size_t i = 0; i < source.size(); ++i) {
    const std::size_t j = in_target.find(source.ids[i]);
    if (j == IdIndex::npos) {
      only_source.push_back(source.ids[i]);
      continue;
    }
    si.push_back(i);
    ti.push_back(j);
    used[j] = true;
  }
  std::vector<std::string> only_target;
  for (std::size_t j = 0; j < target.size(); ++j)
    if (!used[j]) only_target.push_back(target.ids[j]);
  if ((!only_source.empty() || !only_target.empty()) && !allow_unpaired) {
    std::string msg = "points without a partner (pair them, or skip them with --allow-unpaired):";
    if (!only_source.empty())
      msg += " only in " + source_flag + " " + source.source + ": " + list_ids(only_source) + ";";
    if (!only_target.empty())
      msg += " only in " + target_flag + " " + target.source + ": " + list_ids(only_target) + ";";
    msg.pop_back();
    throw InputError(msg);
  }
  if (report) {
    report->only_in_source = only_source;
    report->only_in_target = only_target;
  }
  p.target.resize(3, static_cast<Eigen::Index>(si.size()));
  for (std::size_t k = 0; k < si.size(); ++k)
    p.target.col(static_cast<Eigen::Index>(k)) = target.xyz.col(static_cast<Eigen::Index>(ti[k]));
  if (take_source && si.size() == source.size()) {
    // Every source point paired, in its order: its coordinates and ids are the pairs'.
    p.source = std::move(take_source->xyz);
    p.ids = std::move(take_source->ids);
    return p;
  }
  p.ids.reserve(si.size());
  p.source.resize(3, static_cast<Eigen::Index>(si.size()));
  for (std::size_t k = 0; k < si.size(); ++k) {
    p.source.col(static_cast<Eigen::Index>(k)) = source.xyz.col(static_cast<Eigen::Index>(si[k]));
    p.ids.push_back(source.ids[si[k]]);
  }
  return p;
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
