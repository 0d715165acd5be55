#pragma once
// Does the shape of the surfaces fix a cloud registration? A cloud fit pairs each source point
// with its nearest target point, and those pairs are not known correspondences: a point on a
// sphere pairs as well after any turn of the sphere. So the fit is judged by what the target's
// surface constrains where the source overlaps it, as in the degeneracy analysis of ICP (Zhang,
// Kaess and Singh 2016) and the point-to-plane covariance (Censi 2007).
//
// A small motion x = (w, v) about the overlap's centroid c moves a point p by w x (p - c) + v;
// only the part along the target's normal n at p moves it off the surface. Summed over the
// overlap, the squared normal part is x^T H x with H = sum J_p^T n n^T J_p (J_p = [-[p - c]x, I]),
// the squared whole motion x^T M x with M = sum J_p^T J_p. The generalised eigenvectors of
// H x = s M x are the motions the surface resists least to most; s in [0, 1] is the share of a
// motion's mean square that leaves the surface. A sphere has s = 0 for every rotation about its
// centre, a surface of revolution for the turn about its axis, a plane for the motions within it,
// parallel planes (a corridor) for the slide along them.
//
// The surface is taken from the target thinned to a voxel (the larger of 1/100 of its
// bounding-box diagonal and its point spacing), each thinned point's normal from its 20 nearest
// thinned neighbours, so that the sampling and the noise of a scan do not pass for shape: on
// shapes built with noise up to their point spacing the free motions measure sqrt(s) <= 0.08; on
// PCL's bunny pair and the Kinect pair the least-constrained ones 0.21 and 0.23.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "coreg/registration/posedness.hpp"

namespace coreg {

/// Judges a cloud registration's result: `moved` the source moved by the result, `overlap`
/// the source points that took part (empty: all), `target` the target cloud. Motions whose
/// constraint is below `policy.min_surface_constraint` are undetermined (how well the
/// residuals fix the rest is the pairs' posedness to judge: assess_posedness).
SurfaceDeterminacy assess_surface_determinacy(const Eigen::Matrix3Xd& moved,
                                              const std::vector<bool>& overlap,
                                              const Eigen::Matrix3Xd& target,
                                              const PosednessPolicy& policy, int threads);

}  // namespace coreg
