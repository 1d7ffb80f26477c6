"""``coopgvf export RUN_DIR --format mcap``: the ROS 2 log, read back by an independent reader.

The files are written with rosbags and read here with Foxglove's ``mcap`` and
``mcap-ros2-support`` (their own MCAP parser and CDR decoder, from the message definitions
stored in the file), and compared with ``results.nc`` and with the path and transformation
rebuilt from the scenario.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import rot_zyx
from coopgvf.cli import main as coopgvf_main
from coopgvf.outputs.export import (
    ExportError,
    export_run,
    parse_start,
    write_mcap,
    written_by_coopgvf,
)
from coopgvf.outputs.export.mcap import path_indices
from coopgvf.scenario import load_text

# runs and MCAP round trips of whole runs
pytestmark = pytest.mark.slow


def read_mcap(path: Path) -> dict:
    """Every message of ``path``: ``topic -> [(log_time, publish_time, message)]``, the schema
    name of each topic, and the file's metadata records."""
    messages: dict[str, list] = defaultdict(list)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        encodings = {c.message_encoding for c in summary.channels.values()}
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            messages[channel.topic].append((message.log_time, message.publish_time, decoded))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return {"profile": header.profile, "types": types, "messages": messages,
            "metadata": metadata, "encodings": encodings}


def quaternion_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``(x, y, z, w)``, written out by hand."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def stamp_ns(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


def export(run_dir: Path, out: Path, *extra: str) -> int:
    return coopgvf_main(["export", str(run_dir), "--format", "mcap", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def vehicle_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("unicycle") / "run"
    code = coopgvf_main(["run", "paper-2d-unicycle", "--out", str(out), "--set", "t_end=2",
                         "--no-figures", "--quiet"])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def log2d(dir2d, tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap2d") / "paper-2d.mcap"
    assert export(dir2d, out) == 0
    return read_mcap(out)


@pytest.fixture(scope="module")
def log3d(dir3d, tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap3d") / "paper-3d.mcap"
    assert export(dir3d, out, "--start", "1700000000.5", "--path-rate", "0") == 0
    return read_mcap(out)


def saved(run_dir: Path):
    """``results.nc`` and the system rebuilt from its scenario text."""
    with xr.open_dataset(run_dir / "results.nc", engine="netcdf4") as ds:
        ds = ds.load()
    return ds, load_text(ds.attrs["scenario"]).build_system()


# ------------------------------------------------------------------------- topics and counts
def expected_types(n_agents: int, edges: list[str], extras=()) -> dict[str, str]:
    f64, pose = "std_msgs/msg/Float64", "geometry_msgs/msg/PoseStamped"
    out = {"/coopgvf/run_info": "std_msgs/msg/String", "/coopgvf/target/pose": pose,
           "/coopgvf/path": "nav_msgs/msg/Path", "/tf": "tf2_msgs/msg/TFMessage"}
    for i in range(1, n_agents + 1):
        out[f"/coopgvf/agent_{i}/pose"] = pose
        for name in ("theta", "path_error", "field_norm", *extras):
            out[f"/coopgvf/agent_{i}/{name}"] = f64
    for e in edges:
        i, j = e.split("-")
        out[f"/coopgvf/edge_{i}_{j}/coordination_error"] = f64
    return out


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_topics_types_and_counts(which, log2d, log3d, dir2d, dir3d):
    log, run_dir = (log2d, dir2d) if which == "2d" else (log3d, dir3d)
    ds, _ = saved(run_dir)
    n_t = ds.sizes["time"]
    assert log["profile"] == "ros2"
    assert log["encodings"] == {"cdr"}
    assert log["types"] == expected_types(ds.sizes["agent"], list(ds["edge"].values))
    for topic, msgs in log["messages"].items():
        if topic == "/coopgvf/run_info":
            assert len(msgs) == 1
        elif topic == "/coopgvf/path" and which == "2d":
            assert 1 < len(msgs) < n_t  # decimated to 10 Hz (output every 0.01 s)
        else:
            assert len(msgs) == n_t, topic


def test_the_rosbag2_metadata_is_in_the_file(log2d):
    meta = log2d["metadata"]["rosbag2"]["serialized_metadata"]
    assert "storage_identifier: mcap" in meta
    assert "coopgvf.writer: coopgvf" in meta


def test_run_info_says_which_run(log3d, dir3d):
    ((log_time, _, msg),) = log3d["messages"]["/coopgvf/run_info"]
    info = json.loads(msg.data)
    assert info["writer"] == "coopgvf"
    assert info["run"] == "paper-3d"
    assert info["time_origin_ns"] == 1_700_000_000_500_000_000
    assert info["frames"] == {"inertial": "map", "target": "target"}
    assert info["source"] == str(dir3d / "results.nc")
    assert "lissajous" in info["scenario"]
    assert log_time == 1_700_000_000_500_000_000


# ------------------------------------------------------------------------- values and times
@pytest.mark.parametrize("which", ["2d", "3d"])
def test_stamps_and_positions_equal_results(which, log2d, log3d, dir2d, dir3d):
    log, run_dir = (log2d, dir2d) if which == "2d" else (log3d, dir3d)
    start = 0 if which == "2d" else 1_700_000_000_500_000_000
    ds, _ = saved(run_dir)
    t = ds["time"].values
    want_ns = start + np.round(t * 1e9).astype(np.int64)
    position = ds["position"].values
    for i in range(ds.sizes["agent"]):
        msgs = log["messages"][f"/coopgvf/agent_{i + 1}/pose"]
        log_ns = np.array([m[0] for m in msgs])
        np.testing.assert_array_equal(log_ns, want_ns)
        np.testing.assert_array_equal([m[1] for m in msgs], want_ns)  # publish time too
        np.testing.assert_array_equal([stamp_ns(m[2].header) for m in msgs], want_ns)
        assert {m[2].header.frame_id for m in msgs} == {"map"}
        got = np.array([[m[2].pose.position.x, m[2].pose.position.y, m[2].pose.position.z]
                        for m in msgs])
        np.testing.assert_allclose(got[:, : ds.sizes["axis"]], position[:, i], rtol=0, atol=1e-9)
        if which == "2d":
            assert np.all(got[:, 2] == 0.0)
        quats = {(m[2].pose.orientation.x, m[2].pose.orientation.y, m[2].pose.orientation.z,
                  m[2].pose.orientation.w) for m in msgs}
        assert quats == {(0.0, 0.0, 0.0, 1.0)}  # single integrators: no heading
        for name in ("theta", "path_error", "field_norm"):
            values = [m[2].data for m in log["messages"][f"/coopgvf/agent_{i + 1}/{name}"]]
            np.testing.assert_allclose(values, ds[name].values[:, i], rtol=0, atol=1e-9)
    for e, label in enumerate(ds["edge"].values):
        topic = "/coopgvf/edge_{}_{}/coordination_error".format(*str(label).split("-"))
        values = [m[2].data for m in log["messages"][topic]]
        np.testing.assert_allclose(values, ds["coordination_error"].values[:, e], atol=1e-9)


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_target_pose_and_tf(which, log2d, log3d, dir2d, dir3d):
    log, run_dir = (log2d, dir2d) if which == "2d" else (log3d, dir3d)
    ds, _ = saved(run_dir)
    att = ds["target_attitude"].values
    n = ds.sizes["axis"]
    poses = log["messages"]["/coopgvf/target/pose"]
    tfs = log["messages"]["/tf"]
    for k in (0, len(poses) // 2, len(poses) - 1):
        pose = poses[k][2].pose
        want = rot_zyx(att[k]) if n == 3 else rot_zyx([0.0, 0.0, att[k, 0]])
        np.testing.assert_allclose(quaternion_matrix(pose.orientation), want, atol=1e-12)
        p = [pose.position.x, pose.position.y, pose.position.z][:n]
        np.testing.assert_allclose(p, ds["target_position"].values[k], atol=1e-9)
        (tf,) = tfs[k][2].transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("map", "target")
        assert tf.transform.translation.x == pose.position.x
        assert tf.transform.rotation.w == pose.orientation.w


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_path_is_the_moving_path_at_its_time(which, log2d, log3d, dir2d, dir3d):
    log, run_dir = (log2d, dir2d) if which == "2d" else (log3d, dir3d)
    start = 0 if which == "2d" else 1_700_000_000_500_000_000
    ds, system = saved(run_dir)
    t, zeta = ds["time"].values, np.concatenate(
        [ds["target_position"].values, ds["target_attitude"].values], axis=1)
    path = system.field.path
    theta = np.linspace(0.0, path.period, 120)  # one period of the closed path
    in_p = path.evaluate(theta)
    index = {int(v): k for k, v in enumerate(start + np.round(t * 1e9).astype(np.int64))}
    msgs = log["messages"]["/coopgvf/path"]
    for log_ns, _, msg in msgs:
        k = index[log_ns]
        assert stamp_ns(msg.header) == log_ns and msg.header.frame_id == "map"
        got = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                        for p in msg.poses])
        n = ds.sizes["axis"]
        # {I} point = C(zeta) {P} point + target position, C written out by hand
        rot = rot_zyx(zeta[k, 3:]) if n == 3 else rot_zyx([0.0, 0.0, zeta[k, 2]])[:2, :2]
        want = in_p @ rot.T + zeta[k, :n]
        np.testing.assert_allclose(got[:, :n], want, atol=1e-9)
    # the agents, once on the path, lie on the published polyline (within its sampling)
    last = msgs[-1][2]
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z][:ds.sizes["axis"]]
                    for p in last.poses])
    spacing = np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1))
    for i, x in enumerate(ds["position"].values[index[msgs[-1][0]]]):
        nearest = np.min(np.linalg.norm(pts - x, axis=1))
        assert nearest <= ds["path_error"].values[-1, i] + spacing


def test_path_times_are_decimated_to_the_rate(log2d, dir2d):
    ds, _ = saved(dir2d)
    t = ds["time"].values
    times = np.array([m[0] for m in log2d["messages"]["/coopgvf/path"]]) / 1e9
    assert times[0] == t[0] and times[-1] == pytest.approx(t[-1], abs=1e-9)
    gaps = np.diff(times[:-1])
    dt = float(np.median(np.diff(t)))
    assert np.all(gaps > 0.1 - dt / 2) and np.all(gaps < 0.1 + dt + 1e-9)


def test_path_indices_every_sample_and_property():
    t = np.linspace(0.0, 7.3, 731)
    assert len(path_indices(t, 0.0)) == len(t)
    idx = path_indices(t, 3.0)
    slots = np.floor(t[idx[:-1]] * 3.0 + 1e-9)
    assert len(set(slots)) == len(slots) == math.floor(7.3 * 3.0) + 1
    assert idx[-1] == len(t) - 1
    with pytest.raises(ExportError, match="path-rate"):
        path_indices(t, -1.0)


def test_vehicle_run_has_headings_and_commands(vehicle_dir, tmp_path):
    out = tmp_path / "unicycle.mcap"
    assert export(vehicle_dir, out) == 0
    log = read_mcap(out)
    ds, _ = saved(vehicle_dir)
    extras = [n for n, v in ds.data_vars.items()
              if v.attrs.get("coopgvf_extra") and v.dims == ("time", "agent")]
    assert {"heading", "speed_command", "turn_rate_command"} <= set(extras)
    assert log["types"] == expected_types(ds.sizes["agent"], list(ds["edge"].values), extras)
    for i in range(ds.sizes["agent"]):
        base = f"/coopgvf/agent_{i + 1}"
        for name in extras:
            values = [m[2].data for m in log["messages"][f"{base}/{name}"]]
            np.testing.assert_allclose(values, ds[name].values[:, i], atol=1e-9)
        for k, (_, _, msg) in enumerate(log["messages"][f"{base}/pose"]):
            psi = ds["heading"].values[k, i]
            want = rot_zyx([0.0, 0.0, psi])
            np.testing.assert_allclose(quaternion_matrix(msg.pose.orientation), want, atol=1e-12)


def test_write_mcap_from_python_and_arrays_of_other_shapes(tmp_path, dir2d):
    from coopgvf.scenario.runner import load_run

    result = load_run(dir2d)
    n_t = len(result.t)
    table = np.arange(n_t * 2 * 3, dtype=float).reshape(n_t, 2, 3)
    result.extra["wind"] = (("time", "agent", "axis"), table, {"units": "m/s"})
    result.extra["gains"] = (("agent",), np.ones(2), {})  # no time: not a time series
    out = write_mcap(result, tmp_path / "x.mcap", start_ns=5, path_rate=1.0)
    log = read_mcap(out)
    assert "/coopgvf/gains" not in log["types"]
    assert log["types"]["/coopgvf/wind"] == "std_msgs/msg/Float64MultiArray"
    msgs = log["messages"]["/coopgvf/wind"]
    assert len(msgs) == n_t and msgs[0][0] == 5
    k = n_t // 2
    msg = msgs[k][2]
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [("agent", 2, 6),
                                                                     ("axis", 3, 3)]
    np.testing.assert_array_equal(np.asarray(msg.data).reshape(2, 3), table[k])
    assert len(log["messages"]["/coopgvf/path"]) == 4  # t = 0, 1, 2 and 3 s (the last)


@pytest.mark.parametrize("aviation", [True, False])
def test_agent_attitude_from_heading_roll_and_pitch(tmp_path, dir2d, aviation):
    """REP 103: ``Rz(yaw) Ry(-pitch) Rx(roll)`` with the roll positive right wing down and the
    pitch positive nose up; series in aviation's conventions (aircraft runs: the heading from
    north, clockwise) or in those of before (no ``convention``: the heading of {I}, the roll
    positive left wing down)."""
    from coopgvf.model.aviation import FROM_NORTH_CLOCKWISE, NOSE_UP, RIGHT_WING_DOWN
    from coopgvf.scenario.runner import load_run

    result = load_run(dir2d)
    n_t = len(result.t)
    rng = np.random.default_rng(3)
    angles = {k: rng.uniform(-1.0, 1.0, (n_t, 2)) for k in ("heading", "roll", "pitch")}
    angles["heading"][5, 1] = np.nan  # no heading at one sample: identity there
    conventions = {"heading": FROM_NORTH_CLOCKWISE, "roll": RIGHT_WING_DOWN, "pitch": NOSE_UP}
    for k, v in angles.items():
        attrs = {"units": "rad", **({"convention": conventions[k]} if aviation else {})}
        result.extra[k] = (("time", "agent"), v, attrs)
    log = read_mcap(write_mcap(result, tmp_path / "att.mcap"))
    for i in range(2):
        for k, (_, _, msg) in enumerate(log["messages"][f"/coopgvf/agent_{i + 1}/pose"]):
            q = msg.pose.orientation
            if (k, i) == (5, 1):
                assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)
                continue
            roll, pitch, heading = (angles[n][k, i] for n in ("roll", "pitch", "heading"))
            if aviation:
                want = rot_zyx([roll, -pitch, math.pi / 2 - heading])
            else:
                want = rot_zyx([-roll, -pitch, heading])
            np.testing.assert_allclose(quaternion_matrix(q), want, atol=1e-12)


@pytest.mark.parametrize("name", ["pose", "path", "agent_1", "9lives", "a-b", "x__y"])
def test_extra_names_that_cannot_be_topics_are_refused(name, tmp_path, dir2d):
    from coopgvf.scenario.runner import load_run

    result = load_run(dir2d)
    result.extra[name] = (("time", "agent"), np.zeros((len(result.t), 2)), {})
    with pytest.raises(ExportError, match=repr(name).replace("(", r"\(")):
        write_mcap(result, tmp_path / "x.mcap")
    assert not list(tmp_path.iterdir())


def test_run_without_path_writes_no_path(tmp_path, dir2d):
    from coopgvf.scenario.runner import load_run

    result = load_run(dir2d)
    result.path = result.transform = None
    log = read_mcap(write_mcap(result, tmp_path / "bare.mcap"))
    assert "/coopgvf/path" not in log["types"] and "/tf" not in log["types"]
    assert "/coopgvf/target/pose" in log["types"]


# ------------------------------------------------------------------------- --start
def test_parse_start():
    assert parse_start("12.5") == 12_500_000_000
    assert parse_start("2024-05-01T14:00:00+02:00") == parse_start("2024-05-01T12:00:00Z")
    for bad, match in (("soon", "ISO 8601"), ("2024-05-01T12:00:00", "UTC offset"),
                       ("nan", "finite"), ("-1", "between"), ("3e9", "between")):
        with pytest.raises(ExportError, match=match):
            parse_start(bad)


def test_times_out_of_range_are_refused(tmp_path, dir2d):
    from coopgvf.scenario.runner import load_run

    result = load_run(dir2d)
    result.t = result.t - 10.0  # starts at t = -10 s: before the epoch with --start 0
    with pytest.raises(ExportError, match="1970"):
        write_mcap(result, tmp_path / "neg.mcap")
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------- the command and files
def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coopgvf: error: "), err
    return err


def test_default_output_is_run_mcap(tmp_path, dir2d, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(dir2d, run)
    assert coopgvf_main(["export", str(run)]) == 0
    assert "run.mcap written" in capsys.readouterr().out
    assert written_by_coopgvf(run / "run.mcap")
    # no temporary file is left beside the run's own manifest
    from coopgvf.base.output_folder import MANIFEST_NAME

    hidden = sorted(p.name for p in run.iterdir() if p.name.startswith("."))
    assert hidden == [MANIFEST_NAME]


def test_existing_output_needs_force_and_is_replaced(tmp_path, dir2d, capsys):
    out = tmp_path / "a.mcap"
    assert export(dir2d, out) == 0
    first = out.read_bytes()
    assert export(dir2d, out, "--start", "100") == 2
    assert "--force" in one_line_error(capsys)
    assert out.read_bytes() == first
    assert export(dir2d, out, "--start", "100", "--force") == 0
    log = read_mcap(out)
    assert log["messages"]["/coopgvf/agent_1/pose"][0][0] == 100 * 10**9
    # no temporary left; the manifest beside it records that coopgvf wrote a.mcap
    assert sorted(p.name for p in tmp_path.iterdir()) == [".coopgvf-manifest.json", "a.mcap"]


def foreign_mcap(path: Path) -> None:
    """A ROS 2 MCAP file someone else wrote (with Foxglove's writer), same topic names."""
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data")
        writer.write_message("/coopgvf/run_info", schema, {"data": '{"writer": "else"}'},
                             log_time=0, publish_time=0)
        writer.finish()


@pytest.mark.parametrize("kind", ["text", "mcap"])
def test_force_never_replaces_a_foreign_file(kind, tmp_path, dir2d, capsys):
    out = tmp_path / "theirs.mcap"
    if kind == "text":
        out.write_text("not ours\n")
    else:
        foreign_mcap(out)
    before = out.read_bytes()
    assert not written_by_coopgvf(out)
    assert export(dir2d, out, "--force") == 2
    assert "not written by coopgvf" in one_line_error(capsys)
    assert out.read_bytes() == before


def test_export_is_in_the_manifest_and_run_force_removes_it(tmp_path, dir2d):
    import shutil

    from coopgvf.base.output_folder import read_manifest

    run = tmp_path / "run"
    shutil.copytree(dir2d, run)
    assert coopgvf_main(["export", str(run)]) == 0
    assert "run.mcap" in read_manifest(run).files  # recorded with the run's own files
    # export --force again replaces it and keeps it listed, with its new contents
    assert coopgvf_main(["export", str(run), "--force", "--start", "5"]) == 0
    from coopgvf.base.output_folder import file_digest

    assert read_manifest(run).files["run.mcap"]["sha256"] == file_digest(run / "run.mcap")
    assert coopgvf_main(["run", "paper-2d", "--out", str(run), "--force", "--set", "t_end=1",
                         "--no-figures", "--quiet"]) == 0
    assert not (run / "run.mcap").exists()  # the stale export went with the old run
    assert "run.mcap" not in read_manifest(run).files


def test_an_unlisted_mcap_that_says_it_is_coopgvf_s_is_not_replaced(tmp_path, dir2d, capsys):
    """A run.mcap carrying coopgvf's run record but not listed in the run's manifest (an old
    export, or a forged one: what a file says of itself is no proof) is not replaced, with or
    without --force; only the manifest proves that coopgvf wrote a file."""
    import shutil

    from coopgvf.base.output_folder import read_manifest

    run = tmp_path / "run"
    shutil.copytree(dir2d, run)
    assert export(dir2d, tmp_path / "old.mcap") == 0
    shutil.copy(tmp_path / "old.mcap", run / "run.mcap")
    before = (run / "run.mcap").read_bytes()
    assert "run.mcap" not in read_manifest(run).files and written_by_coopgvf(run / "run.mcap")
    for force in ([], ["--force"]):
        assert coopgvf_main(["export", str(run), *force]) == 2
        assert "'run.mcap' was not written by coopgvf" in one_line_error(capsys).replace(
            str(run) + "/", "")
    assert (run / "run.mcap").read_bytes() == before
    assert "run.mcap" not in read_manifest(run).files


@pytest.mark.parametrize("kind", ["text", "mcap", "changed"])
def test_run_force_never_touches_a_foreign_run_mcap(kind, tmp_path, dir2d, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(dir2d, run)
    mcap = run / "run.mcap"
    if kind == "text":
        mcap.write_text("not ours\n")
    elif kind == "mcap":
        foreign_mcap(mcap)
    else:  # coopgvf's export, changed afterwards: no longer what the manifest lists
        assert coopgvf_main(["export", str(run)]) == 0
        with open(mcap, "ab") as f:
            f.write(b"\0")
    before = mcap.read_bytes()
    code = coopgvf_main(["run", "paper-2d", "--out", str(run), "--force", "--set", "t_end=1",
                         "--no-figures", "--quiet"])
    if kind == "changed":  # listed but changed: the run refuses the folder, as for its own files
        assert code == 2 and "run.mcap' was changed after coopgvf" in one_line_error(capsys)
    else:
        assert code == 0
    assert mcap.read_bytes() == before


def test_bad_inputs_are_one_line(tmp_path, dir2d, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        (["export", str(empty)], "holds no results.nc"),
        (["export", str(tmp_path / "missing")], "is not a directory"),
        (["export", str(dir2d), "--out", str(tmp_path / "x.bag")], "must end in .mcap"),
        (["export", str(dir2d), "--out", str(empty)], "must end in .mcap"),
        (["export", str(dir2d), "--out", str(tmp_path / "no" / "x.mcap")], "does not exist"),
        (["export", str(dir2d), "--out", str(tmp_path / "s.mcap"), "--start", "soon"],
         "--start"),
        (["export", str(dir2d), "--out", str(tmp_path / "r.mcap"), "--path-rate", "-2"],
         "--path-rate"),
        (["export", str(dir2d), "--format", "csv"], "invalid choice"),
    ]
    for argv, match in cases:
        try:
            code = coopgvf_main(argv)
        except SystemExit as stop:  # argparse's own usage errors
            code = stop.code
        assert code == 2, argv
        assert match in one_line_error(capsys), argv
    dir_out = tmp_path / "d.mcap"
    dir_out.mkdir()
    assert coopgvf_main(["export", str(dir2d), "--out", str(dir_out)]) == 2
    assert "is a directory" in one_line_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap", "empty"]


def test_a_foreign_netcdf_is_not_a_run(tmp_path, capsys):
    run = tmp_path / "other"
    run.mkdir()
    xr.Dataset({"temperature": ("x", np.arange(3.0))}).to_netcdf(run / "results.nc")
    assert coopgvf_main(["export", str(run)]) == 2
    assert "is not the results of a coopgvf run" in one_line_error(capsys)
    with pytest.raises(ExportError, match="is not the results of a coopgvf run"):
        export_run(run)
