"""The output directory of a sweep: refused, discarded or kept for resuming, then prepared."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from coopgvf.sweep.errors import SweepError
from coopgvf.sweep.plan import Sweep
from coopgvf.sweep.results import read_records

_OWN_FILES = ("sweep.json", "sweep.toml", "sweep.nc", "sweep.csv", "sweep.png")


def _prepare_directory(sweep: Sweep, out: Path, force: bool) -> None:
    from coopgvf.io import atomic_write, prepare_output

    meta = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise SweepError(f"output path {str(out)!r} exists and is not a directory")
    if force:
        shutil.rmtree(out / "runs", ignore_errors=True)
        for name in _OWN_FILES:
            (out / name).unlink(missing_ok=True)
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
                f"({old.get('name', '?')!r}, {done} finished runs); use another --out, or pass "
                "--force to discard those runs"
            )
    elif (out / "runs").exists():
        raise SweepError(f"output directory {str(out)!r} holds runs/ but no sweep.json; use "
                         "another --out, or pass --force to discard it")
    prepare_output(out, force=force)
    (out / "runs").mkdir(exist_ok=True)
    from coopgvf import __version__

    info = {"name": sweep.name, "digest": sweep.digest, "runs": sweep.n_runs,
            "shape": list(sweep.shape), "dims": list(sweep.dims),
            "coopgvf_version": __version__, "definition": sweep.definition()}
    text = json.dumps(info, indent=2) + "\n"
    atomic_write(meta, lambda p: p.write_text(text, encoding="utf-8"))
    atomic_write(out / "sweep.toml", lambda p: p.write_text(sweep.text, encoding="utf-8"))
