#!/usr/bin/env python3
"""Open3D's point-to-point ICP on the same files with the same parameters as bench/register_vs_pcl:
the median time of REPEATS runs (reading the files, removing NaN, registering, evaluating) and
the transform, printed as 16 numbers for comparison.

    open3d_icp.py SOURCE TARGET MAX_ITERATIONS MAX_CORRESPONDENCE_M REPEATS
"""
import statistics
import sys
import time

import numpy as np
import open3d as o3d


def main() -> int:
    if len(sys.argv) != 6:
        print(__doc__, file=sys.stderr)
        return 2
    src, tgt = sys.argv[1], sys.argv[2]
    iters, mcd, repeats = int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    total, reg = [], []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        s = o3d.io.read_point_cloud(src, remove_nan_points=True, remove_infinite_points=True)
        t = o3d.io.read_point_cloud(tgt, remove_nan_points=True, remove_infinite_points=True)
        t1 = time.perf_counter()
        result = o3d.pipelines.registration.registration_icp(
            s, t, mcd, np.identity(4),
            o3d.pipelines.registration.TransformationEstimationPointToPoint(),
            # Open3D stops when fitness and RMSE change by less than these; 0 runs to the cap.
            o3d.pipelines.registration.ICPConvergenceCriteria(
                relative_fitness=0.0, relative_rmse=0.0, max_iteration=iters))
        t2 = time.perf_counter()
        total.append(t2 - t0)
        reg.append(t2 - t1)
    print(f"open3d {o3d.__version__}: {1e3 * statistics.median(total):.2f} ms end to end, "
          f"{1e3 * statistics.median(reg):.2f} ms registration, {len(s.points)} -> {len(t.points)} "
          f"points, fitness {result.fitness:.6f}, inlier RMSE {result.inlier_rmse:.6g} m")
    print("T " + " ".join(repr(float(v)) for v in np.asarray(result.transformation).ravel()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
