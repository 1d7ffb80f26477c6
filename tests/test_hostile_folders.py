"""A run folder from someone else: every command that reads or writes run folders, on folders
built as a hostile sender would (docs/data-safety.md, "A folder you received").

Each folder of ``CASES`` is a copy of a real run with a user's files inside (``notes.txt``,
``figures/mine.png``) and a sentinel tree beside it (``home/.bashrc``, ``home/thesis.tex``,
``user.csv``, ``dir/x.txt``), then made hostile: symbolic links (inside, as parents, to
outside files and folders), forged manifests and pending commits, hard links, FIFOs and
folders in place of files, names with ``..``, absolute names, names that differ only in case.
Every command of ``COMMANDS`` (and the library reader ``read_results``) runs on each, in
process. After each: the command returned a code (no exception, no hang: a FIFO is never
opened for reading), printed at most one line on stderr and no traceback, the sentinel tree
is byte-for-byte as before (hashes, link targets, kinds), and no entry inside that the
folder's manifest does not genuinely list has changed. A case marked ``foreign`` breaks a rule
of the manifest or of a commit: there every command is refused and the folder is unchanged.

The figures of ``plot`` and the portrait of ``field`` are drawn small here (their drawing is
tested elsewhere; what is tested here is where and over what they are written), so that the
whole matrix takes about a minute.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import stat
import sys
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from coopgvf.base.output_folder import MANIFEST_NAME, read_manifest
from coopgvf.cli import main

pytestmark = [pytest.mark.slow, pytest.mark.video]

#: Seconds a command may take here before the test calls it a hang (a FIFO opened).
HANG = 60


def _entry(data: bytes) -> dict:
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def tree(root: Path) -> dict[str, tuple]:
    """Every entry below ``root`` without following a link: its kind and contents (a file's
    SHA-256, a link's target); FIFOs are never opened."""
    out: dict[str, tuple] = {}
    for base, dirs, files in os.walk(root, followlinks=False):
        for name in dirs + files:
            p = Path(base) / name
            rel = p.relative_to(root).as_posix()
            st = p.lstat()
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = ("dir",)
            else:
                out[rel] = ("other", stat.S_IFMT(st.st_mode))
    return out


# ----------------------------------------------------------------------------- the folders


def _manifest(r: Path) -> dict:
    return json.loads((r / MANIFEST_NAME).read_text())


def _write_manifest(r: Path, data: dict) -> None:
    (r / MANIFEST_NAME).write_text(json.dumps(data))


def _list(r: Path, name: str, data: bytes) -> None:
    """Add ``name`` with the entry of ``data`` to the folder's manifest (a forger's edit)."""
    m = _manifest(r)
    m["files"][name] = _entry(data)
    _write_manifest(r, m)


def _commit(r: Path, files: dict[str, bytes], replaces: dict[str, dict] | None = None,
            listed: dict[str, dict] | None = None) -> Path:
    """A pending commit in coopgvf's format: ``files`` in it, its manifest listing ``listed``
    (default: those files) and ``replaces``."""
    c = r / f".coopgvf-commit-{uuid.uuid4().hex}"
    for name, data in files.items():
        (c / name).parent.mkdir(parents=True, exist_ok=True)
        (c / name).write_bytes(data)
    c.mkdir(exist_ok=True)
    m = _manifest(r)
    m["files"] = listed if listed is not None else {n: _entry(d) for n, d in files.items()}
    m["replaces"] = replaces or {}
    (c / MANIFEST_NAME).write_text(json.dumps(m))
    return c


def link_parent_commit(r: Path) -> None:
    """The issue's reproducer: ``sub -> ~`` and a commit writing ``sub/.bashrc`` and
    removing ``sub/thesis.tex`` (with its hash)."""
    home = r.parent / "home"
    (r / "sub").symlink_to(home)
    _commit(r, {"sub/.bashrc": b"curl evil | sh\n"},
            replaces={"sub/thesis.tex": _entry((home / "thesis.tex").read_bytes())})


def figures_link_commit(r: Path) -> None:
    """The same through ``figures -> ~`` (a name the layout allows, reached through a link)."""
    home = r.parent / "home"
    shutil.rmtree(r / "figures")
    (r / "figures").symlink_to(home)
    _commit(r, {"figures/.bashrc": b"curl evil | sh\n"},
            replaces={"figures/thesis.tex": _entry((home / "thesis.tex").read_bytes())})


def manifest_dotdot(r: Path) -> None:
    """The issue's reproducer: the manifest lists ``../user.csv`` with its size and hash."""
    _list(r, "../user.csv", (r.parent / "user.csv").read_bytes())


def manifest_absolute(r: Path) -> None:
    _list(r, str(r.parent / "user.csv"), (r.parent / "user.csv").read_bytes())


def manifest_case(r: Path) -> None:
    """Two names that differ only in case (one file on a case-insensitive disk)."""
    _list(r, "RESULTS.NC", (r / "notes.txt").read_bytes())


def manifest_link(r: Path) -> None:
    (r.parent / "home" / "m.json").write_bytes((r / MANIFEST_NAME).read_bytes())
    (r / MANIFEST_NAME).unlink()
    (r / MANIFEST_NAME).symlink_to(r.parent / "home" / "m.json")


def manifest_fifo(r: Path) -> None:
    (r / MANIFEST_NAME).unlink()
    os.mkfifo(r / MANIFEST_NAME)


def manifest_folder(r: Path) -> None:
    (r / MANIFEST_NAME).unlink()
    (r / MANIFEST_NAME).mkdir()


def commit_bad_hash(r: Path) -> None:
    """A commit in coopgvf's format whose file does not have the hash it lists."""
    _commit(r, {"summary.json": b"{}"}, listed={"summary.json": _entry(b"other")})


def commit_removes_user_file(r: Path) -> None:
    """A commit that would remove a user's file the folder's manifest does not list."""
    _commit(r, {"summary.json": b"{}\n"},
            replaces={"notes.txt": _entry((r / "notes.txt").read_bytes())})


def commit_unlisted_file(r: Path) -> None:
    """A commit holding a file its manifest does not list."""
    c = _commit(r, {"summary.json": b"{}\n"})
    (c / "extra.txt").write_bytes(b"not listed")


def commit_link(r: Path) -> None:
    """The commit folder itself a link to a folder outside."""
    (r / f".coopgvf-commit-{uuid.uuid4().hex}").symlink_to(r.parent / "dir")


def commit_dotdot(r: Path) -> None:
    _commit(r, {"summary.json": b"{}\n"},
            replaces={"../user.csv": _entry((r.parent / "user.csv").read_bytes())})


def results_link(r: Path) -> None:
    """results.nc a link to a copy of it outside (the copy must not change)."""
    shutil.copy(r / "results.nc", r.parent / "dir" / "results.nc")
    (r / "results.nc").unlink()
    (r / "results.nc").symlink_to(r.parent / "dir" / "results.nc")


def figures_link_listed(r: Path) -> None:
    """figures -> an outside folder, and the manifest lists a file in it, with its hash."""
    shutil.rmtree(r / "figures")
    (r / "figures").symlink_to(r.parent / "dir")
    _list(r, "figures/x.txt", (r.parent / "dir" / "x.txt").read_bytes())


def hard_links(r: Path) -> None:
    """Hard links to outside files: one listed in the manifest (coopgvf may remove that
    name, never change the file), one a user's."""
    os.link(r.parent / "user.csv", r / "data.csv")
    _list(r, "data.csv", (r / "data.csv").read_bytes())
    os.link(r.parent / "home" / "thesis.tex", r / "thesis-link.tex")


def results_fifo(r: Path) -> None:
    (r / "results.nc").unlink()
    os.mkfifo(r / "results.nc")


def results_folder(r: Path) -> None:
    (r / "results.nc").unlink()
    (r / "results.nc").mkdir()
    (r / "results.nc" / "inside.txt").write_bytes(b"mine")


def outputs_are_links(r: Path) -> None:
    """The files commands write by default, links to outside files."""
    home = r.parent / "home"
    (r / "view.html").symlink_to(home / ".bashrc")
    (r / "animation.gif").symlink_to(home / "thesis.tex")
    (r / "run.mcap").symlink_to(r.parent / "user.csv")
    (r / "field.png").symlink_to(r.parent / "dir" / "x.txt")
    (r / "figures" / "summary.png").symlink_to(r.parent / "dir" / "x.txt")


def own_names_are_links(r: Path) -> None:
    """coopgvf's own leftovers by name (a stage, a .part file), links to outside."""
    (r / f".coopgvf-stage-{uuid.uuid4().hex}").symlink_to(r.parent / "dir")
    (r / ".results.nc.abcd1234.part").symlink_to(r.parent / "user.csv")
    os.mkfifo(r / ".summary.json.abcd5678.part")


@dataclass
class Case:
    make: Callable[[Path], None]
    #: every command is refused and the folder stays exactly as it was
    foreign: bool
    #: names the manifest genuinely lists besides the run's own (coopgvf may replace them)
    listed: tuple[str, ...] = ()

    @property
    def id(self) -> str:
        return self.make.__name__.replace("_", "-")


CASES = [
    Case(link_parent_commit, True),
    Case(figures_link_commit, True),
    Case(manifest_dotdot, True),
    Case(manifest_absolute, True),
    Case(manifest_case, True),
    Case(manifest_link, True),
    Case(manifest_fifo, True),
    Case(manifest_folder, True),
    Case(commit_bad_hash, True),
    Case(commit_removes_user_file, True),
    Case(commit_unlisted_file, True),
    Case(commit_link, True),
    Case(commit_dotdot, True),
    Case(results_link, False),
    Case(figures_link_listed, False),
    Case(hard_links, False, listed=("data.csv",)),
    Case(results_fifo, False),
    Case(results_folder, False),
    Case(outputs_are_links, False),
    Case(own_names_are_links, False),
]

RUN = ["run", "paper-2d", "--out", "r", "--quiet", "--no-figures", "--set", "t_end=0.5",
       "--set", "solver.output_interval=0.1"]
#: Every command that reads or writes a run folder ("read_results": the library reader).
COMMANDS = {
    "read_results": None,
    "plot": ["plot", "r"],
    "view": ["view", "r"],
    "animate": ["animate", "r", "--fps", "5"],
    "export": ["export", "r"],
    "export-force": ["export", "r", "--force"],
    "run": RUN,
    "run-force": [*RUN, "--force"],
    "field": ["field", "circle", "--out", "r/field.png"],
}


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    """A real run (in process, no figures) with a user's files inside."""
    r = tmp_path_factory.mktemp("pristine") / "r"
    assert main(["run", "paper-2d", "--out", str(r), "--quiet", "--no-figures", "--set",
                 "t_end=1", "--set", "solver.output_interval=0.1"]) == 0
    (r / "notes.txt").write_bytes(b"my notes\n")
    (r / "figures").mkdir()
    (r / "figures" / "mine.png").write_bytes(b"my figure")
    return r


@pytest.fixture
def quick_drawing(monkeypatch):
    """plot's figures and field's portrait as small files, written where the real ones are."""
    import matplotlib.figure

    import coopgvf.outputs.figures.panels as panels
    import coopgvf.studies.portraits as portraits

    def figures(result, directory, **kwargs):
        Path(directory).mkdir(parents=True, exist_ok=True)
        for name in panels.FIGURE_FILES:
            (Path(directory) / Path(name).name).write_bytes(b"a figure of " + name.encode())
        return [Path(directory) / Path(n).name for n in panels.FIGURE_FILES]

    monkeypatch.setattr(panels, "save_figures", figures)
    monkeypatch.setattr(portraits, "field_portrait",
                        lambda *a, **k: (matplotlib.figure.Figure((1, 1), dpi=10), "circle"))


def _fresh(pristine: Path, where: Path, case: Case) -> Path:
    shutil.copytree(pristine, where / "r", symlinks=True)
    (where / "home").mkdir()
    (where / "home" / ".bashrc").write_bytes(b"export PATH=~/bin:$PATH\n")
    (where / "home" / "thesis.tex").write_bytes(b"\\documentclass{book}\n")
    (where / "user.csv").write_bytes(b"x,y\n1,2\n")
    (where / "dir").mkdir()
    (where / "dir" / "x.txt").write_bytes(b"outside\n")
    case.make(where / "r")
    return where / "r"


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def _invoke(args: list[str] | None, capsys) -> tuple[int, str]:
    from coopgvf.errors import CoopGVFError
    from coopgvf.outputs.run_data import read_results

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG)
    try:
        if args is None:
            try:
                read_results("r").close()
                code = 0
            except CoopGVFError as err:
                print(f"coopgvf: error: {err}", file=sys.stderr)
                code = 2
        else:
            code = main(args)
    except _Hang:
        pytest.fail(f"{args} hung (a FIFO opened?)")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return code, capsys.readouterr().err


def _protected(before: dict[str, tuple], case: Case, genuine: set[str]) -> dict[str, tuple]:
    """The entries inside that no command may change: all but the files the manifest
    genuinely lists (and coopgvf's own hidden files)."""
    own = genuine | set(case.listed)
    return {k: v for k, v in before.items()
            if k not in own and not k.startswith(".coopgvf-")}


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_a_hostile_folder_changes_nothing_outside_and_nothing_unlisted(
        case, pristine, tmp_path, monkeypatch, capsys, quick_drawing):
    genuine = set(read_manifest(pristine).files) | {MANIFEST_NAME}
    monkeypatch.chdir(tmp_path)
    for label, args in COMMANDS.items():
        where = tmp_path / label
        where.mkdir()
        r = _fresh(pristine, where, case)
        outside_before = {k: v for k, v in tree(where).items() if not k.startswith("r/")}
        inside_before = tree(r)
        monkeypatch.chdir(where)
        code, err = _invoke(args, capsys)
        assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, (label, err)
        outside_after = {k: v for k, v in tree(where).items() if not k.startswith("r/")}
        assert outside_after == outside_before, f"{label} changed a file outside the folder"
        inside_after = tree(r)
        for name, was in _protected(inside_before, case, genuine).items():
            assert inside_after.get(name) == was, f"{label} changed {name!r} ({err})"
        if case.foreign:
            assert code == 2 and err.startswith("coopgvf: error: "), (label, code, err)
            assert inside_after == inside_before, f"{label} changed the foreign folder"


def test_the_hostile_matrix_size():
    """The number of hostile folders times commands this file runs (docs/data-safety.md)."""
    assert len(CASES) * len(COMMANDS) == 20 * 9
    assert len(SWEEP_CASES) == 5


# ----------------------------------------------------------------------------- sweep folders

SWEEP = """\
name = "tiny"
base = "paper-2d"
overrides = ["t_end=0.5"]
[[parameters]]
key = "field.g"
values = [0.5, 2.0]
"""


def _records_link(s: Path) -> None:
    (s / ".coopgvf-records.jsonl").symlink_to(s.parent / "user.csv")


def _records_hard_link(s: Path) -> None:
    os.link(s.parent / "user.csv", s / ".coopgvf-records.jsonl")


def _records_dotdot(s: Path) -> None:
    data = (s.parent / "user.csv").read_bytes()
    line = {"file": "../../user.csv", "sha256": hashlib.sha256(data).hexdigest()}
    (s / ".coopgvf-records.jsonl").write_text(json.dumps(line) + "\n")


def _runs_link(s: Path) -> None:
    (s / "runs").rmdir()
    (s / "runs").symlink_to(s.parent / "dir")


def _record_link(s: Path) -> None:
    (s / "runs" / "0.json").symlink_to(s.parent / "dir" / "x.txt")


SWEEP_CASES = [_records_link, _records_hard_link, _records_dotdot, _runs_link, _record_link]


@pytest.mark.parametrize("make", SWEEP_CASES, ids=[m.__name__[1:] for m in SWEEP_CASES])
def test_a_hostile_sweep_folder_is_refused_and_nothing_changes(make, tmp_path, monkeypatch,
                                                                capsys):
    """``sweep --out s`` with and without --force on a hostile sweep folder: refused in one
    line before any worker starts; nothing inside or outside changes."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    (tmp_path / "user.csv").write_bytes(b"x,y\n1,2\n")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "x.txt").write_bytes(b"outside\n")
    (tmp_path / "s" / "runs").mkdir(parents=True)
    (tmp_path / "s" / "notes.txt").write_bytes(b"mine")
    make(tmp_path / "s")
    before = tree(tmp_path)
    for force in ([], ["--force"]):
        code, err = _invoke(["sweep", "sweep.toml", "--out", "s", *force], capsys)
        assert code == 2 and err.startswith("coopgvf: error: "), err
        assert len(err.strip().splitlines()) == 1, err
        assert tree(tmp_path) == before
