#!/usr/bin/env python3
"""Writes tests/corpus/: malformed/ (files coreg must refuse with an exact message, checked by
tests/test_malformed.cpp) and quirks/ (odd but valid files it must read right). The files are
committed; this script documents how each was made and rewrites them identically."""
import os
import struct

here = os.path.dirname(os.path.abspath(__file__))


def put(folder, name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(here, folder, name), "wb") as f:
        f.write(data)


def pcd_header(fields="x y z", size="4 4 4", type_="F F F", count="1 1 1", width="2",
               height="1", points="2", data="ascii", extra=""):
    h = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
    h += f"FIELDS {fields}\nSIZE {size}\nTYPE {type_}\nCOUNT {count}\n"
    h += f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n"
    if points is not None:
        h += f"POINTS {points}\n"
    h += extra
    if data is not None:
        h += f"DATA {data}\n"
    return h.encode()


def floats(*v):
    return struct.pack("<%df" % len(v), *v)


ROWS = b"1.5 2.5 3.5\n4.5 5.5 6.5\n"
M = "malformed"
Q = "quirks"

# ---- text points (CSV and friends) ----
put(M, "empty.csv", "")
put(M, "only-header.csv", "# exported by a tracker\nid,x,y,z\n")
put(M, "not-a-number.csv", "id,x,y,z\nP1,1,2,3\nP2,foo,bar,baz\n")
put(M, "out-of-range.csv", "id,x,y,z\nP1,1e400,2,3\n")
put(M, "infinite.csv", "id,x,y,z\nP1,1,-inf,3\n")
put(M, "duplicate-ids.csv", "id,x,y,z\nP1,1,2,3\nP2,4,5,6\nP1,7,8,9\n")
put(M, "mixed-delimiters.csv", "id;x;y;z\nP1;1;2;3\nP2,4,5,6\n")
put(M, "short-row.csv", "id,x,y,z\nP1,1,2,3\nP2,4,5\n")
put(M, "long-row.csv", "id,x,y,z\nP1,1,2,3\nP2,4,9,5,6\n")
put(M, "unclosed-quote.csv", 'id,x,y,z\n"P1,1,2,3\n')
put(M, "binary-garbage.csv", bytes(range(256)) * 4)
put(M, "all-nan.csv", "id,x,y,z\nP1,nan,2,3\nP2,4,NaN,6\n")
put(Q, "bom-crlf-no-final-newline.csv", "\ufeffid,x,y,z\r\nP1,1.5,2.5,3.5\r\nP2,4.5,5.5,6.5")
put(Q, "semicolons-decimal-commas.csv", "Punkt;X;Y;Z\nP1;1,5;2,5;3,5\nP2;4,5;5,5;6,5\n")
put(Q, "whitespace-tabs-comments.txt", "# x y z\n  1.5\t2.5   3.5\n\n4.5 5.5\t6.5  \n")

# ---- PCD ----
put(M, "empty.pcd", "")
put(M, "truncated-header.pcd", pcd_header(data=None))
put(M, "missing-data-line.pcd", pcd_header(data=None) + ROWS)
put(M, "negative-width.pcd", pcd_header(width="-5"))
put(M, "points-not-width-x-height.pcd", pcd_header(points="3") + ROWS)
put(M, "huge-points-binary.pcd",
    pcd_header(width="4000000000", points="4000000000", data="binary") + floats(1, 2, 3))
put(M, "huge-points-ascii.pcd", pcd_header(width="4000000000", points="4000000000") + ROWS)
put(M, "ascii-foo-bar-baz.pcd", pcd_header() + b"1.5 2.5 3.5\nfoo bar baz\n")
put(M, "ascii-1e400.pcd", pcd_header() + b"1.5 2.5 3.5\n1e400 5.5 6.5\n")
put(M, "ascii-too-few-rows.pcd", pcd_header(width="3", points="3") + ROWS)
put(M, "ascii-too-many-rows.pcd", pcd_header(width="1", points="1") + ROWS)
put(M, "ascii-short-row.pcd", pcd_header() + b"1.5 2.5 3.5\n4.5 5.5\n")
put(M, "ascii-long-row.pcd", pcd_header() + b"1.5 2.5 3.5 9\n4.5 5.5 6.5\n")
put(M, "size-count-mismatch.pcd", pcd_header(size="4 4") + ROWS)
put(M, "float16.pcd", pcd_header(size="4 2 4") + ROWS)
put(M, "unknown-type.pcd", pcd_header(type_="F F D") + ROWS)
put(M, "count-zero.pcd", pcd_header(count="1 0 1") + ROWS)
put(M, "no-z.pcd", pcd_header(fields="x y w") + ROWS)
put(M, "duplicate-field.pcd",
    pcd_header(fields="x y z x", size="4 4 4 4", type_="F F F F", count="1 1 1 1") +
    b"1 2 3 4\n5 6 7 8\n")
put(M, "unknown-data.pcd", pcd_header(data="text") + ROWS)
put(M, "binary-truncated.pcd", pcd_header(data="binary") + floats(1, 2, 3, 4, 5))
put(M, "binary-trailing.pcd", pcd_header(data="binary") + floats(1, 2, 3, 4, 5, 6, 7))
put(M, "compressed-lie.pcd",
    pcd_header(width="8388608", points="8388608", data="binary_compressed") +
    struct.pack("<II", 10, 8388608 * 12) + b"\x00" * 10)
put(M, "compressed-corrupt.pcd",
    pcd_header(data="binary_compressed") + struct.pack("<II", 6, 24) + b"\xff" * 6)
put(M, "compressed-truncated.pcd",
    pcd_header(data="binary_compressed") + struct.pack("<II", 60, 24) + b"\x00" * 6)
put(M, "binary-garbage.pcd", bytes(range(256)) * 4)
put(M, "ply-named-pcd.pcd", "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n")
put(Q, "crlf-header.pcd", pcd_header().replace(b"\n", b"\r\n") + ROWS.replace(b"\n", b"\r\n"))
put(Q, "nan-rows.pcd",
    pcd_header(width="3", points="3") + b"1.5 2.5 3.5\nnan nan nan\n4.5 5.5 6.5")

# ---- PLY ----
def ply(fmt="ascii", vertex="2", props=("float x", "float y", "float z"), extra=""):
    h = f"ply\nformat {fmt} 1.0\ncomment coreg corpus\nelement vertex {vertex}\n"
    h += "".join(f"property {p}\n" for p in props)
    return (h + extra + "end_header\n").encode()


put(M, "empty.ply", "")
put(M, "not-ply.ply", "hello\nworld\n")
put(M, "huge-vertex-count.ply",
    ply("binary_little_endian", vertex="4294967297") + floats(1, 2, 3, 4, 5, 6))
put(M, "huge-vertex-count-ascii.ply", ply(vertex="4294967297") + ROWS)
put(M, "list-in-vertex.ply",
    ply(props=("float x", "float y", "float z", "list uchar int idx")) + ROWS)
put(M, "binary-truncated.ply",
    ply("binary_little_endian", vertex="3") + floats(1, 2, 3, 4, 5, 6))
put(M, "binary-trailing.ply", ply("binary_little_endian") + floats(1, 2, 3, 4, 5, 6, 7))
put(M, "ascii-foo-bar-baz.ply", ply() + b"1.5 2.5 3.5\nfoo bar baz\n")
put(M, "ascii-too-few-rows.ply", ply(vertex="3") + ROWS)
put(M, "ascii-too-many-rows.ply", ply(vertex="1") + ROWS)
put(M, "missing-end-header.ply", ply().replace(b"end_header\n", b""))
put(M, "bad-format.ply", ply("binary_middle_endian") + ROWS)
put(M, "unknown-type.ply", ply(props=("float x", "float16 y", "float z")) + ROWS)
put(M, "no-vertex.ply", "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int v\n"
    "end_header\n3 0 1 2\n")
put(M, "no-z.ply", ply(props=("float x", "float y")) + b"1 2\n3 4\n")
put(M, "face-list-truncated.ply",
    ply("binary_little_endian", extra="element face 1\nproperty list uchar int v\n") +
    floats(1, 2, 3, 4, 5, 6) + b"\x03" + struct.pack("<i", 0))
put(M, "ascii-1e400.ply", ply() + b"1.5 2.5 3.5\n4.5 1e400 6.5\n")
put(Q, "big-endian-doubles-with-faces.ply",
    ply("binary_big_endian", props=("double x", "double y", "double z"),
        extra="element face 1\nproperty list uchar int vertex_indices\n") +
    struct.pack(">6d", 1.5, 2.5, 3.5, 4.5, 5.5, 6.5) + b"\x03" + struct.pack(">3i", 0, 1, 0))
put(Q, "faces-before-vertices.ply",
    "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
    "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
    "property uchar red\nend_header\n3 0 1 0\n1.5 2.5 3.5 255\n4.5 5.5 6.5 0\n")

# ---- transform files ----
put(M, "empty-transform.txt", "\n  \n")
put(M, "garbage-transform.txt", "hello world\n")
put(M, "not-rigid.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
put(M, "fifteen-numbers.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n")
put(M, "nan-matrix.txt", "1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
put(M, "krl-1e400.txt", "{X 1e400, Y 0, Z 0, A 0, B 0, C 0}\n")
put(M, "krl-missing-z.txt", "{X 1, Y 2, A 0, B 0, C 0}\n")
put(M, "krl-unclosed.txt", "{X 1, Y 2, Z 3, A 0, B 0, C 0\n")
put(M, "broken.json", '{"matrix": [[1, 0, 0, 0], [0, 1')
put(M, "matrix-not-numbers.json", '{"matrix": [[1, 0, 0, "a"], [0, 1, 0, 0], [0, 0, 1, 0], '
    '[0, 0, 0, 1]]}')
put(M, "number-overflow.json", '{"translation_mm": [1e400, 0, 0], "rotation_deg": [0, 0, 0]}')
put(M, "ascii-two-rows-on-one-line.ply", ply() + b"1.5 2.5 3.5 4.5 5.5 6.5\n")
put(M, "ascii-row-split-over-lines.ply", ply() + b"1.5 2.5\n3.5\n4.5 5.5 6.5\n")
put(M, "vertical-tab.ply", ply() + b"1.5 2.5\x0b3.5\n4.5 5.5 6.5\n")
put(M, "metres-beyond-double.csv", "x,y,z\n1e306,0,0\n")
