"""Tables 1 and 2 of the shipped paper cell, and its accuracy map, from Python.

Usage: python3 examples/tables.py [DATASETS_DIR [OUT_DIR]]   (PYTHONPATH=<build>/python)
"""
import os
import sys

import coreg

data = sys.argv[1] if len(sys.argv) > 1 else "datasets"
out = sys.argv[2] if len(sys.argv) > 2 else os.path.join("out", "python-maps")
cell = os.path.join(data, "paper-cell")
report = coreg.compensate(os.path.join(cell, "tool.csv"), os.path.join(cell, "workpiece.csv"),
                          tool_base=os.path.join(cell, "tool_base.json"),
                          workpiece_base=os.path.join(cell, "workpiece_base.json"),
                          method="icp", reject="median:3")


def table(title, stats, primed):
    p = "'" if primed else ""
    print(f"{title} ({stats['n']} pairs; mm)")
    print(f"{'':8}{'mean':>11}{'min':>11}{'max':>11}{'sigma':>11}")
    for key, name in (("x", f"x{p}_e"), ("y", f"y{p}_e"), ("z", f"z{p}_e"), ("eps", f"eps{p}")):
        s = stats[key]
        print(f"{name:8}{s['mean']:11.4f}{s['min']:11.4f}{s['max']:11.4f}{s['std']:11.4f}")


table("Table 1: e = p_T - p_W, frame B_T", report.before, False)
table("Table 2: e' = p_T - inverse(C) p_W, inliers", report.after, True)
print("T_C (frame B_W), translation mm:", report.T_C[:3, 3].round(4))
files = coreg.draw_maps(report, out, views="3d", components="eps")
print("maps:", ", ".join(os.path.join(out, f) for f in files))
