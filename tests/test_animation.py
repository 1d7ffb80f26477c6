"""Animations of a run: frames, durations, pixels, MP4 container, the command and its errors."""

from __future__ import annotations

import argparse
import re
import subprocess
import types
from pathlib import Path

import imageio_ffmpeg
import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from coopgvf.cli import animate as animate_command
from coopgvf.cli import main as coopgvf_main
from coopgvf.errors import CoopGVFError
from coopgvf.outputs.animation import AnimationError, animate, frame_indices
from coopgvf.outputs.animation.scene import Scene
from coopgvf.outputs.presentation import agent_colors, heading_vectors
from coopgvf.outputs.run_data import OutputError
from coopgvf.scenario.runner import load_run


@pytest.fixture(scope="module")
def run2d(dir2d):
    return load_run(dir2d)


@pytest.fixture(scope="module")
def run3d(dir3d):
    return load_run(dir3d)


def _frames(path: Path) -> tuple[list[np.ndarray], list[int]]:
    """Every frame of a GIF as RGB arrays (composited), and each frame's delay (ms)."""
    frames, delays = [], []
    with Image.open(path) as im:
        for n in range(im.n_frames):
            im.seek(n)
            delays.append(im.info["duration"])
            frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    return frames, delays


def _args(directory, **kw) -> argparse.Namespace:
    base = dict(directory=str(directory), format="gif", fps=20, out=None, debug=False)
    base.update(kw)
    return argparse.Namespace(**base)


# -- loading -------------------------------------------------------------------------------------
def test_load_run_rebuilds_path_and_transform(run2d, run3d):
    for result, dim, n in ((run2d, 2, 2), (run3d, 3, 4)):
        assert result.dim == dim and result.n_agents == n
        assert result.path is not None and result.transform is not None
        # the transformation maps the stored {I} positions onto the stored {P} positions
        k = len(result.t) // 2
        xp = result.transform.forward(result.position[k], result.target_state[k],
                                      float(result.t[k]))
        np.testing.assert_allclose(xp, result.position_moving[k], atol=1e-9)


def test_load_run_without_results(tmp_path):
    with pytest.raises(OutputError, match=r"no results\.nc"):
        load_run(tmp_path)


def test_heading_follows_the_attitude(run2d, run3d):
    psi = run2d.target_attitude[:, 0]
    np.testing.assert_allclose(heading_vectors(run2d), np.c_[np.cos(psi), np.sin(psi)])
    # 3-D: the body x axis mapped by the rigid transform
    h = heading_vectors(run3d)
    k = len(run3d.t) - 1
    zeta = run3d.target_state[k]
    tip = run3d.transform.inverse(np.array([1.0, 0.0, 0.0]), zeta) - zeta[:3]
    np.testing.assert_allclose(h[k], tip, atol=1e-12)


# -- frames --------------------------------------------------------------------------------------
def test_frame_indices_real_time_capped():
    long = types.SimpleNamespace(t=np.linspace(0.0, 100.0, 10001))
    idx = frame_indices(long, fps=20)
    assert len(idx) == 400  # 20 s of video at most
    assert idx[0] == 0 and idx[-1] == 10000
    short = types.SimpleNamespace(t=np.linspace(0.0, 3.0, 301))
    idx = frame_indices(short, fps=20)
    assert len(idx) == 60  # real time: 3 s at 20 fps
    np.testing.assert_allclose(np.diff(short.t[idx]), 3.0 / 59, atol=0.0101)  # snapped
    sparse = types.SimpleNamespace(t=np.linspace(0.0, 3.0, 11))
    assert len(frame_indices(sparse, fps=20)) == 11  # never more frames than samples
    assert len(frame_indices(short, fps=10, duration=1.5)) == 15
    assert frame_indices(types.SimpleNamespace(t=np.array([0.0])), fps=20).tolist() == [0]


@pytest.mark.parametrize("bad", [0, -1, float("nan"), "x"])
def test_frame_indices_bad_fps(bad):
    with pytest.raises(AnimationError, match="fps"):
        frame_indices(types.SimpleNamespace(t=np.linspace(0, 1, 11)), fps=bad)


# -- GIF -------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def gif2d(run2d, tmp_path_factory):
    calls = []
    out = tmp_path_factory.mktemp("gif") / "anim.gif"
    written = animate(run2d, out, fps=10, dpi=50, progress=lambda i, n: calls.append((i, n)))
    return written, calls


@pytest.mark.video
def test_gif_frames_and_duration(gif2d):
    path, _ = gif2d
    frames, delays = _frames(path)
    assert len(frames) == 30  # 3 s of run, real time, at 10 fps
    assert set(delays) == {100}
    assert sum(delays) / 1000 == pytest.approx(3.0)
    with Image.open(path) as im:
        assert im.format == "GIF"
        width, height = im.size
    assert height == 240 and width % 2 == 0 and width > height  # 4.8 in at 50 dpi


@pytest.mark.video
def test_gif_frames_differ(gif2d):
    frames, _ = _frames(gif2d[0])
    changed = [np.count_nonzero(np.any(a != b, axis=-1)) for a, b in zip(frames, frames[1:],
                                                                          strict=False)]
    assert min(changed) > 20  # every frame moves something (agents, clock)
    assert np.count_nonzero(np.any(frames[0] != frames[-1], axis=-1)) > 500


@pytest.mark.video
def test_gif_first_frame_shows_agents_where_they_are(gif2d, run2d):
    frames, _ = _frames(gif2d[0])
    first = frames[0]
    height = first.shape[0]
    # the same layout as the animation (the scene is laid out once, deterministically)
    scene = Scene(run2d, frame_indices(run2d, fps=10), 0.75, 50)
    try:
        colors = agent_colors(run2d.n_agents)
        for ax, x in ((scene.ax_i, run2d.position), (scene.ax_p, run2d.position_moving)):
            for i, color in enumerate(colors):
                px, py = ax.transData.transform(x[0, i])
                col, row = round(px), round(height - py)
                patch = first[max(row - 3, 0) : row + 4, max(col - 3, 0) : col + 4]
                want = np.array(to_rgb(color)) * 255
                dist = np.linalg.norm(patch - want, axis=-1)
                assert dist.min() < 30, (ax.get_title(), i, dist.min())
    finally:
        scene.fig.clear()
    # and the background is white away from everything (top-left corner)
    assert np.all(first[:3, :3] == 255)


@pytest.mark.video
def test_gif_progress_and_no_leftovers(gif2d):
    path, calls = gif2d
    assert calls[-1] == (30, 30) and len(calls) == 30
    assert [c[0] for c in calls] == list(range(1, 31))
    assert sorted(p.name for p in path.parent.iterdir()) == ["anim.gif"]


@pytest.mark.video
def test_gif_replaces_existing_file(run2d, tmp_path):
    out = tmp_path / "a.gif"
    out.write_bytes(b"old")
    animate(run2d, out, fps=5, dpi=30)
    with Image.open(out) as im:
        assert im.n_frames == 15
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


@pytest.mark.video
def test_3d_gif(run3d, tmp_path):
    out = animate(run3d, tmp_path / "sub" / "a3.gif", fps=10, dpi=40)
    frames, delays = _frames(out)
    assert len(frames) == 20 and sum(delays) == 2000
    assert frames[0].shape == (208, 440, 3)  # 11 x 5.2 in at 40 dpi
    assert np.count_nonzero(np.any(frames[0] != frames[-1], axis=-1)) > 200
    scene = Scene(run3d, frame_indices(run3d, fps=10), 0.5, 40)
    try:
        assert scene.ax_i.name == "3d" and scene.ax_p.name == "3d"
    finally:
        scene.fig.clear()


# -- MP4 -------------------------------------------------------------------------------------------
@pytest.mark.video
def test_mp4_container_and_duration(run2d, tmp_path):
    before = matplotlib.rcParams["animation.ffmpeg_path"]
    out = animate(run2d, tmp_path / "a.mp4", fmt="mp4", fps=10, dpi=50)
    assert matplotlib.rcParams["animation.ffmpeg_path"] == before  # set locally only
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp"
    n_frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == 30
    assert secs == pytest.approx(3.0, abs=0.05)
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(out)],
                           capture_output=True, text=True, check=False)
    match = re.search(r"Duration: (\d+):(\d+):([\d.]+)", probe.stderr)
    assert match, probe.stderr
    h, m, s = match.groups()
    assert 3600 * int(h) + 60 * int(m) + float(s) == pytest.approx(3.0, abs=0.05)
    assert "h264" in probe.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4"]


# -- errors --------------------------------------------------------------------------------------
def test_animate_bad_arguments(run2d, tmp_path):
    with pytest.raises(AnimationError, match="format"):
        animate(run2d, tmp_path / "a.avi", fmt="avi")
    with pytest.raises(AnimationError, match="dpi"):
        animate(run2d, tmp_path / "a.gif", dpi=0)
    with pytest.raises(AnimationError, match="duration"):
        animate(run2d, tmp_path / "a.gif", duration=-1)
    assert list(tmp_path.iterdir()) == []


def test_cli_main_needs_results(tmp_path):
    with pytest.raises(CoopGVFError, match=r"no results\.nc"):
        animate_command.run(_args(tmp_path))


@pytest.mark.parametrize("fps", [0, -5])
def test_cli_main_bad_fps(dir2d, fps):
    with pytest.raises(CoopGVFError, match="--fps"):
        animate_command.run(_args(dir2d, fps=fps))


def test_cli_main_suffix_mismatch(dir2d, tmp_path):
    with pytest.raises(CoopGVFError, match="--format mp4"):
        animate_command.run(_args(dir2d, out=str(tmp_path / "x.mp4")))


@pytest.mark.video
def test_cli_animate_default_output(dir2d, capsys):
    assert coopgvf_main(["animate", str(dir2d), "--fps", "5"]) == 0
    out = dir2d / "animation.gif"
    assert f"animation written to {out}" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.n_frames == 15


def test_cli_animate_error_is_one_line(tmp_path, capsys):
    assert coopgvf_main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopgvf: error:") and err.count("\n") == 1
    assert coopgvf_main(["animate", str(tmp_path), "--fps", "0"]) == 2
    assert "--fps" in capsys.readouterr().err
