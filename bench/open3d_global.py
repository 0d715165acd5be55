#!/usr/bin/env python3
"""Open3D's global registration on the crop trials bench/global_vs_open3d wrote into DIR: FPFH on
a 0.05 m voxel grid (normals within 2 voxels, 30 neighbours at most; FPFH within 5 voxels, 100
at most), RANSAC over mutual feature matches (100,000 iterations, confidence 0.999, distance
1.5 voxels, edge-length and distance checkers), then point-to-plane ICP on every point (0.4
voxels), as Open3D's global-registration tutorial does it. One line per trial, reading
included in the time:  open3d SEED OK ROTATION_DEG TRANSLATION_MM SECONDS

    open3d_global.py DIR TRIALS
"""
import sys
import time

import numpy as np
import open3d as o3d

VOXEL = 0.05
reg = o3d.pipelines.registration


def read_pcd(path):
    """coreg's binary PCD of double x, y, z (Open3D 0.16 reads its doubles as zeros)."""
    with open(path, "rb") as f:
        n = 0
        while True:
            line = f.readline().decode().strip()
            if line.startswith("POINTS"):
                n = int(line.split()[1])
            if line.startswith("DATA"):
                assert line == "DATA binary", line
                break
        xyz = np.frombuffer(f.read(24 * n), dtype="<f8").reshape(n, 3).copy()
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))


def features(cloud):
    down = cloud.voxel_down_sample(VOXEL)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * VOXEL, max_nn=30))
    fpfh = reg.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * VOXEL, max_nn=100))
    return down, fpfh


def register(source, target):
    s, sf = features(source)
    t, tf = features(target)
    d = 1.5 * VOXEL
    coarse = reg.registration_ransac_based_on_feature_matching(
        s, t, sf, tf, True, d, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
         reg.CorrespondenceCheckerBasedOnDistance(d)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    for c in (source, target):
        c.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * VOXEL, max_nn=30))
    fine = reg.registration_icp(source, target, 0.4 * VOXEL, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    return fine.transformation


def error(T, truth_mm):
    T = np.array(T, float)
    T[:3, 3] *= 1000  # metres to mm
    d = T[:3, :3] @ truth_mm[:3, :3].T
    axis = [d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]
    rot = np.degrees(np.arctan2(0.5 * np.linalg.norm(axis), 0.5 * (np.trace(d) - 1)))
    return rot, np.linalg.norm(T[:3, 3] - truth_mm[:3, 3])


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    folder, trials = sys.argv[1], int(sys.argv[2])
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    o3d.utility.random.seed(1)
    for seed in range(1, trials + 1):
        stem = f"{folder}/trial{seed}"
        truth = np.loadtxt(stem + "_truth.txt")
        t0 = time.perf_counter()
        source = read_pcd(stem + "_source.pcd")
        target = read_pcd(stem + "_target.pcd")
        T = register(source, target)
        seconds = time.perf_counter() - t0
        rot, tra = error(T, truth)
        ok = int(rot < 0.5 and tra < 10)
        print(f"open3d {seed} {ok} {rot:.4f} {tra:.3f} {seconds:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
