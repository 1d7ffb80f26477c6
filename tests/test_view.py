"""The interactive HTML view: self-contained, its data, the command, and a real browser."""

from __future__ import annotations

import argparse
import dataclasses
import io
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from coopgvf.cli import main as coopgvf_main
from coopgvf.cli import view as view_command
from coopgvf.errors import CoopGVFError
from coopgvf.outputs.animation import AnimationError
from coopgvf.outputs.view import MAX_SAMPLES, read_view_data, sample_indices, write_view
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
    """``result`` resampled onto ``n`` samples (nearest sample), for the downsampling."""
    pick = np.round(np.linspace(0, len(result.t) - 1, n)).astype(int)
    arrays = ("position", "position_moving", "theta", "target_state", "path_error",
              "coordination_error", "field_norm")
    return dataclasses.replace(
        result, t=np.linspace(result.t[0], result.t[-1], n),
        **{name: getattr(result, name)[pick] for name in arrays},
    )


# -- the file ------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_page_is_self_contained(pages, dim):
    page = pages[dim][1].read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    assert "http://" not in page and "https://" not in page
    assert "//" not in "".join(re.findall(r"""(?:src|href)\s*=\s*["']?([^"' >]*)""", page))
    assert not re.search(r"<script[^>]*\bsrc\s*=", page)  # every script inline
    assert not re.search(r"<link[^>]*stylesheet", page)
    assert not re.search(r"@import|url\(", page)
    assert "window.coopgvfReady = true" in page
    assert "dataset.agentsDrawn" in page
    assert "WebGL" not in page and 'getContext("2d")' in page


@pytest.mark.parametrize("dim", [2, 3])
def test_embedded_data_matches_the_result(pages, dim):
    result, file = pages[dim]
    data = read_view_data(file.read_text(encoding="utf-8"))
    n_t, n = len(result.t), result.n_agents
    assert data["dim"] == dim and data["n_agents"] == n
    assert data["n_samples"] == len(data["t"]) == n_t  # short run: every sample
    np.testing.assert_allclose(data["t"], result.t, atol=1e-6)
    assert data["edges"] == [list(e) for e in result.edges]
    assert len(data["colors"]) == n
    for key, ref in (("agents_inertial", result.position),
                     ("agents_moving", result.position_moving)):
        got = np.asarray(data[key], dtype=float).reshape(n_t, n, 3)
        np.testing.assert_allclose(got[..., :dim], ref, atol=1e-3)
        if dim == 2:
            assert np.all(got[..., 2] == 0)  # a 2-D run lies in the plane z = 0
    target = np.asarray(data["target"], dtype=float).reshape(n_t, 3)
    np.testing.assert_allclose(target[:, :dim], result.target_position, atol=1e-3)
    # the path in {P}: points of f(theta); in {I}: the same points carried by the target
    path_p = np.asarray(data["path_moving"], dtype=float).reshape(-1, 3)[:, :dim]
    keys = data["path_inertial"]["samples"]
    path_i = np.asarray(data["path_inertial"]["points"], dtype=float)
    path_i = path_i.reshape(len(keys), -1, 3)[..., :dim]
    k = keys[-1]
    back = result.transform.forward(path_i[-1], result.target_state[k], float(result.t[k]))
    np.testing.assert_allclose(back, path_p, atol=2e-3)
    assert keys[0] == 0 and keys[-1] == n_t - 1


def test_long_runs_are_downsampled(pages):
    result = _stretched(pages[2][0], 5001)
    data_page = write_view(result, out=pages[2][1].parent / "long.html")
    data = read_view_data(data_page.read_text(encoding="utf-8"))
    assert data["n_samples"] == len(data["t"]) == MAX_SAMPLES
    assert data["t"][0] == pytest.approx(result.t[0]) and data["t"][-1] == pytest.approx(
        result.t[-1])
    assert len(data["agents_inertial"]) == MAX_SAMPLES * result.n_agents * 3
    assert len(data["path_inertial"]["samples"]) <= 150
    assert sample_indices(10, 2000).tolist() == list(range(10))


def test_text_is_escaped(pages, tmp_path):
    result = dataclasses.replace(pages[2][0], name="</script><b>x & y</b>",
                                 status="failed", message="it <broke>")
    page = write_view(result, out=tmp_path / "v.html").read_text(encoding="utf-8")
    assert "</script><b>" not in page
    data = read_view_data(page)
    assert data["name"] == "</script><b>x & y</b>" and data["message"] == "it <broke>"
    assert "<title>coopgvf view: &lt;/script&gt;" in page


def test_write_view_refuses_a_file_as_path(pages, tmp_path):
    with pytest.raises(AnimationError, match="out="):
        write_view(pages[2][0], str(tmp_path / "v.html"))


def test_non_finite_values_become_null(pages, tmp_path):
    result = pages[2][0]
    position = result.position.copy()
    position[-1, 0] = np.nan
    page = write_view(dataclasses.replace(result, position=position), out=tmp_path / "v.html")
    data = read_view_data(page.read_text(encoding="utf-8"))
    assert data["agents_inertial"][-6:-3] == [None, None, 0.0]  # z = 0 in 2-D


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


# -- a real browser ----------------------------------------------------------------------------
def _non_background(png: bytes) -> tuple[np.ndarray, int]:
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    return image, int(np.count_nonzero(np.any(image < 235, axis=-1)))


def _has_color(image: np.ndarray, hex_color: str, tol: int = 40) -> bool:
    want = np.array([int(hex_color[j : j + 2], 16) for j in (1, 3, 5)])
    return bool(np.any(np.abs(image - want).sum(axis=-1) < tol))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.browser
def test_page_in_headless_chromium(pages, dim):
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium) for the browser test")
    from playwright.sync_api import sync_playwright

    result, file = pages[dim]
    data = read_view_data(file.read_text(encoding="utf-8"))
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 700})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(file.resolve().as_uri())
            page.wait_for_function("window.coopgvfReady === true", timeout=15000)
            assert page.evaluate("document.body.dataset.agentsDrawn") == str(result.n_agents)
            canvas = page.locator("#view")
            image, busy = _non_background(canvas.screenshot())
            assert busy > 2000, busy  # axes, path, agents
            for color in data["colors"]:
                assert _has_color(image, color), color  # every agent's dot is there
            # the {I} frame at the last sample, then orbit, zoom and play
            page.select_option("#frame", "I")
            page.evaluate("""() => { const s = document.getElementById('time');
                s.value = s.max; s.dispatchEvent(new Event('input')); }""")
            page.wait_for_timeout(100)
            after, busy_i = _non_background(canvas.screenshot())
            assert busy_i > 2000 and np.any(after != image)
            assert page.locator("#clock").inner_text().startswith(
                f"t = {result.t[-1]:.2f}")
            box = canvas.bounding_box()
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            page.mouse.move(cx + 80, cy + 40, steps=4)
            page.mouse.up()
            page.mouse.wheel(0, -200)
            page.check("#follow")
            page.click("#play")
            page.wait_for_timeout(400)
            assert page.locator("#play").inner_text().strip().endswith("pause")
            page.keyboard.press("Space")
            page.wait_for_timeout(50)
            _, busy_end = _non_background(canvas.screenshot())
            assert busy_end > 1000
        finally:
            browser.close()
    assert errors == []


def test_page_is_the_one_the_string_constants_gave(tmp_path):
    """The page (HTML, CSS, JS) moved from string constants in view.py into package data files
    (coopgvf/outputs/view_page/) unchanged: this digest is that of the page the constants wrote for
    this run before the move. A deliberate change of the page updates it."""
    import hashlib

    from coopgvf import CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle, simulate

    system = CooperativeSystem(
        GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
        positions=[[2, 1], [1, -2]], thetas=[0, 0],
        formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
    result = simulate(system, 1.0, output_interval=0.05)
    page = write_view(result, out=tmp_path / "view.html").read_bytes()
    assert len(page) == 88814
    assert hashlib.sha256(page).hexdigest() == (
        "43deaaccda4133226f50e7262178c9d13efd3fe581afc770e027c797aabf6ef6")


def test_page_files_are_package_data():
    from importlib import resources

    from coopgvf.outputs.view import page_file

    folder = resources.files("coopgvf.outputs") / "view_page"
    names = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))
    assert names == ["index.html", "view.css", "view.js"]
    page = page_file("index.html")
    assert sorted(set(re.findall(r"@([A-Z_]+)@", page))) == [
        "DATA", "DATA_ID", "SCRIPT", "STYLE", "TITLE"]
    assert not re.search(r"@[A-Z_]+@", page_file("view.js") + page_file("view.css"))
    assert page_file("view.js").lstrip().startswith("(function () {")
    assert page_file("view.css").startswith("html, body {")
