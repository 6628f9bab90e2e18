"""Every command-line feature, from a user's point of view.

The commands run in-process through click's ``CliRunner`` (fast, and optional
imports can be monkeypatched) and, where exit codes and the absence of a
traceback matter, as ``python -m keytraj`` subprocesses.  Data are short synthetic
painting demonstrations (:mod:`keytraj.datasets`) written in ``tmp_path`` as CSV,
tool-pose text, NPZ, C3D (ezc3d) and ROS 2 bags (rosbags); results are checked
against the known truth (the panel's corners), finite differences computed here,
and files read back with the libraries that define the formats.
"""
import json
import re
import subprocess
import sys
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from keytraj.cli import cli

TABLE_II_STEPS = ("preprocessing", "lbg clustering", "hmm initialization", "hmm training",
                  "hmm inference", "dtw alignment", "weighting interpolation", "total")
README = Path(__file__).resolve().parents[1] / "README.md"


# ----------------------------------------------------------------------------- helpers
def invoke(args, **kwargs):
    """Run ``keytraj ARGS`` in-process; returns click's Result (stdout and stderr apart)."""
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False, **kwargs)


def run_keytraj(args, cwd=None):
    """Run ``python -m keytraj ARGS`` as a user would."""
    return subprocess.run([sys.executable, "-m", "keytraj", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=120)


def ok(res):
    assert res.exit_code == 0, res.output
    return res


def quiet_stderr(res):
    """-q: nothing on stderr but keytraj's own one-line warnings."""
    return all(ln.startswith("keytraj: warning: ") for ln in res.stderr.splitlines())


def read_csv(path):
    lines = Path(path).read_text().splitlines()
    return lines[0].split(","), np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def assert_png(path):
    import matplotlib.image

    path = Path(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 0  # not a blank canvas


def corner_errors(xyz, corners):
    """Distance from each corner of the panel to the closest point of the trajectory."""
    return np.array([np.linalg.norm(xyz - c, axis=1).min() for c in corners])


def speed_acc(t, xyz):
    v = np.gradient(xyz, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1)


# ------------------------------------------------------------------------------ data
@pytest.fixture(scope="module")
def panel(tmp_path_factory):
    """4 subjects x 2 demonstrations; subject 4 is jerky.  CSV files in mm."""
    from keytraj.datasets import painting_panel, save_csv_set

    s = painting_panel(n_subjects=4, demos_per_subject=2, duration_scale=0.3,
                       jerky_subjects=(4,), random_state=0)
    folder = tmp_path_factory.mktemp("panel")
    return s, [str(p) for p in save_csv_set(s, folder, "panel")], folder


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """3 demonstrations of one subject (the set most tests learn from), CSV in mm."""
    from keytraj.datasets import painting_panel, save_csv_set

    s = painting_panel(n_subjects=1, demos_per_subject=3, duration_scale=0.3, random_state=1)
    folder = tmp_path_factory.mktemp("small")
    return s, [str(p) for p in save_csv_set(s, folder, "small")]


@pytest.fixture(scope="module")
def learned(small, tmp_path_factory):
    """One ``keytraj learn`` run writing CSV, the model, the figures and the timings."""
    out = tmp_path_factory.mktemp("learned")
    res = ok(invoke(["learn", *small[1], "-o", out / "gen.csv", "--model", out / "model.npz",
                     "--plot", out / "figs", "--timings"]))
    return {"dir": out, "csv": out / "gen.csv", "model": out / "model.npz",
            "figs": out / "figs", "result": res}


def api_fit(files, **params):
    """The library's TrajectoryLearner on the same files, read by keytraj.io."""
    from keytraj import KeytrajWarning, TrajectoryLearner
    from keytraj.io import load_demonstrations

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        return TrajectoryLearner(**params).fit(load_demonstrations(files))


@pytest.fixture(scope="module")
def api_small(small):
    """The API's fit of the set ``learned`` learns from, with the CLI's defaults."""
    return api_fit(small[1])


# ----------------------------------------------------- learn: values equal the API's
def test_learn_csv_equals_the_api_fit(small, learned, api_small):
    # so the API's tight tests (corners within 5 mm, eq. 8, ...) cover the command too
    header, table = read_csv(learned["csv"])
    assert header[1:] == list(api_small.columns_)
    assert table.shape == (api_small.time_.size, 1 + len(api_small.columns_))
    np.testing.assert_allclose(table[:, 0], api_small.time_, rtol=0, atol=1e-9)
    np.testing.assert_allclose(table[:, 1:], api_small.trajectory_, rtol=0, atol=1e-9)


# ------------------------------------------------------------------------ learn: outputs
def test_learn_csv_has_t_first_and_the_input_header(small, learned):
    s, files = small
    header, table = read_csv(learned["csv"])
    assert header == Path(files[0]).read_text().splitlines()[0].split(",")
    assert header[0] == "t"
    assert np.allclose(np.diff(table[:, 0]), 1 / s.rate, atol=1e-9)
    assert np.isfinite(table).all()
    # mm, on a 500 x 350 mm panel (measured: 4.1 mm; the API's tests ask 5 mm of the
    # full-size panel)
    assert corner_errors(table[:, 1:4], s.corners).max() < 6.0
    assert f"wrote {learned['csv']}" in learned["result"].stdout


def test_learn_timings_prints_the_table_ii_rows(learned):
    text = learned["result"].stdout
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^([a-z ]+?)\s+(\d+\.\d{3})\s+(\d+\.\d{3})$", line)
        if m:
            rows[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    assert tuple(rows) == TABLE_II_STEPS
    assert rows["total"][0] == pytest.approx(sum(c for k, (c, _) in rows.items()
                                                 if k != "total"), abs=0.01)


def test_learn_plot_dir_and_plot_from_the_saved_model(learned, tmp_path):
    figs = sorted(learned["figs"].glob("*.png"))
    assert {p.name[:5] for p in figs} >= {"fig02", "fig06", "fig07", "fig08", "fig09"}
    for p in figs:
        assert_png(p)
    from keytraj import TrajectoryLearner

    model = TrajectoryLearner.load(learned["model"])
    _, table = read_csv(learned["csv"])
    np.testing.assert_allclose(model.trajectory_, table[:, 1:], rtol=0, atol=1e-12)
    res = ok(invoke(["plot", "--model", learned["model"], "--out", tmp_path / "again"]))
    written = sorted((tmp_path / "again").glob("*.png"))
    assert [p.name for p in written] == [p.name for p in figs]
    for p in written:
        assert_png(p)
        assert str(p) in res.stdout


def test_plot_from_files_adds_the_screening_figures(small, tmp_path):
    res = ok(invoke(["plot", *small[1], "--out", tmp_path / "p"]))
    names = {p.name[:5] for p in (tmp_path / "p").glob("*.png")}
    assert {"fig02", "fig08", "fig10"} <= names, res.stdout  # fig10: the screening box plots
    res = invoke(["plot", *small[1], "--model", tmp_path / "m.npz"])
    assert res.exit_code == 2 and "not both" in res.stderr


def test_learn_json_and_npz_carry_samples_and_metadata(small, learned, tmp_path):
    s, files = small
    _, table = read_csv(learned["csv"])
    ok(invoke(["learn", *files, "-o", tmp_path / "gen.json", "-q"]))
    doc = json.loads((tmp_path / "gen.json").read_text())
    assert doc["columns"] == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    got = np.array([[row[c] for c in doc["columns"]] for row in doc["samples"]])
    np.testing.assert_allclose(got, table, rtol=0, atol=1e-12)  # deterministic
    meta = doc["metadata"]
    assert meta["keytraj_version"] == version("keytraj")
    assert meta["sources"] == files and meta["method"] == "keytraj"
    assert meta["params"]["n_clusters"] == 64 and meta["params"]["smooth"] == 0.975

    res = ok(invoke(["learn", *files, "-o", tmp_path / "gen.npz", "--k", "32", "--delay", "15"]))
    with np.load(tmp_path / "gen.npz", allow_pickle=False) as npz:
        assert list(npz["columns"]) == ["x", "y", "z", "roll", "pitch", "yaw"]
        assert npz["data"].shape == (npz["time"].shape[0], 6)
        meta = json.loads(str(npz["metadata"]))
        data = npz["data"]
    assert meta["params"]["n_clusters"] == 32 and meta["params"]["delay"] == 15
    assert meta["sources"] == files and meta["keytraj_version"] == version("keytraj")
    api = api_fit(files, n_clusters=32, delay=15)
    np.testing.assert_allclose(data, api.trajectory_, rtol=0, atol=1e-9)
    assert corner_errors(data[:, :3], s.corners).max() < 6.0   # measured 2.1 mm
    assert "wrote" in res.stdout


def test_learn_rosbag2_output_read_back_with_rosbags(small, learned, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    _, table = read_csv(learned["csv"])
    bag = tmp_path / "gen_bag"
    ok(invoke(["learn", *small[1], "-o", bag, "--output-format", "rosbag2", "-q"]))
    assert (bag / "metadata.yaml").is_file()
    poses, paths = [], []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {"/keytraj/trajectory": "geometry_msgs/msg/PoseStamped",
                         "/keytraj/path": "nav_msgs/msg/Path"}
        for conn, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            (poses if conn.topic == "/keytraj/trajectory" else paths).append((stamp, msg))
    assert len(poses) == table.shape[0] and len(paths) == 1
    pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in poses])
    quat = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                      m.pose.orientation.w] for _, m in poses])
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in poses])
    np.testing.assert_allclose(pos, table[:, 1:4], atol=1e-9)
    np.testing.assert_allclose(stamps, table[:, 0], atol=1e-8)
    want = Rotation.from_euler("xyz", table[:, 4:7]).as_quat()
    np.testing.assert_allclose(np.abs(np.sum(quat * want, axis=1)), 1.0, atol=1e-9)
    path_msg = paths[0][1]
    assert len(path_msg.poses) == table.shape[0]
    np.testing.assert_allclose([path_msg.poses[-1].pose.position.x], [pos[-1, 0]])
    # writing again replaces the bag
    ok(invoke(["learn", *small[1], "-o", bag, "--output-format", "rosbag2", "-q"]))
    assert (bag / "metadata.yaml").is_file()


def test_units_m_converts_mm_input(small, tmp_path):
    s, files = small
    res = ok(invoke(["learn", *files, "-o", tmp_path / "m.json", "--input-units", "mm",
                     "--units", "m", "-q"]))
    assert "does not state" not in res.stderr and quiet_stderr(res)
    doc = json.loads((tmp_path / "m.json").read_text())
    xyz = np.array([[r["x"], r["y"], r["z"]] for r in doc["samples"]])
    assert doc["metadata"]["units"] == "m"
    assert corner_errors(xyz, s.corners / 1000).max() < 0.006   # m
    # files that do not state their units: --units alone cannot convert, and says so
    res = ok(invoke(["learn", *files, "-o", tmp_path / "u.csv", "--units", "m", "-q"]))
    assert "keytraj: warning:" in res.stderr and "--input-units mm" in res.stderr


@pytest.mark.parametrize("method, extra, start_tol", [
    ("calinon", [], 100.0), ("asfour", [], 100.0),
    ("gmr", ["--gmr-components", "5"], 200.0),  # 5 Gaussians over 13 s: a coarse path
    ("dba", [], 100.0),
])
def test_learn_baseline_methods_write_a_trajectory(method, extra, start_tol, small, learned,
                                                   api_small, tmp_path):
    s, files = small
    out = tmp_path / f"{method}.json"
    ok(invoke(["learn", *files, "-o", out, "--method", method, *extra, "-q"]))
    doc = json.loads(out.read_text())
    assert doc["columns"] == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    assert doc["metadata"]["method"] == method
    # the learner's tube and stops describe its trajectory, not a baseline's
    assert "std" not in doc["metadata"] and "rests" not in doc["metadata"]
    table = np.array([[r[c] for c in doc["columns"]] for r in doc["samples"]], dtype=float)
    assert np.isfinite(table).all() and np.all(np.diff(table[:, 0]) > 0)
    # a path over the panel: inside the demonstrations' bounding box (+ 10 cm), and starting
    # near where they start
    demos = np.concatenate(s.demonstrations)[:, :3]
    assert np.all(table[:, 1:4] >= demos.min(axis=0) - 100)
    assert np.all(table[:, 1:4] <= demos.max(axis=0) + 100)
    starts = np.array([d[0, :3] for d in s.demonstrations])
    assert np.linalg.norm(table[0, 1:4] - starts.mean(axis=0)) < start_tol
    _, keytraj_table = read_csv(learned["csv"])  # not the keytraj trajectory again
    assert table.shape != keytraj_table.shape or not np.allclose(table, keytraj_table)
    # the same values as the library's baseline fitted from the API's learner
    from keytraj.baselines import AsfourBaseline, CalinonBaseline, DBABaseline, GMRBaseline

    if method == "gmr":
        est = GMRBaseline.from_learner(api_small, n_components=5, random_state=0)
    else:
        est = {"calinon": CalinonBaseline, "asfour": AsfourBaseline,
               "dba": DBABaseline}[method].from_learner(api_small)
    np.testing.assert_allclose(table[:, 0], est.time_, rtol=0, atol=1e-9)
    np.testing.assert_allclose(table[:, 1:], est.trajectory_, rtol=0, atol=1e-9)


# -------------------------------------------------------------------------------- screen
def test_screen_json_flags_the_jerky_subject_only(panel, monkeypatch):
    s, files, folder = panel
    monkeypatch.chdir(folder)
    given = [Path(f).name for f in files]  # relative paths, as a user types them
    res = ok(invoke(["screen", *given, "--group", r"_s(\d+)_", "--json"]))
    doc = json.loads(res.stdout)
    assert doc["outliers"] == [f for f in given if "_s4_" in f]
    assert set(doc["statistics"]) == {"1", "2", "3", "4"}
    assert doc["flagged"] == ["4"]


def test_screen_table_and_plot(panel, tmp_path):
    s, files, _ = panel
    res = ok(invoke(["screen", *files, "--group", r"_s(\d+)_", "--plot", tmp_path / "box.png"]))
    lines = res.stdout.splitlines()
    assert lines[0].split()[:2] == ["unit", "demos"]
    flagged = [ln.split()[0] for ln in lines if ln.rstrip().endswith("OUTLIER")]
    assert flagged == ["4"]
    assert_png(tmp_path / "box.png")
    res = ok(invoke(["screen", *files]))  # per demonstration
    flagged = [ln.split()[0] for ln in res.stdout.splitlines() if ln.rstrip().endswith("OUTLIER")]
    assert flagged and all("_s4_" in f for f in flagged)


def test_learn_drop_outliers_learns_from_the_rest(panel, tmp_path):
    s, files, _ = panel
    out = tmp_path / "kept.json"
    res = ok(invoke(["learn", *files, "-o", out, "--drop-outliers", "--group", r"_s(\d+)_"]))
    dropped = [f for f in files if "_s4_" in f]
    kept = [f for f in files if "_s4_" not in f]
    line = [ln for ln in res.stderr.splitlines() if "dropped" in ln]
    assert len(line) == 1 and all(f in line[0] for f in dropped)
    assert not any(f in line[0] for f in kept)
    assert json.loads(out.read_text())["metadata"]["sources"] == kept
    assert "demonstrations: 6" in res.stdout
    res = invoke(["learn", *files, "-o", out, "--group", r"_s(\d+)_"])
    assert res.exit_code == 2 and "--drop-outliers" in res.stderr


# -------------------------------------------------------------------------------- limits
def test_limits_are_reported_and_retime_meets_them_on_the_same_path(small, learned, tmp_path):
    _, table = read_csv(learned["csv"])
    t, xyz = table[:, 0], table[:, 1:4]
    speed, acc = speed_acc(t, xyz)
    v_max, a_max = 0.6 * speed.max(), 0.5 * acc.max()
    out = tmp_path / "slow.csv"
    res = ok(invoke(["learn", *small[1], "-o", out, "--max-speed", v_max, "--max-acc", a_max,
                     "--retime", "-q"]))
    # every violation of the learned trajectory is said on stderr as what the retiming
    # removed (no warning: nothing is left to act on); standard output stays the summary
    assert "keytraj: warning: limit exceeded" not in res.stderr
    reported = re.findall(r"^before retiming: (speed|acceleration) ([\d.]+) "
                          r"\S+ > ([\d.]+) "
                          r"\S+ from ([\d.]+) s to ([\d.]+) s$", res.stderr, flags=re.M)
    assert {r[0] for r in reported} == {"speed", "acceleration"}
    for quantity, peak, _limit, start, end in reported:
        values, lim = (speed, v_max) if quantity == "speed" else (acc, a_max)
        inside = (t >= float(start) - 0.006) & (t <= float(end) + 0.006)
        assert values[inside].max() > lim
        assert abs(values[inside].max() - float(peak)) <= 1.0
    # every sample above a limit lies in a reported interval
    for values, lim, q in ((speed, v_max, "speed"), (acc, a_max, "acceleration")):
        spans = [(float(a), float(b)) for k, _, _, a, b in reported if k == q]
        for tk in t[values > lim * (1 + 1e-9)]:
            assert any(a - 0.006 <= tk <= b + 0.006 for a, b in spans), tk
    assert re.search(r"^retimed: [\d.]+ s instead of [\d.]+ s, same path, within limits$",
                     res.stderr, re.M)
    _, slow = read_csv(out)
    ts, slow_xyz = slow[:, 0], slow[:, 1:4]
    s2, a2 = speed_acc(ts, slow_xyz)
    assert s2.max() <= v_max * (1 + 1e-6) and a2.max() <= a_max * (1 + 1e-6)
    assert ts[-1] - ts[0] > t[-1] - t[0]
    np.testing.assert_allclose(slow_xyz[[0, -1]], xyz[[0, -1]], atol=1e-9)
    # the same path: each new sample is close to the original polyline's samples
    step = np.linalg.norm(np.diff(xyz, axis=0), axis=1).max()
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(xyz).query(slow_xyz)
    assert dist.max() <= step
    back, _ = cKDTree(slow_xyz).query(xyz)
    assert back.max() <= step


def test_limits_without_retime_only_report(small, learned, tmp_path):
    _, table = read_csv(learned["csv"])
    speed, _ = speed_acc(table[:, 0], table[:, 1:4])
    out = tmp_path / "same.csv"
    res = ok(invoke(["learn", *small[1], "-o", out, "--max-speed", 0.8 * speed.max(), "-q"]))
    assert re.search(r"^keytraj: warning: limit exceeded: speed [\d.]+ \S+ > [\d.]+ \S+ "
                     r"from [\d.]+ s to "
                     r"[\d.]+ s$", res.stderr, re.M)
    assert "retimed" not in res.stderr
    np.testing.assert_allclose(read_csv(out)[1], table, atol=1e-12)
    res = invoke(["learn", *small[1], "-o", out, "--retime"])
    assert res.exit_code == 2 and "--max-speed" in res.stderr


# ------------------------------------------------------------------------------- compare
def test_compare_json_schema_ref_and_timings(small):
    _, files = small
    res = ok(invoke(["compare", *files, "--methods", "keytraj,calinon,asfour", "--ref",
                     files[1], "--json", "--timings"]))
    doc = json.loads(res.stdout)
    assert doc["cases"]
    n = 3 + len(files)
    for case in doc["cases"]:
        assert {"names", "matrix", "cumulative", "scaling"} <= set(case)
        assert case["names"][:3] == ["keytraj (Gen1)", "calinon (Gen2)", "asfour (Gen3)"]
        m = np.array(case["matrix"])
        assert m.shape == (n, n) and np.allclose(m, m.T) and np.allclose(np.diag(m), 0)
        assert len(case["cumulative"]) == n
        np.testing.assert_allclose(case["cumulative"], m[:, 3:].sum(axis=1), rtol=1e-9)
    dtw = [c for c in doc["cases"] if c["scaling"] != "linear"]
    assert len(dtw) == 1 and dtw[0]["references"] == [1]  # the --ref file
    assert {c["scaling"] for c in doc["cases"]} == {"linear", dtw[0]["scaling"]}
    assert set(doc["timings"]) == {"keytraj (Gen1)"}
    assert set(doc["timings"]["keytraj (Gen1)"]) >= {s.replace(" ", "_")
                                                    for s in TABLE_II_STEPS[:-1]}


def test_compare_tables_plots_and_table_iii(small, tmp_path):
    _, files = small
    res = ok(invoke(["compare", *files, "--methods", "keytraj,calinon,asfour,gmr",
                     "--gmr-components", "5", "--plot", tmp_path / "cmp", "--timings"]))
    assert_png(tmp_path / "cmp" / "fig14_rms_differences.png")
    assert_png(tmp_path / "cmp" / "fig15_cumulative.png")
    text = res.stdout
    assert "(Table II)" in text and "(Table III)" in text
    assert "Fig. 15" in text and "gmr (GMM/GMR)" in text
    for step in ("lbg clustering", "dtw alignment", "total"):
        assert re.search(rf"^{step}\s+\d+\.\d{{3}}\s+\d+\.\d{{3}}$", text, re.M)
    res = invoke(["compare", *files, "--ref", tmp_path / "elsewhere.csv"])
    assert res.exit_code == 2 and "--ref" in res.stderr
    res = invoke(["compare", *files, "--methods", "keytraj,nope"])
    assert res.exit_code == 2 and "--methods" in res.stderr


# ------------------------------------------------------------------------- input formats
def _rpy_quat_wxyz(rpy):
    return Rotation.from_euler("xyz", rpy).as_quat(scalar_first=True)


@pytest.fixture(scope="module")
def formats(small, tmp_path_factory):
    """The small set written as tool-pose .dat (m), NPZ (mm), C3D (mm) and ROS 2 bags (m)."""
    import ezc3d
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    s, _ = small
    folder = tmp_path_factory.mktemp("formats")
    out = {"dat": [], "npz": [], "c3d": [], "bag": []}
    ts = get_typestore(Stores.ROS2_HUMBLE)
    body = np.array([[60.0, 0, 0], [-30, 50, 0], [-30, -50, 0]])  # mm, centroid 0
    far = np.array([0.0, 0, 400])  # marker D, not part of the tool
    for k, (t, d) in enumerate(zip(s.times, s.demonstrations)):
        q = _rpy_quat_wxyz(d[:, 3:])
        # tool-pose text layout: x y z (m) and quaternion w x y z, plus force columns
        head = ("TimeStamp " + " ".join(f"read_tf.outport_pose.{i}" for i in range(7))
                + " jr3.force.x jr3.force.y")
        rows = np.column_stack([t, d[:, :3] / 1000, q, np.ones((len(t), 2))])
        p = folder / f"demo_{k}.dat"
        p.write_text(head + "\n" + "\n".join(" ".join(f"{v:.9g}" for v in r) for r in rows))
        out["dat"].append(str(p))
        # NPZ with time and units
        p = folder / f"demo_{k}.npz"
        np.savez(p, time=t, data=d, columns=np.array(s.columns), units=np.array("mm"))
        out["npz"].append(str(p))
        # C3D: markers A, B, C rigidly on the tool (centroid = tool tip), D elsewhere
        R = Rotation.from_euler("xyz", d[:, 3:]).as_matrix()
        xyz = np.concatenate([np.einsum("fij,kj->fki", R, body), np.einsum("fij,j->fi", R, far)
                              [:, None, :]], axis=1) + d[:, None, :3]
        c = ezc3d.c3d()
        c["parameters"]["POINT"]["RATE"]["value"] = [s.rate]
        c["parameters"]["POINT"]["LABELS"]["value"] = ("A", "B", "C", "D")
        c.add_parameter("POINT", "UNITS", "mm")
        pts = np.ones((4, 4, xyz.shape[0]))
        pts[:3] = xyz.transpose(2, 1, 0)
        c["data"]["points"] = pts
        p = folder / f"demo_{k}.c3d"
        c.write(str(p))
        out["c3d"].append(str(p))
        # ROS 2 bag: the tool on /tool, something else on /other
        p = folder / f"bag_{k}"
        write_pose_bag(p, t, d[:, :3] / 1000, q, ts, Writer)
        out["bag"].append(str(p))
    return s, out, folder


def write_pose_bag(path, t, pos, quat_wxyz, ts=None, Writer=None, other=True):
    """A ROS 2 bag with PoseStamped messages on /tool (and on /other, 1 m away)."""
    if ts is None:
        from rosbags.rosbag2 import Writer
        from rosbags.typesys import Stores, get_typestore

        ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types

    def pose_msg(tk, p, q):
        ns = int(round(tk * 1e9)) + 10**9
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world")
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]))
        return ns, T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)

    with Writer(path, version=9) as w:
        typ = "geometry_msgs/msg/PoseStamped"
        conns = [w.add_connection("/tool", typ, typestore=ts)]
        if other:
            conns.append(w.add_connection("/other", typ, typestore=ts))
        for tk, p, q in zip(t, pos, quat_wxyz):
            for c, off in zip(conns, (0.0, 1.0)):
                ns, msg = pose_msg(float(tk), [float(v) + off for v in p], [float(v) for v in q])
                w.write(c, ns, ts.serialize_cdr(msg, typ))
    return path


@pytest.mark.parametrize("kind, extra, scale, corner_tol", [
    ("dat", [], 1000.0, 6.0),                                  # metres, from the layout
    ("npz", [], 1.0, 6.0),                                     # mm, stated in the file
    # mm in the file, asked for m; the markers' orientation is relative to frame 0 (a
    # constant rotation away from the CSV's angles), so the features and the fit differ
    # a little: measured 12.0 mm
    ("c3d", ["--markers", "A,B,C", "--units", "m"], 1000.0, 15.0),
    ("bag", ["--topic", "/tool"], 1000.0, 6.0),                # metres (REP 103)
])
def test_input_formats_through_the_cli(kind, extra, scale, corner_tol, formats, tmp_path):
    s, files, _ = formats
    out = tmp_path / "gen.json"
    res = ok(invoke(["learn", *files[kind], *extra, "-o", out, "-q"]))
    assert quiet_stderr(res)
    doc = json.loads(out.read_text())
    assert doc["columns"] == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    assert doc["metadata"]["units"] == ("mm" if scale == 1.0 else "m")
    xyz = np.array([[r["x"], r["y"], r["z"]] for r in doc["samples"]])
    # wrong units or a wrong marker would miss by metres / decimetres; the small set's
    # corners are within 4.1 mm from CSV
    assert corner_errors(xyz * scale, s.corners).max() < corner_tol


def test_c3d_markers_choose_the_rigid_body(formats, tmp_path):
    """With D among the markers the centroid leaves the tool tip: the corners are missed."""
    s, files, _ = formats
    res = ok(invoke(["screen", *files["c3d"], "--markers", "A,B,C,D", "--json"]))
    assert json.loads(res.stdout)["statistics"]
    from keytraj.io import load_demonstration

    tip = load_demonstration(files["c3d"][0], markers=["A", "B", "C"]).data[:, :3]
    with_d = load_demonstration(files["c3d"][0], markers=["A", "B", "C", "D"]).data[:, :3]
    np.testing.assert_allclose(tip, s.demonstrations[0][:, :3], atol=1e-3)
    assert np.abs(with_d - tip).max() > 50


# -------------------------------------------------------------------------- input errors
def _bad_input(case, formats, small, tmp_path):
    """Return (argv without -o, the culprit path, a regex the reason must match)."""
    s, files, _ = formats
    if case in ("truncated_c3d", "truncated_c3d_params", "truncated_c3d_data"):
        raw = Path(files["c3d"][0]).read_bytes()
        bad = tmp_path / "cut.c3d"
        # 1000 and 700 bytes: inside the parameter section (ezc3d alone loops forever on
        # the 700-byte cut); 2/3: inside the frames (ezc3d alone reads fewer frames)
        cut = {"truncated_c3d": 1000, "truncated_c3d_params": 700,
               "truncated_c3d_data": 2 * len(raw) // 3}[case]
        bad.write_bytes(raw[:cut])
        return ["learn", bad, *files["c3d"][1:], "--markers", "A,B,C"], bad, "corrupt or trunc"
    if case == "garbage_c3d":
        bad = tmp_path / "junk.c3d"
        bad.write_bytes(b"\x00\x01not a c3d file" * 50)
        return ["learn", bad, *files["c3d"][1:], "--markers", "A,B,C"], bad, "not a C3D file"
    if case == "bag_without_topic":
        return (["learn", files["bag"][0], files["bag"][1], "--topic", "/nope"], files["bag"][0],
                "no topic '/nope'.*/other.*/tool")
    if case == "unknown_marker":
        return (["learn", *files["c3d"], "--markers", "A,B,Z"], files["c3d"][0],
                r"marker label\(s\) 'Z' not in the file")
    if case == "zero_quaternion":
        n = 30
        q = np.tile([1.0, 0, 0, 0], (n, 1))
        q[7] = 0.0
        bad = write_pose_bag(tmp_path / "zero_bag", np.arange(n) / 100, np.zeros((n, 3)), q)
        return ["learn", bad, files["bag"][0], "--topic", "/tool"], bad, "zero norm"
    if case == "short_bag":
        n = 5
        bad = write_pose_bag(tmp_path / "short_bag", np.arange(n) / 100, np.zeros((n, 3)),
                             np.tile([1.0, 0, 0, 0], (n, 1)))
        return (["learn", bad, files["bag"][0], "--topic", "/tool"], bad,
                "has 5 messages, need at least 10")
    assert case == "unknown_column"
    return (["learn", *small[1], "--columns", "x,y,w"], small[1][0],
            "has no column 'w'")


@pytest.mark.parametrize("case", ["truncated_c3d", "truncated_c3d_params",
                                  "truncated_c3d_data", "garbage_c3d", "bag_without_topic",
                                  "unknown_marker", "zero_quaternion", "short_bag",
                                  "unknown_column"])
def test_bad_input_one_line_exit_2_output_untouched(case, formats, small, tmp_path):
    argv, culprit, reason = _bad_input(case, formats, small, tmp_path)
    out = tmp_path / "out.csv"
    out.write_text("precious\n")
    proc = run_keytraj([*argv, "-o", out])
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"keytraj: error: {culprit}: "), lines[0]
    assert re.search(reason, lines[0]), lines[0]
    assert out.read_text() == "precious\n"


def test_output_problems_are_found_before_fitting(small, tmp_path):
    files = small[1]
    proc = run_keytraj(["learn", *files, "-o", tmp_path / "missing" / "g.csv"])
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"keytraj: error: {tmp_path / 'missing' / 'g.csv'}: the folder "
        f"{tmp_path / 'missing'} for the output does not exist"]
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "keep.txt").write_text("x")
    res = invoke(["learn", *files, "-o", tmp_path / "folder", "--output-format", "rosbag2"])
    assert res.exit_code == 2 and "not a ROS 2 bag folder" in res.stderr
    assert (tmp_path / "folder" / "keep.txt").read_text() == "x"
    res = invoke(["learn", *files, "-o", tmp_path / "g.txt"])
    assert res.exit_code == 2 and "--output-format" in res.stderr and "demonstrations" \
        not in res.stdout


# --------------------------------------------------------------- optional dependencies
def test_missing_ezc3d_says_how_to_install(formats, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ezc3d", None)  # import ezc3d -> ImportError
    res = invoke(["learn", *formats[1]["c3d"], "--markers", "A,B,C", "-o", tmp_path / "g.csv"])
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        f"keytraj: error: {formats[1]['c3d'][0]}: reading .c3d files needs the c3d extra (ezc3d "
        "is not installed): pip install 'keytraj[c3d]' (from a clone of the source: pip "
        "install '.[c3d]')"]


def test_missing_rosbags_says_how_to_install(formats, small, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    res = invoke(["learn", *formats[1]["bag"], "-o", tmp_path / "g.csv"])
    assert res.exit_code == 2 and "pip install 'keytraj[ros]'" in res.stderr
    res = invoke(["learn", *small[1], "-o", tmp_path / "b", "--output-format", "rosbag2"])
    assert res.exit_code == 2 and "pip install 'keytraj[ros]'" in res.stderr
    assert res.stdout == ""  # said before fitting


# --------------------------------------------------------------------------- help, docs
def test_help_lists_every_command_and_each_help_works():
    proc = run_keytraj(["--help"])
    assert proc.returncode == 0
    listed = re.findall(r"^  (\w+)\s", proc.stdout.split("Commands:")[1], flags=re.M)
    assert sorted(listed) == sorted(cli.commands) == ["adapt", "batch", "compare", "demo",
                                                      "learn", "plot", "report", "robot",
                                                      "screen"]
    for name in cli.commands:
        res = ok(invoke([name, "--help"]))
        assert res.stdout.startswith("Usage: ") and f" {name} " in res.stdout.splitlines()[0]


@pytest.mark.parametrize("command", sorted(cli.commands))
def test_every_command_is_documented_in_the_readme(command):
    """As sqlite-utils' test_docs: a command nobody can find in the README is a bug."""
    assert re.search(rf"\bkeytraj {command}\b", README.read_text())
