#!/usr/bin/env python3
"""`coreg compensate --method kabsch --no-json-points --bootstrap 0 --folds 0` (and with every default, and map and report on its JSON) end to end against bench/numpy_kabsch.py on the same two
`id,x,y,z` CSV files of PAIRS points (the workpiece file in another order, so that pairing by id
is real work): wall time (median of alternating repeats), peak resident memory of each process
(getrusage of the child), the ratio, and how far the transforms differ.
Usage: compensate_vs_numpy.py COREG PAIRS REPEATS SCRATCH_DIR"""
import json
import os
import subprocess
import sys
import time

import numpy as np

coreg, n, repeats, scratch = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
here = os.path.dirname(os.path.abspath(__file__))
os.makedirs(scratch, exist_ok=True)
tool, work = os.path.join(scratch, "tool.csv"), os.path.join(scratch, "workpiece.csv")
base, out = os.path.join(scratch, "identity.txt"), os.path.join(scratch, "compensation.json")

rng = np.random.default_rng(20261216)
p = rng.uniform(-500, 500, (n, 3)) + [1500.0, -300.0, 400.0]
angle, axis = 0.004, np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
q = p @ R.T + [3.4, 2.3, 2.7] + rng.normal(0, 0.05, (n, 3))
ids = np.arange(1, n + 1)
order = rng.permutation(n)
for path, ii, xyz in ((tool, ids, p), (work, ids[order], q[order])):
    with open(path, "w") as f:
        f.write("id,x,y,z\n")
        np.savetxt(f, np.column_stack([ii, xyz]), fmt=["%d", "%.4f", "%.4f", "%.4f"], delimiter=",")
with open(base, "w") as f:
    f.write("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
size_mb = (os.path.getsize(tool) + os.path.getsize(work)) / 1e6


def run(cmd, env=None):
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"compensate_vs_numpy: {cmd[0]} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, proc.stdout


# The child of a fork starts as a copy of its parent, and Linux keeps the larger resident size
# of the two across exec: forked from this script (which holds the arrays above) every child
# would report this script's size. So a fresh interpreter of about 10 MB forks and waits for
# the command, and prints the peak the kernel recorded for it.
PEAK = """
import os, sys
pid = os.fork()
if pid == 0:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    os.execv(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
print(status, usage.ru_maxrss)
"""


def peak_mb(cmd, env=None):
    """Peak resident memory of one run of cmd (MB of 1e6 bytes), from the kernel's rusage."""
    out = subprocess.run([sys.executable, "-c", PEAK, *cmd], capture_output=True, text=True,
                         check=True, env=env).stdout.split()
    if out[0] != "0":
        sys.exit(f"compensate_vs_numpy: {cmd[0]} failed (status {out[0]})")
    return int(out[1]) * 1024 / 1e6  # ru_maxrss is in KiB


coreg_cmd = [coreg, "compensate", "--tool", tool, "--workpiece", work, "--frame", "B_T",
             "--base", base, "--method", "kabsch", "--json", out, "--no-json-points",
             "--bootstrap", "0", "--folds", "0"]  # the numpy script has no uncertainty; the covariance stays
defaults_cmd = [coreg, "compensate", "--tool", tool, "--workpiece", work, "--frame", "B_T",
                "--base", base, "--json", out + ".defaults"]  # svd, bootstrap 200, 5 folds, points
numpy_cmd = [sys.executable, os.path.join(here, "numpy_kabsch.py"), tool, work]
wc_cmd = ["/usr/bin/wc", "-l", tool, work]
# Every default, with and without the per-pair points in the JSON: in the same alternating
# repeats as the rest, so that each ratio is of two medians of the same stretch of time.
lean_cmd = defaults_cmd[:-1] + [out + ".lean", "--no-json-points"]
tc, tn, tw, tdp, tdl = [], [], [], [], []
for _ in range(repeats):
    tc.append(run(coreg_cmd)[0])
    wall, text = run(numpy_cmd)
    tn.append(wall)
    tw.append(run(wc_cmd)[0])
    tdp.append(run(defaults_cmd)[0])
    tdl.append(run(lean_cmd)[0])
td_points, td = float(np.median(tdp)), float(np.median(tdl))
md_points, md = peak_mb(defaults_cmd), peak_mb(lean_cmd)
mc, mn = peak_mb(coreg_cmd), peak_mb(numpy_cmd)
# The readers of that JSON (its per-pair array read as it is parsed): map (one view, one
# component) and report (every figure), peak memory and wall time of one run each.
readers = {}
for name, cmd in (("map --view xy --component eps",
                   [coreg, "map", "--compensation", out + ".defaults", "--view", "xy",
                    "--component", "eps", "-o", os.path.join(scratch, "maps")]),
                  ("report", [coreg, "report", "--compensation", out + ".defaults",
                              "-o", os.path.join(scratch, "report")])):
    t0 = time.perf_counter()
    mb = peak_mb(cmd)
    readers[name] = (time.perf_counter() - t0, mb)
Tn = np.array(text.split(), float).reshape(4, 4)
with open(out) as f:
    Tc = np.array(json.load(f)["C_B_T"]["matrix"], float)
d = Tc[:3, :3] @ Tn[:3, :3].T
rot = np.arctan2(0.5 * np.linalg.norm([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]),
                 0.5 * (np.trace(d) - 1))
med = lambda v: float(np.median(v))
raw_mb = 48.0 * n / 1e6
print(f"# compensate end to end, {n} pairs by id from CSV ({size_mb:.0f} MB of text), "
      f"{repeats} repeats")
print(f"  numpy script (loadtxt, intersect1d, SVD) : {1e3 * med(tn):9.1f} ms, peak {mn:6.1f} MB")
print(f"  coreg compensate --method kabsch         : {1e3 * med(tc):9.1f} ms, peak {mc:6.1f} MB "
      f"({mc / raw_mb:.2f} x the {raw_mb:.0f} MB of coordinates)")
print(f"  coreg compensate, every default, no points: {1e3 * td:9.1f} ms, peak {md:6.1f} MB "
      f"(kabsch, bootstrap 200, 5 folds; ratio numpy / coreg {med(tn) / td:.2f})")
print(f"  coreg compensate, every default           : {1e3 * td_points:9.1f} ms, peak "
      f"{md_points:6.1f} MB (the JSON with every pair: "
      f"{os.path.getsize(out + '.defaults') / 1e6:.0f} MB; ratio numpy / coreg "
      f"{med(tn) / td_points:.2f})")
for name, (wall, mb) in readers.items():
    print(f"  coreg {name} on that JSON: {wall:6.1f} s, peak {mb:6.1f} MB")
print(f"  wc -l of both files                      : {1e3 * med(tw):9.1f} ms")
print(f"  ratio numpy / coreg: {med(tn) / med(tc):.2f}")
print(f"  difference coreg vs numpy: rotation {rot:.3g} rad, "
      f"translation {np.linalg.norm(Tc[:3, 3] - Tn[:3, 3]):.3g} mm")
