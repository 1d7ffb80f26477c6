"""The output directory of a sweep: refused, discarded or kept for resuming, then prepared.

The folder is managed like a run's (:mod:`coopgvf.base.output_folder`): locked for the whole sweep,
its
top files (``sweep.json``, ``sweep.toml``, ``sweep.nc``, ``sweep.csv``, ``sweep.png``)
committed with its manifest, and every record in ``runs/`` listed, with its SHA-256, in
``.coopgvf-records.jsonl`` before it is written. Only listed files are read back as
records or discarded by ``force``; any other file there makes the sweep refuse to start.
"""

from __future__ import annotations

import hashlib
import json
import stat
from pathlib import Path

from coopgvf.studies.sweep.errors import SweepError
from coopgvf.studies.sweep.plan import Sweep
from coopgvf.studies.sweep.results import RECORDS_LOG, logged_records, read_records

_OWN_FILES = ("sweep.json", "sweep.toml", "sweep.nc", "sweep.csv", "sweep.png")
_OUTPUTS = ("sweep.nc", "sweep.csv", "sweep.png")


def _check_records_folder(out: Path) -> None:
    """Refuse a sweep folder whose ``runs/`` or records log is a link, a FIFO or a folder, or
    whose records log names a file other than ``<index>.json`` (nothing is touched)."""
    from coopgvf.base.output_folder import safe
    from coopgvf.base.output_folder.names import RECORD

    try:
        runs = safe.entry_stat(out, "runs")
        log = safe.entry_stat(out, RECORDS_LOG)
    except OSError as err:
        raise SweepError(str(err)) from err
    if runs is not None and not stat.S_ISDIR(runs.st_mode):
        raise SweepError(f"{str(out / 'runs')!r} is a link or not a folder, so this is not a "
                         "sweep folder coopgvf wrote; nothing in it was touched")
    if log is not None and not (safe.is_plain(log) and log.st_nlink == 1):
        raise SweepError(f"{str(out / RECORDS_LOG)!r} is not a plain file (a link, a hard "
                         "link, a FIFO or a folder), so it is not a records log coopgvf wrote; "
                         "nothing in the folder was touched")
    bad = [name for name in logged_records(out) if not RECORD.fullmatch(name)]
    if bad:
        raise SweepError(f"{str(out / RECORDS_LOG)!r} lists {bad[0]!r}, which is not a record "
                         "of runs/ (<index>.json), so it is not a records log coopgvf wrote; "
                         "nothing in the folder was touched")


def _foreign_records(out: Path) -> list[str]:
    """The record-like files in ``runs/`` that the records log does not list as written (or
    that are not plain files: links, FIFOs, folders)."""
    from coopgvf.base.output_folder import safe

    folder = out / "runs"
    if not folder.is_dir():
        return []
    logged = logged_records(out)
    found = []
    for path in sorted(folder.iterdir()):
        if path.name.startswith("."):
            continue
        if path.suffix == ".json" and path.stem.isdigit():
            got = safe.digest(out, f"runs/{path.name}")
            if got is None or got[1] not in logged.get(path.name, ()):
                found.append(path.name)
    return found


def prepare_directory(sweep: Sweep, out: Path, force: bool) -> None:
    """Check, lock and prepare ``out`` (the lock is released by :func:`release_directory`)."""
    from coopgvf.base.output_folder import Commit, OutputError, check_replaceable, claim_folder

    meta = out / "sweep.json"
    try:
        lock, manifest = claim_folder(out, "sweep")
    except OutputError as err:
        raise SweepError(str(err)) from err
    try:
        _check_records_folder(out)
        from coopgvf.outputs.run_data import RESULT_FILES

        runs = [f for f in RESULT_FILES if (out / f).exists()]
        if runs:
            raise SweepError(f"output directory {str(out)!r} already holds results "
                             f"({', '.join(runs)}) of a run; choose another --out")
        check_replaceable(out, [*_OWN_FILES, *(manifest.files if manifest else ())], manifest)
        foreign = _foreign_records(out)
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if
                                              len(foreign) > 3 else "")
            raise SweepError(
                f"{str(out / 'runs')!r} holds files that this folder's sweeps did not write "
                f"({shown}; {RECORDS_LOG} does not list them), so they are neither read nor "
                "removed; move them away or choose another --out"
            )
        resume = False
        if force:
            _discard_records(out)
        elif meta.is_file():
            try:
                old = json.loads(meta.read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise SweepError(f"{str(meta)!r} cannot be read ({err}); pass --force to start "
                                 "again") from err
            if old.get("digest") != sweep.digest:
                done = len(read_records(out))
                raise SweepError(
                    f"output directory {str(out)!r} holds a sweep with a different definition "
                    f"({old.get('name', '?')!r}, {done} finished runs); use another --out, or "
                    "pass --force to discard those runs"
                )
            resume = True
        elif read_records(out):
            raise SweepError(f"output directory {str(out)!r} holds runs/ but no sweep.json; use "
                             "another --out, or pass --force to discard it")
        (out / "runs").mkdir(exist_ok=True)
        from coopgvf import __version__

        info = {"name": sweep.name, "digest": sweep.digest, "runs": sweep.n_runs,
                "shape": list(sweep.shape), "dims": list(sweep.dims),
                "coopgvf_version": __version__, "definition": sweep.definition()}
        text = json.dumps(info, indent=2) + "\n"
        with Commit(out, kind="sweep", run_id=manifest.run_id if resume and manifest else None,
                    keep=lambda name: resume and name in _OUTPUTS) as commit:
            commit.write("sweep.json", lambda p: p.write_text(text, encoding="utf-8"))
            commit.write("sweep.toml", lambda p: p.write_text(sweep.text, encoding="utf-8"))
            commit.commit()
    except OutputError as err:
        lock.release()
        raise SweepError(str(err)) from err
    except BaseException:
        lock.release()
        raise


def _discard_records(out: Path) -> None:
    """Remove the records the log lists (unchanged plain files), then the log: ``--force``."""
    from coopgvf.base.output_folder import safe

    logged = logged_records(out)
    for name, digests in logged.items():
        got = safe.digest(out, f"runs/{name}")
        if got is not None and got[1] in digests:
            safe.unlink(out, f"runs/{name}")
    safe.unlink(out, RECORDS_LOG)


def write_record(out: Path, index: int, text: str) -> None:
    """Write ``runs/<index>.json``, listed in the records log first (so a kill in between
    leaves a listed record or none, never an unlisted one)."""
    from coopgvf.base.atomic import atomic_write
    from coopgvf.base.output_folder import safe

    name = f"{index}.json"
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    safe.append_line(out, RECORDS_LOG, json.dumps({"file": name, "sha256": digest}) + "\n")
    with safe.parent(out, f"runs/{name}"):  # runs/ is a folder, not a link
        atomic_write(out / "runs" / name, lambda f: f.write_text(text, encoding="utf-8"))


def release_directory(out: Path) -> None:
    """Release the lock :func:`prepare_directory` took."""
    from coopgvf.base.output_folder import release

    release(out)
