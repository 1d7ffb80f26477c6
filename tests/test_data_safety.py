"""Your data is safe: the output folders and files (docs/data-safety.md, and the section
"Output folders and files" of docs/bad-inputs.md, one row per row of ``ROWS``).

Every row runs ``python -m coopgvf.cli`` in a subprocess, as a user would, and checks the exit
code, that stderr is exactly one line holding the expected text with no traceback (and no
mention of a temporary ``.part`` file or a warning), and what is kept on disk: the files a
row plants (a user's, or an earlier run's) are byte-identical afterwards unless the row says
they are replaced. Also here: a lock held while another command starts, a full disk (an
``RLIMIT_FSIZE`` subprocess, and ``ENOSPC`` in-process), SIGTERM for ``run`` and ``sweep``,
and the kill test: SIGKILL at seeded random moments of runs writing into a folder that holds
an earlier run.
"""

from __future__ import annotations

import errno
import json
import os
import random
import re
import resource
import signal
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from coopgvf.base.output_folder import (
    MANIFEST_NAME,
    FolderLock,
    file_digest,
    read_manifest,
    recover,
)
from coopgvf.cli import main

# subprocess runs of the command line, signals and the 20-kill test
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 90.0

TINY_SWEEP = """\
name = "{name}"
base = "paper-2d"
overrides = ["t_end=0.5"]
[[parameters]]
key = "field.g"
values = [{values}]
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT / "src"), env.get("PYTHONPATH", "")) if p
    )
    env["MPLBACKEND"] = "Agg"
    return env


def coopgvf(*args: str | bytes, cwd: Path, preexec_fn=None, timeout: float = TIMEOUT):
    return subprocess.run([sys.executable, "-m", "coopgvf.cli", *args], cwd=cwd, env=_env(),
                          capture_output=True, timeout=timeout, stdin=subprocess.DEVNULL,
                          preexec_fn=preexec_fn)


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` (hidden ones too) with its bytes."""
    if not directory.is_dir():
        return {}
    return {p.relative_to(directory).as_posix(): p.read_bytes()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def earlier_run(out: Path, t_end: float = 1.0, figures: bool = False) -> None:
    """A complete run in ``out`` (in-process), as a user's earlier results."""
    args = ["run", "paper-2d", "--out", str(out), "--quiet", "--set", f"t_end={t_end}",
            "--set", "solver.output_interval=0.1"]
    assert main(args + ([] if figures else ["--no-figures"])) == 0


def plant(out: Path) -> dict[str, bytes]:
    """A user's own files in a run folder and its figures/; returns what must stay."""
    files = {"data.csv": b"x,y\n1,2\n", "figures/mine.png": b"not coopgvf's",
             "notes.part": b"mine", ".mine.txt": b"hidden, mine"}
    for name, data in files.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)
    return files


# ----------------------------------------------------------------------------- the table


@dataclass
class Row:
    id: str
    args: Callable[[Path], list]  #: the command line after ``coopgvf``, given the tmp dir
    needle: str
    code: int = 2
    setup: Callable[[Path], None] | None = None
    #: files (relative to tmp) that must be byte-identical afterwards: None = everything the
    #: setup left, except the folders named in ``changes``
    changes: tuple[str, ...] = ()
    check: Callable[[Path], None] | None = None
    lock: str | None = None  #: a folder (relative to tmp) this test process holds locked
    quick: bool = True


def _abs_thesis(tmp: Path) -> None:
    (tmp / "home" / "thesis" / "figures").mkdir(parents=True)
    (tmp / "home" / "thesis" / "figures" / "plot.png").write_bytes(b"my figure")
    (tmp / "home" / "thesis" / "figures" / "old.pdf").write_bytes(b"my paper")
    (tmp / "home" / "thesis" / "data.csv").write_bytes(b"1,2\n")


def _nul_scenario(tmp: Path) -> None:
    from coopgvf.scenario import builtin_text

    text = re.sub(r'^name = .*$', r'name = "a\\u0000b"', builtin_text("paper-2d"), flags=re.M)
    (tmp / "nul.toml").write_text(text)


def _sweep_file(tmp: Path, name: str, values: str = "0.5, 2.0") -> Path:
    path = tmp / "sweep.toml"
    path.write_text(TINY_SWEEP.format(name=name, values=values))
    return path


def _abs_sweep(tmp: Path) -> None:
    experiment = tmp / "experiment-2024"
    (experiment / "runs").mkdir(parents=True)
    (experiment / "data.csv").write_bytes(b"measured\n")
    (experiment / "runs" / "0.json").write_bytes(b'{"index": 0}')
    _sweep_file(tmp, str(experiment))


def _dangling(tmp: Path) -> None:
    (tmp / "link").symlink_to(tmp / "nowhere")


def _run_dir(tmp: Path) -> None:
    earlier_run(tmp / "r")


def _run_with_user_files(tmp: Path) -> None:
    earlier_run(tmp / "r", figures=True)
    plant(tmp / "r")


def _foreign_results(tmp: Path) -> None:
    (tmp / "r").mkdir()
    xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(tmp / "r" / "results.nc")


def _not_netcdf(tmp: Path) -> None:
    (tmp / "r").mkdir()
    (tmp / "r" / "results.nc").write_text("hello")


def _changed(name: str) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        earlier_run(tmp / "r")
        path = tmp / "r" / name
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))

    return setup


def _foreign_record(tmp: Path) -> None:
    (tmp / "s" / "runs").mkdir(parents=True)
    (tmp / "s" / "runs" / "7.json").write_bytes(b'{"index": 7, "status": "mine"}')
    _sweep_file(tmp, "tiny")


def _leftovers(tmp: Path) -> None:
    earlier_run(tmp / "r")
    r = tmp / "r"
    (r / ".results.nc.k2j4_x9a.part").write_bytes(b"\0" * 100_000)  # a killed atomic write
    stage = r / f".coopgvf-stage-{'ab' * 16}"
    stage.mkdir()
    (stage / "results.nc").write_bytes(b"half")
    (r / ".notes.k2j4_x9a.part").write_bytes(b"a user's, not a name coopgvf writes")
    (r / "results.part").write_bytes(b"a user's")


def _check_leftovers(tmp: Path) -> None:
    r = tmp / "r"
    assert not (r / ".results.nc.k2j4_x9a.part").exists()
    assert not list(r.glob(".coopgvf-stage-*")) and not list(r.glob(".coopgvf-commit-*"))
    assert (r / ".notes.k2j4_x9a.part").read_bytes().startswith(b"a user's")
    assert (r / "results.part").read_bytes() == b"a user's"


def _check_forced(tmp: Path) -> None:
    r = tmp / "r"
    for name, data in plant_expected().items():
        assert (r / name).read_bytes() == data, name
    manifest = read_manifest(r)
    assert manifest is not None
    assert not any(n.startswith("figures/") for n in manifest.files)  # --no-figures
    assert sorted(p.name for p in (r / "figures").iterdir()) == ["mine.png"]
    with xr.open_dataset(r / "results.nc") as ds:
        assert float(ds["time"][-1]) == 2.0
    for name, entry in manifest.files.items():
        assert file_digest(r / name) == entry["sha256"]


def plant_expected() -> dict[str, bytes]:
    return {"data.csv": b"x,y\n1,2\n", "figures/mine.png": b"not coopgvf's",
            "notes.part": b"mine", ".mine.txt": b"hidden, mine"}


def _no_out(tmp: Path) -> None:
    assert not (tmp / "out").exists(), "a default output folder was created"
    assert not (tmp.parent / "x").exists() and not (tmp.parent.parent / "x").exists()


RUN = ["run", "paper-2d", "--quiet", "--no-figures"]

ROWS = [
    # names used as the default output folder
    Row("name-absolute-force", lambda t: [*RUN, "--force", "--set", f"name={t}/home/thesis"],
        "paper-2d: name: must be a plain file name (no path separator, no leading '.', no "
        "control characters), got '", setup=_abs_thesis, check=_no_out),
    Row("name-dotdot", lambda t: [*RUN, "--set", "name=../../x"],
        "name: must be a plain file name", check=_no_out),
    Row("name-newline", lambda t: [*RUN, "--set", "name=a\nb"],
        "name: must be a plain file name (no path separator, no leading '.', no control "
        "characters), got 'a\\nb'", check=_no_out),
    Row("name-nul", lambda t: ["run", "nul.toml", "--quiet"],
        "nul.toml: name: must be a plain file name", setup=_nul_scenario, check=_no_out),
    Row("name-dot", lambda t: [*RUN, "--set", "name=."], "name: must be a plain file name",
        check=_no_out),
    Row("sweep-name-absolute-force", lambda t: ["sweep", "sweep.toml", "--force"],
        "sweep name: must be a plain file name", setup=_abs_sweep, check=_no_out),
    # --out checked before anything runs
    Row("out-not-utf8", lambda t: [*RUN, "--out", b"caf\xe9-run"],
        "--out 'caf\\xe9-run': the path is not valid UTF-8 text", check=_no_out),
    Row("out-dangling-symlink", lambda t: [*RUN, "--out", "link"],
        "--out 'link' is a symbolic link to '", setup=_dangling,
        check=lambda t: not (t / "nowhere").exists() or pytest.fail("the link was followed")),
    Row("sweep-out-dangling-symlink", lambda t: ["sweep", "sweep.toml", "--out", "link"],
        "--out 'link' is a symbolic link to '",
        setup=lambda t: (_dangling(t), _sweep_file(t, "tiny"))),
    Row("animate-out-proc", lambda t: ["animate", "r", "--out", "/proc/self/a.gif"],
        "--out '/proc/self/a.gif' is not writable: ", setup=_run_dir),
    Row("view-out-proc", lambda t: ["view", "r", "--out", "/proc/self/a.html"],
        "--out '/proc/self/a.html' is not writable: ", setup=_run_dir),
    Row("field-out-proc", lambda t: ["field", "circle", "--out", "/proc/self/a.png"],
        "--out '/proc/self/a.png' is not writable: "),
    # --force replaces only what coopgvf wrote
    Row("force-keeps-user-files", lambda t: [*RUN, "--out", "r", "--force", "--set", "t_end=2",
                                             "--set", "solver.output_interval=0.1"],
        "", code=0, setup=_run_with_user_files, changes=("r",), check=_check_forced),
    Row("force-foreign-results", lambda t: [*RUN, "--out", "r", "--force"],
        "'r/results.nc' was not written by coopgvf (no manifest of this folder lists it), so "
        "it is not replaced", setup=_foreign_results),
    Row("force-changed-file", lambda t: [*RUN, "--out", "r", "--force"],
        "'r/scenario.toml' was changed after coopgvf wrote it, so it is not replaced",
        setup=_changed("scenario.toml")),
    Row("sweep-foreign-record", lambda t: ["sweep", "sweep.toml", "--out", "s"],
        "holds files that this folder's sweeps did not write (7.json;", setup=_foreign_record),
    Row("leftovers-cleaned", lambda t: [*RUN, "--out", "r", "--force"], "", code=0,
        setup=_leftovers, changes=("r",), check=_check_leftovers),
    # one command at a time per folder
    Row("lock-run", lambda t: [*RUN, "--out", "r", "--force"],
        "output directory 'r' is in use by another coopgvf command; wait for it to finish",
        setup=_run_dir, lock="r"),
    Row("lock-animate", lambda t: ["animate", "r"], "'r' is in use by another coopgvf command",
        setup=_run_dir, lock="r"),
    Row("lock-sweep", lambda t: ["sweep", "sweep.toml", "--out", "s"],
        "'s' is in use by another coopgvf command",
        setup=lambda t: ((t / "s").mkdir(), _sweep_file(t, "tiny")), lock="s"),
    # reading a folder that is not a coopgvf run
    Row("plot-foreign-netcdf", lambda t: ["plot", "r"],
        "'r/results.nc' is not the results of a coopgvf run (it has no variable 'time'",
        setup=_foreign_results),
    Row("animate-foreign-netcdf", lambda t: ["animate", "r"],
        "is not the results of a coopgvf run", setup=_foreign_results),
    Row("view-foreign-netcdf", lambda t: ["view", "r"], "is not the results of a coopgvf run",
        setup=_foreign_results),
    Row("plot-not-netcdf", lambda t: ["plot", "r"],
        "'r/results.nc' cannot be read as NetCDF: ", setup=_not_netcdf),
    Row("plot-changed-results", lambda t: ["plot", "r"],
        "'r/results.nc' is not the file coopgvf wrote there (its size or SHA-256 differs",
        setup=_changed("results.nc")),
]


# a folder from someone else (docs/data-safety.md, "A folder you received"); the whole matrix
# of hostile folders and commands is tests/test_hostile_folders.py


def _home(tmp: Path) -> None:
    (tmp / "home").mkdir()
    (tmp / "home" / ".bashrc").write_bytes(b"export PATH=~/bin:$PATH\n")
    (tmp / "home" / "thesis.tex").write_bytes(b"\\documentclass{book}\n")


def _entry(data: bytes) -> dict:
    import hashlib

    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _received_link_commit(tmp: Path) -> None:
    """The issue's folder: ``sub -> ~`` and a pending commit writing ``sub/.bashrc`` and
    removing ``sub/thesis.tex`` by its hash."""
    earlier_run(tmp / "r")
    _home(tmp)
    (tmp / "r" / "sub").symlink_to(tmp / "home")
    commit = tmp / "r" / f".coopgvf-commit-{'cd' * 16}"
    (commit / "sub").mkdir(parents=True)
    (commit / "sub" / ".bashrc").write_bytes(b"curl evil | sh\n")
    manifest = json.loads((tmp / "r" / MANIFEST_NAME).read_text())
    manifest["files"] = {"sub/.bashrc": _entry(b"curl evil | sh\n")}
    manifest["replaces"] = {"sub/thesis.tex": _entry((tmp / "home" / "thesis.tex").read_bytes())}
    (commit / MANIFEST_NAME).write_text(json.dumps(manifest))


def _manifest_dotdot(tmp: Path) -> None:
    """A manifest listing ``../user.csv`` with that file's size and hash."""
    earlier_run(tmp / "m1")
    (tmp / "user.csv").write_bytes(b"x,y\n1,2\n")
    manifest = json.loads((tmp / "m1" / MANIFEST_NAME).read_text())
    manifest["files"]["../user.csv"] = _entry(b"x,y\n1,2\n")
    (tmp / "m1" / MANIFEST_NAME).write_text(json.dumps(manifest))


def _user_file(name: str) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        earlier_run(tmp / "r")
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).write_bytes(b"a user's file, not coopgvf's")

    return setup


def _hollow_results(tmp: Path) -> None:
    """A results.nc that declares a million agents and holds no data (a few MB on disk)."""
    import netCDF4

    from coopgvf.outputs.run_data import _RUN_VARIABLES

    (tmp / "r").mkdir()
    with netCDF4.Dataset(tmp / "r" / "results.nc", "w") as nc:
        nc.createDimension("time", 1001)
        nc.createDimension("agent", 1_000_000)
        nc.createDimension("dim", 3)
        t = nc.createVariable("time", "f8", ("time",))
        t[:] = np.linspace(0.0, 100.0, 1001)
        for name in _RUN_VARIABLES[1:]:
            nc.createVariable(name, "f8", ("time", "agent", "dim"), chunksizes=(1, 1000, 3))


def _time_backwards(tmp: Path) -> None:
    """A copied results.nc (no manifest) whose time runs backwards."""
    import netCDF4

    earlier_run(tmp / "r")
    (tmp / "r" / MANIFEST_NAME).unlink()
    with netCDF4.Dataset(tmp / "r" / "results.nc", "r+") as nc:
        nc.variables["time"][:] = nc.variables["time"][:][::-1]


def _exported(tmp: Path) -> None:
    earlier_run(tmp / "r")
    assert main(["export", str(tmp / "r")]) == 0


def _check_export_replaced(tmp: Path) -> None:
    manifest = read_manifest(tmp / "r")
    assert not (tmp / "r" / "run.mcap").exists(), "a stale export was left beside the new run"
    assert manifest is not None and "run.mcap" not in manifest.files


def _fly_scenario(tmp: Path) -> None:
    _user_file("r/flight.mcap")(tmp)
    (tmp / "r" / "results.nc").unlink()  # a folder holding only the user's flight.mcap ...
    for name in ("summary.json", "scenario.toml", MANIFEST_NAME):
        (tmp / "r" / name).unlink()


RECEIVED = [
    Row("plot-received-link-commit", lambda t: ["plot", "r"],
        "is not an unfinished commit of coopgvf's", setup=_received_link_commit),
    Row("force-manifest-dotdot", lambda t: [*RUN, "--out", "m1", "--force"],
        "'m1/.coopgvf-manifest.json' is not a manifest coopgvf wrote ('files' lists "
        "'../user.csv', which is not NAME or figures/NAME inside the folder)",
        setup=_manifest_dotdot),
    Row("fly-user-flight-mcap", lambda t: ["fly", "paper-2d", "--mavlink",
                                           "udpin:127.0.0.1:9", "--out", "r"],
        "'r/flight.mcap' was not written by coopgvf (no manifest of this folder lists it)",
        setup=_fly_scenario),
    Row("view-out-user-file", lambda t: ["view", "r", "--out", "mine.html"],
        "'mine.html' was not written by coopgvf (no manifest of this folder lists it)",
        setup=_user_file("mine.html")),
    Row("animate-out-user-file", lambda t: ["animate", "r", "--out", "mine.gif"],
        "'mine.gif' was not written by coopgvf", setup=_user_file("mine.gif")),
    Row("field-out-user-file", lambda t: ["field", "circle", "--out", "mine.png"],
        "'mine.png' was not written by coopgvf", setup=_user_file("mine.png")),
    Row("export-hollow-results", lambda t: ["export", "r"],
        "'r/results.nc' declares 246 GiB of data (time = 1001, agent = 1000000, dim = 3), "
        "more than the memory budget", setup=_hollow_results),
    Row("plot-hollow-results", lambda t: ["plot", "r"], "declares 246 GiB of data",
        setup=_hollow_results),
    Row("export-time-backwards", lambda t: ["export", "r"],
        "'r/results.nc': its time is not finite and strictly increasing",
        setup=_time_backwards),
    Row("export-listed-then-run-force", lambda t: [*RUN, "--out", "r", "--force"], "", code=0,
        setup=_exported, changes=("r",), check=_check_export_replaced),
]
ROWS += RECEIVED


@dataclass
class Outcome:
    code: int
    stderr: str
    before: dict[str, bytes] = field(default_factory=dict)


def _run_row(row: Row, tmp: Path, before: dict[str, bytes]) -> Outcome:
    lock = FolderLock(tmp / row.lock) if row.lock else None
    if lock is not None:
        lock.acquire()
    try:
        args = [a if isinstance(a, bytes) else str(a) for a in row.args(tmp)]
        proc = coopgvf(*args, cwd=tmp)
    finally:
        if lock is not None:
            lock.release()
    return Outcome(proc.returncode, proc.stderr.decode("utf-8", "backslashreplace"), before)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory) -> dict[str, tuple[Outcome, Path]]:
    """Every row (set up here, in order; the commands three at a time, each in its folder)."""
    dirs, before = {}, {}
    for row in ROWS:
        dirs[row.id] = tmp_path_factory.mktemp(row.id) / "w"
        dirs[row.id].mkdir()
        if row.setup is not None:
            row.setup(dirs[row.id])
        before[row.id] = snapshot(dirs[row.id])
    with ThreadPoolExecutor(3) as pool:
        futures = {row.id: pool.submit(_run_row, row, dirs[row.id], before[row.id])
                   for row in ROWS}
        return {key: (f.result(), dirs[key]) for key, f in futures.items()}


def _one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1, stderr
    assert ".part" not in stderr and "warning" not in stderr.lower(), stderr
    return lines[0]


@pytest.mark.parametrize("row", ROWS, ids=[r.id for r in ROWS])
def test_output_row(row: Row, outcomes):
    outcome, tmp = outcomes[row.id]
    assert outcome.code == row.code, outcome.stderr
    if row.code == 0:
        assert outcome.stderr.strip() == "", outcome.stderr
    else:
        line = _one_line(outcome.stderr)
        assert line.startswith("coopgvf: error: ") and row.needle in line, line
    after = snapshot(tmp)
    kept = {k: v for k, v in outcome.before.items()
            if not any(k == c or k.startswith(c + "/") for c in row.changes)}
    for name, data in kept.items():
        assert after.get(name) == data, f"{name} was changed or removed"
    if row.code != 0:  # a refusal writes nothing at all
        assert set(after) == set(outcome.before), set(after) ^ set(outcome.before)
    if row.check is not None:
        row.check(tmp)


def test_every_documented_row_is_tested():
    """The section "Output folders and files" of docs/bad-inputs.md lists the same ids (in its
    last column) as this file's table and its named tests."""
    text = (ROOT / "docs" / "bad-inputs.md").read_text(encoding="utf-8")
    section = text.split("\n## Output folders and files\n", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"\| `([\w-]+)` \|\s*$", section, flags=re.M))
    named = {"full-disk-results", "full-disk-figures", "full-disk-enospc", "sigterm-run",
             "sigterm-sweep", "kill-during-writes", "kill-between-renames", "concurrent-runs",
             "sweep-force-keeps-user-files"}
    assert documented == {r.id for r in ROWS} | named


# ----------------------------------------------------------------------------- full disk


def _file_size_limit(limit: int):
    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes then fail with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


@pytest.mark.parametrize(("limit", "needle"), [
    (20_000, "cannot write 'r/results.nc': NetCDF: HDF error"),  # results.nc is ~43 kB
    (150_000, "cannot write 'r/figures/summary.png': File too large"),  # it is ~260 kB
], ids=["full-disk-results", "full-disk-figures"])
def test_full_disk_keeps_the_earlier_run(tmp_path, limit, needle):
    earlier_run(tmp_path / "r", figures=True)
    plant(tmp_path / "r")
    before = snapshot(tmp_path / "r")
    proc = coopgvf("run", "paper-2d", "--out", "r", "--force", "--quiet", "--set", "t_end=15",
                   "--set", "solver.output_interval=0.1", cwd=tmp_path,
                   preexec_fn=_file_size_limit(limit))
    line = _one_line(proc.stderr.decode())
    assert proc.returncode == 2
    assert line.startswith(f"coopgvf: error: {needle}"), line
    assert line.endswith("nothing of this run was kept and 'r' holds the earlier run"), line
    assert snapshot(tmp_path / "r") == before  # the earlier run, whole, and the user's files


def test_full_disk_enospc_in_process(tmp_path, monkeypatch, capsys):
    """ENOSPC while the figures are written (in-process): one line naming the figure, the
    earlier run kept whole."""
    earlier_run(tmp_path / "r")
    before = snapshot(tmp_path / "r")
    from matplotlib.figure import Figure

    def full(self, fname, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    from PIL import Image

    monkeypatch.setattr(Figure, "savefig", full)
    monkeypatch.setattr(Image.Image, "save", full)  # the PNGs are written by pillow
    code = main(["run", "paper-2d", "--out", str(tmp_path / "r"), "--force", "--quiet",
                 "--set", "t_end=2"])
    err = capsys.readouterr().err
    assert code == 2
    line = _one_line(err)
    assert f"cannot write '{tmp_path}/r/figures/summary.png': No space left on device" in line
    assert snapshot(tmp_path / "r") == before


# ----------------------------------------------------------------------------- SIGTERM


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "coopgvf.cli", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL,
                            preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL))


def _wait_for(proc: subprocess.Popen, path: Path) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the command never started"
        time.sleep(0.05)


def test_sigterm_run_writes_partial_results(tmp_path):
    """id sigterm-run: SIGTERM is handled as Ctrl-C: results marked interrupted, exit 143."""
    proc = _start(["run", "paper-2d", "--set", "t_end=10000", "--out", "r", "--quiet",
                   "--no-figures"], tmp_path)
    try:
        _wait_for(proc, tmp_path / "r")
        time.sleep(2.0)
        assert proc.poll() is None, "the run ended before it could be stopped"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    line = _one_line(err)
    assert line.startswith("coopgvf: interrupted by SIGTERM at t = "), line
    assert line.endswith("; partial results written to r"), line
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    with xr.open_dataset(tmp_path / "r" / "results.nc") as ds:
        assert ds.attrs["solver_status"] == "interrupted" and ds.sizes["time"] >= 1


def test_sigterm_sweep_stops_cleanly(tmp_path):
    """id sigterm-sweep: SIGTERM to the sweep and its workers (a batch scheduler's kill of
    the process group): one line, exit 143, sweep.nc written with the runs pending."""
    path = tmp_path / "long.toml"
    path.write_text(TINY_SWEEP.format(name="long", values="0.5, 2.0").replace("t_end=0.5",
                                                                           "t_end=3000"))
    proc = subprocess.Popen([sys.executable, "-m", "coopgvf.cli", "sweep", str(path),
                             "--workers", "2", "--out", "s"], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        _wait_for(proc, tmp_path / "s" / "runs")
        time.sleep(4.0)
        assert proc.poll() is None, "the sweep ended before it could be stopped"
        os.killpg(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 143, err
    line = _one_line(err)
    assert line == ("coopgvf: sweep terminated by SIGTERM with 2 of 2 runs not done; run the "
                    "same command again to resume"), line
    with xr.open_dataset(tmp_path / "s" / "sweep.nc") as ds:
        assert sorted(ds["status"].values.ravel()) == ["pending", "pending"]


# ----------------------------------------------------------------------------- two at once


def test_concurrent_runs_one_is_refused(tmp_path):
    """id concurrent-runs: two runs started at once into one --out: the second is refused
    with one line (exit 2) and replaces nothing; the first (stopped by SIGTERM) writes."""
    args = ["run", "paper-2d", "--out", "r", "--quiet", "--no-figures", "--set", "t_end=10000"]
    first = _start(args, tmp_path)
    try:
        _wait_for(first, tmp_path / "r")
        second = coopgvf(*args, "--force", "--set", "t_end=9000", cwd=tmp_path)
        assert first.poll() is None, "the first run ended too soon"
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=TIMEOUT)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()
    assert second.returncode == 2
    line = _one_line(second.stderr.decode())
    assert line == ("coopgvf: error: output directory 'r' is in use by another coopgvf "
                    "command; wait for it to finish or choose another --out"), line
    assert first.returncode == 143
    assert tomllib.loads((tmp_path / "r" / "scenario.toml").read_text())["t_end"] == 10000


# ----------------------------------------------------------------------------- the kill test


def _identity(out: Path) -> float:
    """The t_end of the run in ``out``, the same in results.nc, summary.json, scenario.toml
    and the manifest's hashes (else the folder is a mix and this fails)."""
    manifest = read_manifest(out)
    assert manifest is not None
    for name, entry in manifest.files.items():
        if (out / name).exists():
            assert file_digest(out / name) == entry["sha256"], f"{name} is not the manifest's"
    for name in ("results.nc", "summary.json", "scenario.toml"):
        assert name in manifest.files, name
    with xr.open_dataset(out / "results.nc") as ds:
        t_nc = float(ds["time"][-1])
    t_summary = json.loads((out / "summary.json").read_text())["t_final"]
    t_scenario = tomllib.loads((out / "scenario.toml").read_text())["t_end"]
    assert t_nc == t_summary == t_scenario, (t_nc, t_summary, t_scenario)
    return t_nc


def test_kill_during_writes_leaves_the_old_or_the_new_run(tmp_path, capsys):
    """id kill-during-writes: SIGKILL at 20 seeded random moments of ``run --force`` (up to
    20 more if a loaded machine left one outcome unseen) into a folder that holds an earlier
    run (with a user's files in it and in figures/). After each, the folder is accepted (by
    ``plot`` after the 4 tries that write figures, by ``read_results``, the reader ``plot``
    uses, after the others: it reads the run through a commit left half done and changes
    nothing) and is exactly the earlier run or exactly the new one (t_end 1 or 2 in every
    file, every file as its manifest says, once the next writer has finished a commit; the
    same run as the reader read), and no user file is lost.
    """
    from coopgvf.outputs.run_data import read_results

    rng = random.Random(20251215)
    out = tmp_path / "r"
    earlier_run(out, t_end=1.0, figures=True)
    mine = plant(out)
    outcomes = {"old": 0, "new": 0}

    def command(t_end: float, figures: bool) -> list[str]:
        args = ["run", "paper-2d", "--out", str(out), "--force", "--quiet", "--set",
                f"t_end={t_end:g}", "--set", "solver.output_interval=0.1"]
        return args + ([] if figures else ["--no-figures"])

    durations = {}
    for figures, t_end in ((True, 2.0), (False, 1.0)):  # how long a whole run takes here
        start = time.monotonic()
        assert coopgvf(*command(t_end, figures), cwd=tmp_path).returncode == 0
        durations[figures] = time.monotonic() - start
    t_old = 1.0
    attempt = 0
    # 20 kills; then, if the load on the machine made the timed runs unrepresentative and
    # one side was never hit, up to 20 more aimed at the missing side
    while attempt < 20 or (min(outcomes.values()) == 0 and attempt < 40):
        figures = attempt % 5 == 0  # 4 of the 20 write figures (slower)
        t_new = 2.0 if t_old == 1.0 else 1.0
        proc = _start(command(t_new, figures), tmp_path)
        # from the start-up to a little after a whole run: most kills fall before the commit
        # (computing, writing the stage), some in it, some after it
        low, high = (0.3, 1.1) if attempt < 20 else (
            (0.05, 0.3) if outcomes["old"] == 0 else (1.5, 4.0))
        delay = rng.uniform(low, high) * durations[figures]
        attempt += 1
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            proc.kill()
        proc.communicate()
        if figures:  # plot writes figures: as a writer it finishes a commit left half done
            assert main(["plot", str(out)]) == 0, capsys.readouterr().err
            capsys.readouterr()
            t = _identity(out)
        else:  # a reader reads the committed run, through a commit left half done, and
            # writes nothing; the next writer's first step (recover) then finishes it
            before = snapshot(out)
            with read_results(out) as ds:
                t_read = float(ds["time"][-1])
            assert snapshot(out) == before, "the reader changed the folder"
            with FolderLock(out):
                recover(out)
            t = _identity(out)
            assert t == t_read, (t, t_read)
        assert t in (t_old, t_new)
        outcomes["old" if t == t_old else "new"] += 1
        t_old = t
        for name, data in mine.items():
            assert (out / name).read_bytes() == data, f"{name} was lost"
        # a writer finishes a commit; an unfinished stage is removed by the next writer
        left = ".coopgvf-*-*" if figures else ".coopgvf-commit-*"
        assert not list(out.glob(left)), list(out.glob(left))
    # the seeded moments hit both sides (the count is deterministic only up to timing)
    assert outcomes["old"] >= 1 and outcomes["new"] >= 1, outcomes


def test_kill_between_renames_is_finished_by_the_reader(tmp_path, monkeypatch):
    """id kill-between-renames: a commit cut after its first rename (the kill test's worst
    moment, made certain): reading the folder reads the new run and changes nothing; the next
    writer (plot) finishes the moves, and the folder is the new run."""
    import coopgvf.base.output_folder.commit as rundir
    from coopgvf.base.output_folder import safe

    out = tmp_path / "r"
    earlier_run(out, t_end=1.0)
    moves = []
    real = safe.move

    def dies_after_one(src_root, src, dst_root, dst):
        if ".coopgvf-commit-" in str(src_root) and moves:
            raise KeyboardInterrupt  # stands for the SIGKILL: no clean-up runs after it
        moves.append(dst)
        return real(src_root, src, dst_root, dst)

    monkeypatch.setattr(safe, "move", dies_after_one)
    monkeypatch.setattr(rundir.shutil, "rmtree", lambda *a, **k: None)
    assert main(["run", "paper-2d", "--out", str(out), "--force", "--quiet", "--no-figures",
                 "--set", "t_end=2"]) == 130
    monkeypatch.undo()
    assert list(out.glob(".coopgvf-commit-*"))  # the mix exists on disk for a moment
    from coopgvf.outputs.run_data import read_results

    before = snapshot(out)
    ds = read_results(out)  # reads the new run through the commit, and writes nothing
    assert float(ds["time"][-1]) == 2.0
    assert snapshot(out) == before and list(out.glob(".coopgvf-commit-*"))
    assert main(["plot", str(out)]) == 0  # the next writer finishes the commit first
    assert _identity(out) == 2.0
    assert not list(out.glob(".coopgvf-commit-*"))
    assert MANIFEST_NAME in os.listdir(out)


# ----------------------------------------------------------------------------- sweep --force


def test_sweep_force_discards_only_its_own_records(tmp_path):
    """id sweep-force-keeps-user-files: ``sweep --force`` over an earlier sweep: its records
    and files are replaced, the user's files in the folder and in runs/ stay; a record-like
    file of the user's makes the sweep refuse (with and without --force) and is kept."""
    import distributed

    from coopgvf.studies.sweep import SweepError, load_sweep_text, read_records, run_sweep

    out = tmp_path / "s"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}
                                  ) as cluster:
        address = cluster.scheduler_address
        first = load_sweep_text(TINY_SWEEP.format(name="tiny", values="0.5, 2.0"))
        assert run_sweep(first, out, scheduler=address, figures=False).complete
        old_records = {p.name: p.read_bytes() for p in (out / "runs").iterdir()}
        mine = {"data.csv": b"measured\n", "runs/notes.txt": b"mine", "sweep-mine.png": b"x"}
        for name, data in mine.items():
            (out / name).write_bytes(data)
        second = load_sweep_text(TINY_SWEEP.format(name="tiny", values="0.5, 3.0"))
        forced = run_sweep(second, out, scheduler=address, force=True, figures=False)
        assert forced.complete and forced.n_skipped == 0 and forced.n_computed == 2
        for name, data in mine.items():
            assert (out / name).read_bytes() == data, name
        new_records = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
        assert set(new_records) == set(old_records) and new_records != old_records
        assert sorted(read_records(out)) == [0, 1]
        (out / "runs" / "5.json").write_bytes(b'{"index": 5}')
        for force in (False, True):
            with pytest.raises(SweepError, match=r"did not write \(5\.json;"):
                run_sweep(second, out, scheduler=address, force=force, figures=False)
        assert (out / "runs" / "5.json").read_bytes() == b'{"index": 5}'
        assert sorted(read_records(out)) == [0, 1]
