"""The Python module against the coreg command: the same jobs on the same data give the same
results (the JSON the command writes, to the last digit), and bad or ill-posed input raises
coreg's own exceptions. Run by ctest (tests/CMakeLists.txt) with PYTHONPATH=<build>/python."""
import json
import os
import re
import subprocess
import warnings

import numpy as np
import pytest

import coreg

BINARY = os.environ.get("COREG_BINARY", "coreg")
SOURCE = os.environ.get("COREG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.environ.get("COREG_SHARED_DATASETS", os.path.join(SOURCE, "..", "shared", "datasets"))
CELL = os.path.join(SOURCE, "datasets", "paper-cell")


def cell(name):
    return os.path.join(CELL, name)


def run(args, cwd):
    r = subprocess.run([BINARY] + args, cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


def without_command(j):
    return {k: v for k, v in j.items() if k != "command"}


def test_compensate_gives_the_commands_json(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--method", "icp", "--reject", "median:3", "--json", "c.json"], tmp_path)
    cli = json.loads((tmp_path / "c.json").read_text())
    r = coreg.compensate(cell("tool.csv"), cell("workpiece.csv"), tool_base=cell("tool_base.json"),
                         workpiece_base=cell("workpiece_base.json"), method="icp",
                         reject="median:3")
    assert without_command(r.to_json()) == without_command(cli)
    assert np.abs(r.T_C - np.array(cli["T_C"]["matrix"])).max() <= 1e-12
    # The README's figures of the shipped cell.
    assert r.before["eps"]["mean"] == pytest.approx(5.9046, abs=5e-5)
    assert r.termination == "converged"
    # From arrays and 4x4 matrices, paired by order: the same T_C.
    t, w = coreg.read_points(cell("tool.csv")), coreg.read_points(cell("workpiece.csv"))
    a = coreg.compensate(t.xyz, w.xyz, tool_base=coreg.read_transform(cell("tool_base.json")),
                         workpiece_base=coreg.read_transform(cell("workpiece_base.json")),
                         pair_by="order", method="icp", reject="median:3", bootstrap=0, folds=0)
    assert np.abs(a.T_C - r.T_C).max() <= 1e-12


def test_robust_and_weighted_compensate_give_the_commands_json(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    kw = dict(tool_base=cell("tool_base.json"), workpiece_base=cell("workpiece_base.json"))
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--robust", "tukey:1", "--json", "t.json"], tmp_path)
    cli = json.loads((tmp_path / "t.json").read_text())
    r = coreg.compensate(cell("tool.csv"), cell("workpiece.csv"), robust="tukey:1", **kw)
    assert without_command(r.to_json()) == without_command(cli)
    assert cli["settings"]["robust"] == "tukey:1"
    assert all(0 <= p["weight"] <= 1 for p in cli["points"])
    # Per-point sigmas from columns (files written with std_x..std_z) against the same arrays.
    t, w = coreg.read_points(cell("tool.csv")), coreg.read_points(cell("workpiece.csv"))
    rng = np.random.default_rng(5)
    sig = {"tool": 0.01 + 0.02 * rng.random((len(t.ids), 3)),
           "workpiece": 0.01 + 0.02 * rng.random((len(w.ids), 3))}
    for name, pts in (("tool", t), ("workpiece", w)):
        rows = ["id,x,y,z,std_x,std_y,std_z"] + [
            ",".join([i] + [repr(v) for v in p] + [repr(v) for v in s])
            for i, p, s in zip(pts.ids, pts.xyz, sig[name])]
        (tmp_path / (name + ".csv")).write_text("\n".join(rows) + "\n")
    run(["compensate", "--tool", "tool.csv", "--workpiece", "workpiece.csv", *bases,
         "--sigma-columns", "std_x,std_y,std_z", "--json", "s.json"], tmp_path)
    cli = json.loads((tmp_path / "s.json").read_text())
    r = coreg.compensate(t, w, tool_sigma=sig["tool"], workpiece_sigma=sig["workpiece"], **kw)
    assert np.abs(r.T_C - np.array(cli["T_C"]["matrix"])).max() <= 1e-12
    assert cli["weighted_by"]["what"] == "each point's sigmas"
    assert r.to_json()["weighted_by"] == cli["weighted_by"]
    with pytest.raises(coreg.InputError, match="give one of them"):
        coreg.compensate(t, w, tool_sigma=sig["tool"], tracker_uncertainty="0.01,5", **kw)


def test_register_from_numpy_arrays_gives_the_commands_transform(tmp_path):
    pcl = os.path.join(SHARED, "pcl")
    if not os.path.exists(os.path.join(pcl, "bun0.pcd")):
        pytest.skip(pcl + " is missing (../shared/datasets not present)")
    args = ["--max-iterations", "50", "--translation-epsilon", "1e-4",
            "--max-correspondence-distance", "0.05"]
    run(["register", os.path.join(pcl, "bun0.pcd"), os.path.join(pcl, "bun4.pcd"), *args,
         "--json", "r.json"], tmp_path)
    cli = json.loads((tmp_path / "r.json").read_text())
    bun0 = coreg.read_points(os.path.join(pcl, "bun0.pcd"))
    assert bun0.unit == ""  # a PCD file names no unit
    assert coreg.read_points(os.path.join(pcl, "bun0.pcd"), unit="m").unit == "mm"
    src = bun0.xyz
    tgt = coreg.read_points(os.path.join(pcl, "bun4.pcd")).xyz
    assert isinstance(src, np.ndarray) and src.shape == (397, 3)
    r = coreg.register(src, tgt, max_iterations=50, translation_epsilon=1e-4,
                       max_correspondence_distance=0.05)
    assert np.abs(r.T_target_source - np.array(cli["T_target_source"]["matrix"])).max() <= 1e-12
    assert r.termination == cli["termination"]
    assert r.iterations == cli["iterations"]
    # PCL's expectation for its own test (the dataset's README), to 1e-3.
    expected = np.array([[0.8806, 0.0365, -0.4724, 0.03453], [-0.02354, 0.9992, 0.03326, -0.001519],
                         [0.4732, -0.01817, 0.8808, 0.04116]])
    assert np.abs(r.T_target_source[:3] - expected).max() <= 1e-3


def tool_samples():
    """The shipped plan's tool robot joints and the tool.csv points measured there, row by row."""
    rows = [line.split(",") for line in open(cell("plan.csv")) if not line.startswith("#")]
    header, rows = rows[0], rows[1:]
    cols = [header.index("tool_A%d" % k) for k in range(1, 7)]
    joints = np.array([[float(r[c]) for c in cols] for r in rows])
    tool = coreg.read_points(cell("tool.csv"))
    at = {i: k for k, i in enumerate(tool.ids)}
    return joints, tool.xyz[[at[r[0]] for r in rows]]


def test_calibration_gives_the_commands_parameters(tmp_path):
    columns = ",".join("tool_A%d" % k for k in range(1, 7))
    run(["calibrate", "kinematics", "--robot", "kr6-r900-sixx", "--joints", cell("plan.csv"),
         "--joint-columns", columns, "--measured", cell("tool.csv"), "--id-column", "id",
         "--tool-offset", "0,0,37.2", "--json", "k.json", "-o", "robot.json"], tmp_path)
    cli = json.loads((tmp_path / "k.json").read_text())
    joints, measured = tool_samples()
    r = coreg.calibrate_kinematics("kr6-r900-sixx", joints, measured, tool_offset=(0, 0, 37.2))
    for p, q in zip(r.parameters, cli["parameters"]):
        assert p["name"] == q["name"] and p["status"] == q["status"]
        assert abs(p["value"] - q["value"]) <= 1e-12 * max(1.0, abs(q["value"]))
        assert abs(p.get("uncertainty", 0) - q.get("uncertainty", 0)) <= 1e-12
    assert r.to_json()["fit"] == cli["fit"]
    # The calibrated model on its own samples with its own base (refit none) reproduces the
    # fit's residuals, as the command says.
    run(["calibrate", "validate", "--robot", "robot.json", "--joints", cell("plan.csv"),
         "--joint-columns", columns, "--measured", cell("tool.csv"), "--id-column", "id",
         "--refit", "none", "--json", "v.json"], tmp_path)
    v_cli = json.loads((tmp_path / "v.json").read_text())
    v = coreg.validate(str(tmp_path / "robot.json"), joints, measured, refit="none")
    both = [{k: x for k, x in j.items() if k not in ("command", "model_file")} for j in (v.to_json(), v_cli)]
    assert both[0] == both[1]  # model_file: the path as given (the same file)
    assert v.to_json()["error"]["rms"] == pytest.approx(cli["fit"]["calibrated"]["rms"], abs=1e-9)


def test_bad_and_ill_posed_input_raise_coregs_exceptions(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("id,x,y,z\nP1,1,2,3\nP2,4,x,6\n")
    with pytest.raises(coreg.InputError, match=r"bad.csv:3: field 'y': 'x' is not a number"):
        coreg.read_points(str(bad))
    assert issubclass(coreg.InputError, ValueError)
    rng = np.random.default_rng(1)
    line = np.column_stack([np.arange(4) * 10.0, np.zeros(4), np.zeros(4)])
    a, b = line + rng.normal(0, 0.002, (4, 3)), line + rng.normal(0, 0.002, (4, 3))
    with pytest.raises(coreg.IllConditionedError, match="allow_ill_conditioned=True gives"):
        coreg.register(a, b, method="pairs", pair_by="order")
    assert issubclass(coreg.IllConditionedError, coreg.NoResultError)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = coreg.register(a, b, method="pairs", pair_by="order", allow_ill_conditioned=True)
    assert r.ill_conditioned
    assert any("ill-conditioned" in str(w.message) for w in caught)
    with pytest.raises(coreg.InputError, match="expected an .N, 3. array"):
        coreg.register(np.zeros((4, 2)), b)
    # Two paths are read at the same time; the first one's error is the one reported, as the
    # command reports it.
    also_bad = tmp_path / "also_bad.csv"
    also_bad.write_text("id,x,y,z\nP1,1,2,3\nP2,4,5,\n")
    with pytest.raises(coreg.InputError, match=r"also_bad.csv:3: field 'z'"):
        coreg.compensate(cell("tool.csv"), str(also_bad), base=np.eye(4), frame="B_T")
    with pytest.raises(coreg.InputError, match=r"bad.csv:3: field 'y'"):
        coreg.register(str(bad), str(also_bad))


def test_a_warning_while_two_files_are_read_reaches_python(tmp_path):
    # The second file is read on a thread of its own, and its warning (lines padded with NUL
    # bytes) must reach Python's warnings while the first is read: no deadlock on the GIL.
    rows = open(cell("workpiece.csv")).read().splitlines()
    padded = tmp_path / "padded.csv"
    padded.write_bytes(("\n".join(rows[:1] + [r + "\0\0" for r in rows[1:]]) + "\n").encode())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = coreg.compensate(cell("tool.csv"), str(padded), tool_base=cell("tool_base.json"),
                             workpiece_base=cell("workpiece_base.json"))
    assert any("ended in NUL bytes" in str(w.message) for w in caught), [str(w.message) for w in caught]
    plain = coreg.compensate(cell("tool.csv"), cell("workpiece.csv"),
                             tool_base=cell("tool_base.json"), workpiece_base=cell("workpiece_base.json"))
    assert np.array_equal(r.T_C, plain.T_C)


def test_a_path_like_is_read_by_its_fspath(tmp_path):
    # os.PathLike names its file by __fspath__; its str() may be anything else.
    class Named:
        def __init__(self, path):
            self.path = path

        def __fspath__(self):
            return self.path

        def __str__(self):
            return "not a file"

    kw = dict(tool_base=cell("tool_base.json"), workpiece_base=cell("workpiece_base.json"))
    by_name = coreg.compensate(Named(cell("tool.csv")), Named(cell("workpiece.csv")), **kw)
    plain = coreg.compensate(cell("tool.csv"), cell("workpiece.csv"), **kw)
    assert np.array_equal(by_name.T_C, plain.T_C)


def test_transforms_round_trip(tmp_path):
    T = coreg.read_transform(cell("tool_base.json"))
    coreg.write_transform(str(tmp_path / "t.json"), T)
    assert np.abs(coreg.read_transform(str(tmp_path / "t.json")) - T).max() <= 1e-9
    with pytest.raises(coreg.InputError, match="not a rigid transform"):
        coreg.write_transform(str(tmp_path / "u.json"), np.diag([2.0, 1, 1, 1]))


def read_sweep(name):
    """A sweep file's points (N, 3) and angles, read without coreg (Python's csv module)."""
    import csv
    with open(cell(os.path.join("sweeps", name))) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    head, body = rows[0], rows[1:]
    xyz = np.array([[float(r[head.index(k)]) for k in ("x", "y", "z")] for r in body])
    return xyz, [float(r[head.index("angle_deg")]) for r in body]


def without_provenance(j):
    return {k: v for k, v in j.items() if k not in ("command", "coreg_version")}


def test_circle_calibrations_give_the_commands_json(tmp_path):
    sweeps = os.path.join(CELL, "sweeps")
    run(["calibrate", "base", "--a1", os.path.join(sweeps, "tool_a1.csv"), "--a2",
         os.path.join(sweeps, "tool_a2.csv"), "-o", "base.json"], tmp_path)
    run(["calibrate", "reflector", "--sweep", os.path.join(sweeps, "tool_a5.csv"), "-o",
         "refl.json"], tmp_path)
    run(["calibrate", "circle", "--points", os.path.join(sweeps, "tool_a5.csv"), "-o",
         "circle.json"], tmp_path)
    a1, a1_angles = read_sweep("tool_a1.csv")
    a2, a2_angles = read_sweep("tool_a2.csv")
    b = coreg.calibrate_base(a1, a1_angles, a2, a2_angles)
    cli = json.loads((tmp_path / "base.json").read_text())
    assert np.abs(b.S_T_B - np.array(cli["matrix"])).max() <= 1e-12
    assert without_provenance(b.to_json())["fit"] == cli["fit"]
    assert not b.ill_conditioned
    a5, _ = read_sweep("tool_a5.csv")
    r = coreg.calibrate_reflector(a5)
    cli = json.loads((tmp_path / "refl.json").read_text())
    assert abs(r.offset - cli["offset_mm"]) <= 1e-12
    assert without_provenance(r.to_json()) == without_provenance(cli)
    c = coreg.fit_circle(a5)
    cli = json.loads((tmp_path / "circle.json").read_text())
    assert abs(c.radius - cli["radius_mm"]) <= 1e-12
    assert np.abs(c.centre - np.array(cli["centre_mm"])).max() <= 1e-12
    # The simulator's truth: what a perfect circle calibration finds (measured: 0.022 mm and
    # 3.5e-5 in the rotation for the base, 0.0022 mm for the offset, from noisy sweeps).
    truth = json.loads(open(os.path.join(sweeps, "truth.json")).read())["tool"]
    assert abs(r.offset - truth["reflector_offset_effective_mm"]) <= 0.01
    T = np.array(truth["S_T_B_axes"]["matrix"])
    assert np.abs(b.S_T_B[:3, 3] - T[:3, 3]).max() <= 0.05
    assert np.abs(b.S_T_B[:3, :3] - T[:3, :3]).max() <= 1e-4
    with pytest.raises(coreg.InputError, match="a1_angles: 3 angles for"):
        coreg.calibrate_base(a1, a1_angles[:3], a2, a2_angles)


def test_analyze_gives_the_commands_json(tmp_path):
    run(["analyze", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"),
         "--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json"),
         "--json", "a.json"], tmp_path)
    cli = json.loads((tmp_path / "a.json").read_text())
    a = coreg.analyze(cell("tool.csv"), cell("workpiece.csv"), tool_base=cell("tool_base.json"),
                      workpiece_base=cell("workpiece_base.json"))
    assert without_command(a.to_json()) == without_command(cli)
    # Table 1's eps from the per-pair deviations themselves.
    assert a.stats["eps"]["mean"] == pytest.approx(np.linalg.norm(a.e, axis=1).mean(), abs=1e-12)
    assert a.e.shape == (len(a.ids), 3)


def test_cooperative_calibration_gives_the_commands_json(tmp_path):
    run(["calibrate", "cooperative", "--cell", "paper", "--plan", cell("plan.csv"), "--tool",
         cell("tool.csv"), "--workpiece", cell("workpiece.csv"), "--folds", "2", "--json",
         "c.json", "-o", "cell.json"], tmp_path)
    cli = json.loads((tmp_path / "c.json").read_text())
    r = coreg.calibrate_cooperative("paper", cell("plan.csv"), cell("tool.csv"),
                                    cell("workpiece.csv"), folds=2)
    assert r.to_json() == without_provenance(cli)
    assert np.abs(r.T_C - np.array(cli["T_C_kinematic"]["matrix"])).max() <= 1e-12
    assert r.converged
    # What the calibrated models leave is far below the rigid T_C's (README: 0.41 -> 0.057 mm).
    rel = r.to_json()["relative_error"]
    assert rel["kinematic"]["held_out"]["eps"]["mean"] < 0.2 * rel["rigid"]["held_out"]["eps"]["mean"]


def test_simulate_gives_the_commands_bytes(tmp_path):
    """The shipped cell is coreg simulate --seed 472 of the paper cell along its plan: the same
    bytes from Python."""
    r = coreg.simulate("paper", cell("plan.csv"), seed=472, sweeps=True)
    for name in ("tool.csv", "workpiece.csv", "tool_base.json", "truth.json", "sweeps/tool_a1.csv"):
        assert r.files[name] == open(cell(name)).read(), name
    r.write(str(tmp_path / "sim"))
    assert (tmp_path / "sim" / "tool.csv").read_text() == open(cell("tool.csv")).read()
    other = coreg.simulate("paper", cell("plan.csv"), seed=473)
    with pytest.raises(coreg.InputError, match="holds an earlier measurement"):
        other.write(str(tmp_path / "sim"))
    # A file the simulation read is never written over, whatever its name.
    (tmp_path / "own").mkdir()
    plan = tmp_path / "own" / "truth_points.csv"
    plan.write_text(open(cell("plan.csv")).read())
    with pytest.raises(coreg.InputError, match="is an input file"):
        coreg.simulate("paper", str(plan), seed=472).write(str(tmp_path / "own"), overwrite=True)
    assert plan.read_text() == open(cell("plan.csv")).read()


def test_report_gives_the_commands_page(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--bootstrap", "20", "--json", "c.json"], tmp_path)
    run(["report", "--compensation", "c.json", "--plan", cell("plan.csv"), "-o", "cli"], tmp_path)
    figures = coreg.write_report(str(tmp_path / "c.json"), str(tmp_path / "py"),
                                 plan=cell("plan.csv"))
    cli_page = (tmp_path / "cli" / "index.html").read_text()
    py_page = (tmp_path / "py" / "index.html").read_text()
    # The same page but for the line that says what made it.
    cut = lambda page: page[:page.index("<h2 id=provenance>Provenance</h2>")]
    assert cut(py_page).replace(str(tmp_path / "c.json"), "c.json") == cut(cli_page)
    assert sorted(os.listdir(tmp_path / "py")) == sorted(os.listdir(tmp_path / "cli"))
    assert figures == len([f for f in os.listdir(tmp_path / "py") if f.endswith(".png")])


def test_compare_gives_the_commands_rows(tmp_path):
    args = ["compare", cell("tool.csv"), cell("workpiece.csv"), "--methods", "svd,svd+median:3",
            "--noise", "0.1", "--outliers", "0.05", "--seeds", "2", "--folds", "3",
            "--json", "c.json"]
    run(args, tmp_path)
    cli = json.loads((tmp_path / "c.json").read_text())
    r = coreg.compare(cell("tool.csv"), cell("workpiece.csv"), methods=["svd", "svd+median:3"],
                      noise=0.1, outliers=0.05, seeds=2, folds=3)
    assert r.methods == ["svd", "svd+median:3"]
    py = r.to_json()
    keys = [k for k in py["rows"][0] if k != "seconds"]
    for a, b in zip(py["rows"], cli["rows"]):
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}


def test_field_maps_are_the_commands_files(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--bootstrap", "0", "--folds", "0", "--json", "comp.json"], tmp_path)
    run(["map", "--compensation", "comp.json", "--kind", "field", "--component", "eps",
         "-o", "cli"], tmp_path)
    files = coreg.draw_maps(str(tmp_path / "comp.json"), str(tmp_path / "py"), kind="field",
                            components="eps")
    assert sorted(files) == sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert len(files) == 29  # the overview before and after; 9 layers: before, after, own range
    for f in files:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    with pytest.raises(coreg.InputError, match="views="):
        coreg.draw_maps(str(tmp_path / "comp.json"), str(tmp_path / "py2"), kind="field",
                        views="xy")
    # Lines maps a layer at a time: the command's files, byte for byte, 9 layers x 2.
    run(["map", "--compensation", "comp.json", "--view", "xy", "--component", "eps",
         "--per-layer", "-o", "cli-layers"], tmp_path)
    files = coreg.draw_maps(str(tmp_path / "comp.json"), str(tmp_path / "py-layers"),
                            views="xy", components="eps", per_layer=True)
    assert sorted(files) == sorted(p.name for p in (tmp_path / "cli-layers").iterdir())
    assert len(files) == 18 and files[0] == "map_eps_xy_layer1_z149.3_before.png", files[:2]
    for f in files:
        assert (tmp_path / "py-layers" / f).read_bytes() == (tmp_path / "cli-layers" / f).read_bytes(), f


def test_maps_never_replace_their_input(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--bootstrap", "0", "--folds", "0", "--json", "map_eps_xy_before.png"], tmp_path)
    given = (tmp_path / "map_eps_xy_before.png").read_text()
    with pytest.raises(coreg.InputError, match="is an input file"):
        coreg.draw_maps(str(tmp_path / "map_eps_xy_before.png"), str(tmp_path))
    with pytest.raises(coreg.InputError, match="is an input file"):
        coreg.write_report(str(tmp_path / "map_eps_xy_before.png"), str(tmp_path))
    assert (tmp_path / "map_eps_xy_before.png").read_text() == given
    assert not (tmp_path / "index.html").exists()


def test_every_parameter_is_described_with_the_commands_words():
    # Each function's signature (pybind's first docstring line) against its Parameters section;
    # the texts shared with the command line's --help are the same words.
    functions = [getattr(coreg, n) for n in dir(coreg)
                 if type(getattr(coreg, n)).__name__ == "builtin_function_or_method"]
    assert len(functions) >= 15
    for f in functions:
        signature, _, rest = f.__doc__.partition("\n")
        params = re.findall(r"(\w+): ", signature[signature.index("("):signature.rindex(")")])
        section = rest.split("Parameters\n----------\n")[1]
        documented = [line for line in section.split("\n") if line and not line.startswith(" ")]
        assert params == documented, f.__name__
    words = "the largest standard uncertainty (1 sigma, deg) of the fitted rotation"
    assert words in coreg.register.__doc__
    assert words in run(["register", "--help"], ".").stdout


def test_compare_into_poses_the_problem_as_the_command_does(tmp_path):
    args = ["compare", cell("tool.csv"), cell("workpiece.csv"), "--methods", "svd",
            "--into", cell("workpiece_base.json"), "--truth", cell("tool_base.json"),
            "--json", "c.json"]
    run(args, tmp_path)
    cli = json.loads((tmp_path / "c.json").read_text())["rows"][0]
    r = coreg.compare(cell("tool.csv"), cell("workpiece.csv"), methods=["svd"],
                      into=cell("workpiece_base.json"), truth=cell("tool_base.json"))
    py = r.to_json()["rows"][0]
    for key in ("rotation_error_deg", "translation_error_mm", "residual_mm", "held_out_mm"):
        assert py[key] == cli[key], key
    plain = coreg.compare(cell("tool.csv"), cell("workpiece.csv"), methods=["svd"],
                          truth=cell("tool_base.json")).to_json()["rows"][0]
    assert plain["rotation_error_deg"] != py["rotation_error_deg"]  # the frame changes the question


def run_on_terminal(args, cwd):
    """stderr of `coreg args` when it is a terminal (a pseudo-terminal), as bytes."""
    import pty
    master, slave = pty.openpty()
    proc = subprocess.Popen([BINARY] + args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    assert proc.wait() == 0, out
    return out


def test_progress_shows_on_a_terminal_only(tmp_path):
    args = ["compare", cell("tool.csv"), cell("workpiece.csv"), "--methods", "svd,icp",
            "--seeds", "3", "--noise", "0.1"]
    shown = run_on_terminal(args, tmp_path)
    assert re.search(rb"compare: \d+ % \(\d/6\)", shown), shown
    assert shown.count(b"\r\x1b[K") >= 2  # drawn in place, erased at the end
    assert b"compare: " not in run_on_terminal(args + ["--quiet"], tmp_path)
    assert b"compare: " not in run(args, tmp_path).stderr.encode()  # not a terminal


def test_apply_gives_the_commands_poses(tmp_path):
    bases = ["--tool-base", cell("tool_base.json"), "--workpiece-base", cell("workpiece_base.json")]
    run(["compensate", "--tool", cell("tool.csv"), "--workpiece", cell("workpiece.csv"), *bases,
         "--bootstrap", "0", "--folds", "0", "--json", "c.json"], tmp_path)
    cli = run(["apply", "--compensation", "c.json", "--poses", cell("targets.csv")], tmp_path).stdout
    from_file = coreg.apply(str(tmp_path / "c.json"), cell("targets.csv"))
    from_file.write_csv(str(tmp_path / "py.csv"))
    assert (tmp_path / "py.csv").read_text() == cli
    report = coreg.compensate(cell("tool.csv"), cell("workpiece.csv"),
                              tool_base=cell("tool_base.json"),
                              workpiece_base=cell("workpiece_base.json"), bootstrap=0, folds=0)
    r = coreg.apply(report, cell("targets.csv"))
    assert r.ids == from_file.ids and r.poses.shape == (len(r.ids), 6)
    # The file holds the corrected transform as its JSON forms: the same poses to 1e-11 (mm, deg).
    assert np.abs(r.poses - from_file.poses).max() < 1e-11
    targets = np.loadtxt(cell("targets.csv"), delimiter=",", skiprows=2, usecols=range(1, 7))
    from_array = coreg.apply(report, targets)
    assert from_array.ids == [str(i + 1) for i in range(len(targets))]
    assert np.array_equal(from_array.poses, r.poses)
    with pytest.raises(coreg.InputError, match=r"\(N, 6\) array"):
        coreg.apply(report, targets[:, :5])


def test_streamed_points_escape_their_ids(tmp_path):
    ids = ["it's", "c\\d", "\u00e9t\u00e9", "x/y"]  # a backslash and UTF-8 to escape
    rows = ["0,0,0", "100,0,0", "0,100,0", "0,0,100"]
    (tmp_path / "t.csv").write_text("id;x;y;z\n" + "".join(
        f"{i};{r.replace(',', ';')}\n" for i, r in zip(ids, rows)))
    (tmp_path / "w.csv").write_text("id;x;y;z\n" + "".join(
        f"{i};{r.replace(',', ';')}\n" for i, r in zip(ids, rows)))
    (tmp_path / "id.txt").write_text("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    run(["compensate", "--tool", "t.csv", "--workpiece", "w.csv", "--frame", "B_T", "--base",
         "id.txt", "--bootstrap", "0", "--folds", "0", "--allow-ill-conditioned",
         "--json", "c.json"], tmp_path)
    points = json.loads((tmp_path / "c.json").read_text(encoding="utf-8"))["points"]
    assert [p["id"] for p in points] == coreg.read_points(str(tmp_path / "t.csv")).ids


def test_writers_never_replace_the_files_a_report_was_made_from(tmp_path):
    for name in ("tool.csv", "workpiece.csv", "tool_base.json", "workpiece_base.json",
                 "plan.csv", "targets.csv"):
        (tmp_path / name).write_bytes(open(cell(name), "rb").read())
    robot = tmp_path / "robot.json"
    robot.write_bytes(open(os.path.join(SOURCE, "tests", "fuzz-corpus", "fuzz_robot",
                                        "kr6-r900-sixx.json"), "rb").read())
    p = {name: str(tmp_path / name) for name in os.listdir(tmp_path)}
    before = {n: ((tmp_path / n).read_bytes(), os.stat(tmp_path / n).st_mtime_ns) for n in p}

    def refused(write, name):
        with pytest.raises(coreg.InputError, match=re.escape(f"path {p[name]}: is an input file")):
            write(p[name])

    c = coreg.compensate(p["tool.csv"], p["workpiece.csv"], tool_base=p["tool_base.json"],
                         workpiece_base=p["workpiece_base.json"], bootstrap=0, folds=0)
    for name in ("tool.csv", "workpiece.csv", "tool_base.json", "workpiece_base.json"):
        refused(c.write_json, name)
        refused(c.write_per_point, name)
    # A PointSet read from a file is that file.
    t = coreg.read_points(p["tool.csv"])
    r = coreg.register(t, p["workpiece.csv"], method="pairs")
    refused(r.write_json, "tool.csv")
    refused(r.write_json, "workpiece.csv")
    refused(coreg.apply(c, p["targets.csv"]).write_csv, "targets.csv")
    refused(coreg.compare(p["tool.csv"], p["workpiece.csv"], methods=["svd"]).write_csv,
            "workpiece.csv")
    refused(lambda path: coreg.write_transform(path, p["tool_base.json"]), "tool_base.json")
    joints, measured = tool_samples()
    k = coreg.calibrate_kinematics(p["robot.json"], joints, measured, model="base")
    refused(k.write_robot, "robot.json")
    co = coreg.calibrate_cooperative("paper", p["plan.csv"], p["tool.csv"], p["workpiece.csv"],
                                     folds=0)
    refused(co.write_cell, "plan.csv")
    after = {n: ((tmp_path / n).read_bytes(), os.stat(tmp_path / n).st_mtime_ns) for n in p}
    assert after == before
    # Outputs of their own are written.
    c.write_json(str(tmp_path / "c.json"))
    assert json.loads((tmp_path / "c.json").read_text())["T_C"]
