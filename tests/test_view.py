"""The interactive HTML view on plotly: one offline file, its figure, the command, a browser."""

from __future__ import annotations

import argparse
import base64
import dataclasses
import io
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from coopgvf.cli import main as coopgvf_main
from coopgvf.cli import view as view_command
from coopgvf.errors import CoopGVFError
from coopgvf.outputs import view_figure as vf
from coopgvf.outputs.animation import AnimationError
from coopgvf.outputs.view import plotly_js, read_view_data, sample_indices, write_view
from coopgvf.scenario.runner import load_run

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def pages(dir2d, dir3d, tmp_path_factory):
    """``{dim: (result, page file)}`` for the 2-D and the 3-D run."""
    out = tmp_path_factory.mktemp("views")
    found = {}
    for dim, directory in ((2, dir2d), (3, dir3d)):
        result = load_run(directory)
        found[dim] = (result, write_view(result, out=out / f"view{dim}.html"))
    return found


def _stretched(result, n: int):
    """``result`` resampled onto ``n`` samples (nearest sample), for the decimation."""
    pick = np.round(np.linspace(0, len(result.t) - 1, n)).astype(int)
    arrays = ("position", "position_moving", "theta", "target_state", "path_error",
              "coordination_error", "field_norm")
    return dataclasses.replace(
        result, t=np.linspace(result.t[0], result.t[-1], n),
        **{name: getattr(result, name)[pick] for name in arrays},
    )


def _swarm(result, n: int):
    """``result``'s agents repeated to ``n`` agents on a ring of edges, each shifted a little."""
    pick = np.arange(n) % result.n_agents
    shift = np.arange(n)[None, :, None] * 1e-3
    edges = tuple((i + 1, (i + 1) % n + 1) for i in range(n))
    coord = np.tile(result.coordination_error[:, :1], (1, n)) * np.linspace(0.5, 1.5, n)
    return dataclasses.replace(
        result, position=result.position[:, pick] + shift,
        position_moving=result.position_moving[:, pick] + shift, theta=result.theta[:, pick],
        path_error=result.path_error[:, pick] * np.linspace(1, 2, n), field_norm=result.field_norm[
            :, pick], edges=edges, offsets=np.zeros(n), coordination_error=coord, extra={})


def _traces(fig, name: str, mode: str | None = None, scene: str = "scene"):
    """Indices of the traces named ``name`` (of ``mode``) in the scene ``scene``."""
    def where(tr):
        return tr.get("scene", {"x": "scene", "x2": "scene2"}.get(tr.get("xaxis"), "series"))
    return [j for j, tr in enumerate(fig["data"]) if tr.get("name") == name
            and (mode is None or tr.get("mode") == mode) and where(tr) == scene]


def _xyz(trace, dim: int) -> np.ndarray:
    return np.stack([np.asarray(trace[c], dtype=float) for c in "xyz"[:dim]], axis=-1)


# -- the file ------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_page_is_one_offline_file_with_plotly_inside(pages, dim):
    page = pages[dim][1].read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    assert plotly_js() in page and "plotly.js v" in page[:4000]
    assert not re.search(r"<script[^>]*\bsrc\s*=", page)  # every script inline
    assert not re.search(r"<link[^>]*stylesheet", page)
    assert "window.coopgvfReady = true" in page and "Plotly.newPlot" in page
    assert 'getContext("2d")' not in page.replace(plotly_js(), "")  # the canvas viewer is gone


@pytest.mark.parametrize("dim", [2, 3])
def test_figure_holds_the_run(pages, dim):
    result, file = pages[dim]
    data = read_view_data(file.read_text(encoding="utf-8"))
    fig, n_t, n = data["figure"], len(result.t), result.n_agents
    assert data["dim"] == dim and data["n_agents"] == n and "agents" not in data["note"]
    assert data["agents_drawn"] == list(range(1, n + 1))
    frames = data["frame_samples"]
    assert frames == sample_indices(n_t, vf.MAX_FRAMES).tolist()
    assert [f["name"] for f in fig["frames"]] == [str(k) for k in frames]
    kind = "scatter3d" if dim == 3 else "scatter"
    for i in range(n):
        group = f"agent {i + 1}"
        (hover_i,) = _traces(fig, group, "markers", "scene")
        (hover_p,) = _traces(fig, group, "markers", "scene2")
        (wing,) = [j for j in _traces(fig, group, "lines", "scene") if "fill" in fig["data"][j]
                   or fig["data"][j]["line"].get("width") == 3]
        assert fig["data"][hover_i]["type"] == kind
        for frame, k in zip(fig["frames"], frames, strict=True):
            by_trace = dict(zip(frame["traces"], frame["data"], strict=True))
            np.testing.assert_allclose(_xyz(by_trace[hover_i], dim)[0], result.position[k, i],
                                       atol=1e-3)
            np.testing.assert_allclose(_xyz(by_trace[hover_p], dim)[0],
                                       result.position_moving[k, i], atol=1e-3)
            t_k, e_k, _, th_k = by_trace[hover_i]["customdata"][0]
            assert t_k == pytest.approx(result.t[k], abs=1e-6)
            assert e_k == pytest.approx(result.path_error[k, i], abs=1e-6)
            assert th_k == pytest.approx(result.theta[k, i], abs=1e-6)
            outline = _xyz(by_trace[wing], dim)
            assert len(outline) == 5 and np.allclose(outline[0], outline[-1])
            assert np.linalg.norm(outline.mean(axis=0) - result.position[k, i]) < np.ptp(
                outline, axis=0).max()  # the wing is drawn at the agent
            assert [s["x0"] for s in frame["layout"]["shapes"]] == [
                pytest.approx(result.t[k], abs=1e-6)] * 3  # the cursors at the frame's time
        # the path error over time
        (series,) = [j for j in _traces(fig, group, "lines", "series")
                     if fig["data"][j]["yaxis"] == "y3"]
        some = sample_indices(n_t, vf.MAX_SERIES)
        np.testing.assert_allclose(fig["data"][series]["x"], result.t[some], atol=1e-6)
        np.testing.assert_allclose(fig["data"][series]["y"], result.path_error[some, i],
                                   rtol=5e-4, atol=1e-12)  # 4 significant digits
        assert "agent" in fig["data"][hover_i]["hovertemplate"]
    # the path in {I} at the last frame, carried back into {P} by the transformation
    (path_p,) = _traces(fig, "path", "lines", "scene2")
    (path_i,) = _traces(fig, "path", "lines", "scene")
    last = dict(zip(fig["frames"][-1]["traces"], fig["frames"][-1]["data"], strict=True))
    back = result.transform.forward(_xyz(last[path_i], dim), result.target_state[frames[-1]],
                                    float(result.t[frames[-1]]))
    np.testing.assert_allclose(back, _xyz(fig["data"][path_p], dim), atol=2e-3)
    # axis titles with units, one slider step per frame, play and pause
    layout = fig["layout"]
    titles = ([layout[s][f"{c}axis"]["title"]["text"] for s in ("scene", "scene2") for c in "xyz"]
              if dim == 3 else [layout[a]["title"]["text"] for a in ("xaxis", "yaxis")])
    assert all(t.endswith("(m)") for t in titles), titles
    assert layout["yaxis4"]["title"]["text"] == f"coordination error ({result.theta_unit})"
    assert len(layout["sliders"][0]["steps"]) == len(frames)
    assert [b["label"] for b in layout["updatemenus"][0]["buttons"]] == ["▶ play", "❚❚ pause"]
    assert fig["config"]["toImageButtonOptions"]["format"] == "png"


@pytest.mark.slow
def test_long_runs_and_swarms_are_decimated_and_say_so(pages, tmp_path):
    result = _stretched(pages[2][0], 5001)
    data = read_view_data(write_view(result, out=tmp_path / "long.html").read_text("utf-8"))
    assert len(data["figure"]["frames"]) == vf.MAX_FRAMES
    assert "150 of 5001 samples as frames, 600 in the plots over time" in data["note"]
    assert max(len(tr["x"]) for tr in data["figure"]["data"]
               if tr.get("yaxis") == "y3") == vf.MAX_SERIES
    swarm = _swarm(_stretched(pages[2][0], 4001), 3000)
    file = write_view(swarm, out=tmp_path / "swarm.html")
    page = file.read_text("utf-8")
    data = read_view_data(page)
    fig = data["figure"]
    assert len(data["agents_drawn"]) == vf.MAX_DRAWN
    assert data["agents_drawn"] == (sample_indices(3000, vf.MAX_DRAWN) + 1).tolist()
    assert "24 of 3000 agents drawn (evenly chosen), 400 more as dots" in data["note"]
    assert "12 of 3000 edges named (the worst)" in data["note"]
    assert data["note"] in page  # said on the page, above the figure
    named = [tr["name"] for tr in fig["data"] if tr.get("name", "").startswith("edge ")]
    assert named == [f"edge {i}-{i % 3000 + 1}" for i in range(2989, 3001)]  # the worst 12
    (cloud,) = _traces(fig, "400 other agents", "markers", "scene")
    assert len(fig["data"][cloud]["x"]) == vf.MAX_CLOUD
    (envelope,) = [tr for tr in fig["data"] if tr.get("name") == "max of all 3000"]
    np.testing.assert_allclose(envelope["y"][-1], np.nanmax(swarm.path_error[-1]), rtol=5e-4)
    assert len(page) - len(plotly_js()) < 5_000_000, len(page)  # bounded, whatever the size


def test_text_is_escaped(pages, tmp_path):
    result = dataclasses.replace(pages[2][0], name="</script><b>x & y</b>",
                                 status="failed", message="it <broke>")
    page = write_view(result, out=tmp_path / "v.html").read_text(encoding="utf-8")
    assert "</script><b>" not in page.replace(plotly_js(), "")
    data = read_view_data(page)
    assert data["name"] == "</script><b>x & y</b>" and data["message"] == "it <broke>"
    assert "<title>coopgvf view: &lt;/script&gt;" in page
    assert "failed: it <broke>" in data["figure"]["layout"]["title"]["text"]


def test_write_view_refuses_a_file_as_path(pages, tmp_path):
    with pytest.raises(AnimationError, match="out="):
        write_view(pages[2][0], str(tmp_path / "v.html"))


def test_non_finite_values_become_null(pages, tmp_path):
    result = pages[2][0]
    position = result.position.copy()
    position[-1, 0] = np.nan
    page = write_view(dataclasses.replace(result, position=position), out=tmp_path / "v.html")
    fig = read_view_data(page.read_text(encoding="utf-8"))["figure"]
    (hover,) = _traces(fig, "agent 1", "markers", "scene")
    last = dict(zip(fig["frames"][-1]["traces"], fig["frames"][-1]["data"], strict=True))
    assert last[hover]["x"] == [None] and last[hover]["y"] == [None]


# -- the command ---------------------------------------------------------------------------------
def test_cli_view_default_output(dir2d, capsys):
    assert coopgvf_main(["view", str(dir2d)]) == 0
    out = dir2d / "view.html"
    assert f"view written to {out}" in capsys.readouterr().out
    assert read_view_data(out.read_text(encoding="utf-8"))["n_agents"] == 2


def test_cli_view_out_and_errors(dir3d, tmp_path, capsys):
    args = argparse.Namespace(directory=str(dir3d), out=str(tmp_path / "a" / "b.html"),
                              debug=False)
    assert view_command.run(args) == 0
    assert (tmp_path / "a" / "b.html").is_file()
    with pytest.raises(CoopGVFError, match=r"no results\.nc"):
        view_command.run(argparse.Namespace(directory=str(tmp_path), out=None, debug=False))
    assert coopgvf_main(["view", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("coopgvf: error:")


def test_cli_view_without_plotly_names_the_extra(dir2d, tmp_path, monkeypatch, capsys):
    for name in list(sys.modules):
        if name.split(".")[0] == "plotly":
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "plotly", None)  # import raises ModuleNotFoundError
    plotly_js.cache_clear()
    try:
        assert coopgvf_main(["view", str(dir2d), "--out", str(tmp_path / "v.html")]) == 2
    finally:
        plotly_js.cache_clear()
    assert capsys.readouterr().err.strip().splitlines() == [
        "coopgvf: this needs plotly, which is not installed: pip install 'coopgvf[view]'"]
    assert not (tmp_path / "v.html").exists()


def test_page_files_are_package_data():
    from importlib import resources

    from coopgvf.outputs.view import page_file

    folder = resources.files("coopgvf.outputs") / "view_page"
    names = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))
    assert names == ["boot.js", "index.html", "view.css"]
    page = page_file("index.html")
    assert sorted(set(re.findall(r"@([A-Z_]+)@", page))) == [
        "DATA", "DATA_ID", "NOTE", "PLOTLY", "SCRIPT", "STYLE", "TITLE"]
    assert not re.search(r"@[A-Z_]+@", page_file("boot.js") + page_file("view.css"))


# -- a real browser ----------------------------------------------------------------------------
def _non_background(png: bytes) -> tuple[np.ndarray, int]:
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    return image, int(np.count_nonzero(np.any(image < 235, axis=-1)))


def _has_color(image: np.ndarray, hex_color: str, tol: int = 40) -> bool:
    want = np.array([int(hex_color[j : j + 2], 16) for j in (1, 3, 5)])
    return bool(np.any(np.abs(image - want).sum(axis=-1) < tol))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.browser
@pytest.mark.slow
def test_page_in_headless_chromium(pages, dim):
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium) for the browser test")
    from playwright.sync_api import sync_playwright

    result, file = pages[dim]
    data = read_view_data(file.read_text(encoding="utf-8"))
    fig = data["figure"]
    errors: list[str] = []
    requests: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1300, "height": 1000})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(file.resolve().as_uri())
            page.wait_for_function("window.coopgvfReady === true", timeout=60000)
            assert page.evaluate("document.body.dataset.agentsDrawn") == str(result.n_agents)
            assert page.evaluate("document.getElementById('view').data.length") == len(
                fig["data"])
            view = page.locator("#view")
            image, busy = _non_background(view.screenshot())
            assert busy > 20000, busy  # scenes, plots, slider
            for i in range(result.n_agents):
                assert _has_color(image, fig["data"][_traces(fig, f"agent {i + 1}", "markers",
                                                             "scene2")[0]]["marker"]["color"])
            # play: the slider moves on; pause: it stops
            slider = "document.getElementById('view')._fullLayout.sliders[0].active"
            page.get_by_text("▶ play").click()
            page.wait_for_function(f"{slider} >= 3", timeout=30000)
            page.get_by_text("❚❚ pause").click()
            page.wait_for_timeout(500)
            stopped = page.evaluate(slider)
            page.wait_for_timeout(800)
            assert page.evaluate(slider) == stopped > 0
            after, busy_after = _non_background(view.screenshot())
            assert busy_after > 20000 and np.any(after != image)  # the scene moved
            # plotly's PNG export
            png = page.evaluate("""() => Plotly.toImage(document.getElementById('view'),
                {format: 'png', width: 900, height: 700})""")
            assert png.startswith("data:image/png;base64,")
            shot, busy_png = _non_background(base64.b64decode(png.split(",", 1)[1]))
            assert shot.shape[:2] == (700, 900) and busy_png > 10000
            if dim == 2:  # keys and legend once: 3-D frames are slow in WebGL without a GPU
                # hover on agent 1 in {P}: its number, the time, its position and errors
                xy = page.evaluate("""() => { const gd = document.getElementById('view');
                    const i = gd.data.findIndex(t => t.name === 'agent 1'
                        && t.mode === 'markers' && t.xaxis === 'x2');
                    const xa = gd._fullLayout.xaxis2, ya = gd._fullLayout.yaxis2;
                    return [xa._offset + xa.l2p(gd.data[i].x[0]),
                            ya._offset + ya.l2p(gd.data[i].y[0])]; }""")
                box = view.bounding_box()
                page.mouse.move(box["x"] + xy[0], box["y"] + xy[1])
                page.wait_for_function("""document.querySelectorAll(
                    '.hoverlayer .hovertext').length > 0""", timeout=5000)
                label = page.evaluate("""() => Array.from(document.querySelectorAll(
                    '.hoverlayer .hovertext')).map(e => e.textContent).join(' ')""")
                for part in ("agent 1", "t = ", "x = ", "y = ", "path error = ",
                             "coordination error = ", "theta = "):
                    assert part in label, label
                page.mouse.move(box["x"] + 5, box["y"] + 5)
                # the space bar plays too
                page.keyboard.press("Space")
                page.wait_for_function(f"{slider} > {stopped}", timeout=30000)
                page.keyboard.press("Space")
                page.wait_for_timeout(500)
                paused = page.evaluate(slider)
                page.wait_for_timeout(800)
                assert page.evaluate(slider) == paused  # paused again
                # a legend click hides an agent's traces (its whole group)
                group = """document.getElementById('view').data
                    .filter(t => t.legendgroup === 'agent 1').map(t => t.visible)"""
                assert set(page.evaluate(group)) == {None}
                page.locator(".legend .traces").filter(has_text="agent 1").first.click()
                page.wait_for_function(f"{group}.every(v => v === 'legendonly')", timeout=5000)
        finally:
            browser.close()
    assert errors == []
    assert {u.split(":", 1)[0] for u in requests} <= {"file", "data", "blob"}, requests
