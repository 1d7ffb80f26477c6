"""A command whose optional package is missing says in one line which extra installs it."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from coopgvf.base.extras import EXTRAS, missing_extra
from coopgvf.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _missing(monkeypatch, *modules: str) -> None:
    """Make ``import <module>`` fail as it does when the package is not installed."""
    for name in list(sys.modules):
        if name.split(".")[0] in modules:
            monkeypatch.delitem(sys.modules, name)
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)  # import raises ModuleNotFoundError


def test_every_extra_package_is_in_pyproject_and_the_base_has_none():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    base = " ".join(project["dependencies"]).lower()
    for module, extra in EXTRAS.items():
        package = {"distributed": "dask[distributed]"}.get(module, module.replace("_", "-"))
        assert any(p.lower().startswith(package) for p in extras[extra]), (module, extra)
        assert package not in base, package
    assert set(extras) >= set(EXTRAS.values()) | {"test"}
    everything = ",".join(sorted(set(EXTRAS.values())))
    assert f"coopgvf[{everything}]" in extras["test"]


@pytest.mark.slow  # a subprocess: in this process other tests may have imported jsbsim
def test_a_missing_extra_is_one_line_naming_it(tmp_path):
    script = ("import sys; sys.modules['jsbsim'] = None; from coopgvf.cli import main; "
              f"sys.exit(main(['run', 'escort-c172', '--set', 't_end=1', '--out', "
              f"{str(tmp_path / 'e')!r}, '--quiet', '--no-figures']))")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        "coopgvf: this needs jsbsim, which is not installed: pip install 'coopgvf[flight]'"]


@pytest.mark.slow
def test_export_without_rosbags(monkeypatch, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "paper-2d", "--set", "t_end=1", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    _missing(monkeypatch, "rosbags")
    assert main(["export", str(out), "--format", "mcap"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["coopgvf: this needs rosbags, which is not installed: "
                   "pip install 'coopgvf[export]'"]


def test_other_import_errors_are_not_dressed_up():
    assert missing_extra(ModuleNotFoundError("No module named 'numpy'", name="numpy")) is None
    assert missing_extra(ImportError("cannot import name 'x'")) is None


@pytest.mark.slow
def test_animate_mp4_without_the_video_extra_is_its_one_line(tmp_path):
    """Checked before any figure is made: the line alone, no matplotlib warning of an
    animation deleted unused (the warning filter would also make one an error here)."""
    out = tmp_path / "r"
    assert main(["run", "paper-2d", "--set", "t_end=1", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    script = ("import sys; sys.modules['imageio_ffmpeg'] = None; from coopgvf.cli import main; "
              f"sys.exit(main(['animate', {str(out)!r}, '--format', 'mp4', '--out', "
              f"{str(tmp_path / 'a.mp4')!r}]))")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        "coopgvf: this needs imageio_ffmpeg, which is not installed: "
        "pip install 'coopgvf[video]'"], proc.stderr
    assert not (tmp_path / "a.mp4").exists()
