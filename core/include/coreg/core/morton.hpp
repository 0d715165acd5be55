#pragma once
// Points in the order of a Morton (Z-order) curve: near points near in the order, for searches
// and memory that touch neighbours in turn (the k-d tree's leaves and queries, the Delaunay
// insertion of the field maps).
#include <cstdint>
#include <vector>

namespace coreg {

/// The order that visits the points along a Morton curve of their bounding box (21 bits an axis
/// up to 2^21 points, 10 at 2^32); `xyz` holds x, y, z of each point in turn (at most 2^32 - 1
/// points; a flat axis, all 0, orders the others alone). Ties keep the input order.
std::vector<std::uint32_t> morton_order(const std::vector<float>& xyz);

}  // namespace coreg
