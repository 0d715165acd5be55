#pragma once
// Pairing two point sets: by id (the default when both have ids) or by file order (only when
// asked).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "coreg/core/point_set.hpp"

namespace coreg {

enum class PairBy { Id, Order };

/// Corresponding points: column i of `source` belongs with column i of `target`.
struct Pairs {
  Eigen::Matrix3Xd source;  ///< mm
  Eigen::Matrix3Xd target;  ///< mm
  IdList ids;               ///< the shared id, or the 1-based position when paired by order
  std::size_t size() const { return ids.size(); }
};

struct PairingReport {
  std::vector<std::string> only_in_source;  ///< ids skipped with allow_unpaired
  std::vector<std::string> only_in_target;
};

/// Pairs `source` with `target`. By id: the order of `source` is kept; ids in one set only are an
/// InputError listing them, unless `allow_unpaired` (then they are skipped and listed in
/// `report`). By order: the sets must have the same size. `source_flag`/`target_flag` name the
/// files in messages ("--tool").
Pairs pair_points(const PointSet& source, const PointSet& target, PairBy by, bool allow_unpaired,
                  const std::string& source_flag, const std::string& target_flag,
                  PairingReport* report = nullptr);
/// The same, taking the sets' coordinates and ids into the pairs instead of copying them where
/// it can (by order; by id when every source point has a partner); the sets are left valid but
/// unspecified.
Pairs pair_points(PointSet&& source, PointSet&& target, PairBy by, bool allow_unpaired,
                  const std::string& source_flag, const std::string& target_flag,
                  PairingReport* report = nullptr);

/// The columns of `m` whose flag in `keep` is set, in order.
Eigen::Matrix3Xd select_columns(const Eigen::Matrix3Xd& m, const std::vector<bool>& keep);

}  // namespace coreg
