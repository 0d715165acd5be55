#!/usr/bin/env python3
"""What a user would otherwise write: two `id,x,y,z` CSV files read with np.loadtxt, paired by
id, then Kabsch (SVD of the 3x3 covariance). Prints the 4x4 transform (workpiece = T tool) as 16
numbers. Usage: numpy_kabsch.py TOOL.csv WORKPIECE.csv"""
import sys

import numpy as np


def load(path):
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    return a[:, 0].astype(np.int64), a[:, 1:4]


ids_t, p = load(sys.argv[1])
ids_w, q = load(sys.argv[2])
common, it, iw = np.intersect1d(ids_t, ids_w, assume_unique=True, return_indices=True)
p, q = p[it], q[iw]
mp, mq = p.mean(axis=0), q.mean(axis=0)
H = (q - mq).T @ (p - mp)
U, _, Vt = np.linalg.svd(H)
D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
R = U @ D @ Vt
T = np.eye(4)
T[:3, :3] = R
T[:3, 3] = mq - R @ mp
print(" ".join(repr(float(x)) for x in T.ravel()))
