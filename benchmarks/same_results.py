"""Check that a change leaves every built-in scenario and every example with the same results.

Run it once before a change (``save``) and once after (``compare``), each time from the
checkout whose ``coopgvf`` is installed in the interpreter running this script::

    python benchmarks/same_results.py save /tmp/before
    # ... the change ...
    python benchmarks/same_results.py compare /tmp/before

What is compared:

- every built-in scenario (``coopgvf scenarios``), run by the CLI as a user runs it
  (``coopgvf run NAME --no-figures``): every variable of ``results.nc`` (the coordinates
  included), element by element;
- every script in ``examples/``: the numbers of the CSV files it writes, and its printed
  lines with wall times and per-command costs masked (they vary from run to run), and the
  variables of any ``results.nc`` it writes.

Two numbers agree when ``|a - b| <= tol * max(1, max |a|)`` over the variable (``--tol``,
1e-12 by default). The command exits 1 and lists every difference otherwise. It only uses the
CLI and the example scripts, so it works across changes of the Python API.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
COOPGVF = [str(Path(sys.executable).with_name("coopgvf"))]  # the entry point beside python
EXTRA_RUNS: dict[str, tuple[str, list[str]]] = {}  # other runs: key -> (name, CLI options)
# wall times ("in 1.2 s", "0.8 ms", "5.1 us per command") vary from run to run
_TIMES = re.compile(r"\d[\d.eE+-]*\s*(?:s|ms|us|µs)\b|\d+(?:\.\d+)?x real time")


def _builtins() -> list[str]:
    out = subprocess.run(COOPGVF + ["scenarios"], capture_output=True, text=True, check=True)
    return [line.split()[0] for line in out.stdout.splitlines() if line.strip()]


def _run(name: str, extra: list[str], dest: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        subprocess.run(COOPGVF + ["run", name, "--no-figures", "--out", str(run), *extra],
                       check=True, capture_output=True, text=True)
        with xr.open_dataset(run / "results.nc") as ds:
            arrays = {f"var/{k}": np.asarray(v.values) for k, v in ds.variables.items()}
        np.savez(dest, **arrays)


def _example(script: Path, dest: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run([sys.executable, str(script), tmp], capture_output=True,
                              text=True, check=True, cwd=tmp)
        arrays: dict[str, np.ndarray] = {}
        for csv in sorted(Path(tmp).rglob("*.csv")):
            arrays[f"csv/{csv.relative_to(tmp)}"] = np.genfromtxt(csv, delimiter=",",
                                                                  skip_header=1)
        for nc in sorted(Path(tmp).rglob("results.nc")):
            with xr.open_dataset(nc) as ds:
                arrays |= {f"nc/{nc.relative_to(tmp)}/{k}": np.asarray(v.values)
                           for k, v in ds.variables.items()}
        np.savez(dest, **arrays)
        lines = [_TIMES.sub("<time>", line).replace(tmp, "<out>")
                 for line in proc.stdout.splitlines()]
        dest.with_suffix(".txt").write_text("\n".join(lines) + "\n")


def save(folder: Path) -> None:
    """Write the results of every built-in and example into ``folder``."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    names = {n: (n, []) for n in _builtins()} | EXTRA_RUNS
    for key, (name, extra) in names.items():
        print(f"run {key}", flush=True)
        _run(name, extra, folder / f"run-{key}.npz")
    for script in sorted((ROOT / "examples").glob("*.py")):
        print(f"example {script.name}", flush=True)
        _example(script, folder / f"example-{script.stem}.npz")
    (folder / "index.json").write_text(json.dumps(sorted(names) + [
        f"example-{s.stem}" for s in sorted((ROOT / "examples").glob("*.py"))]))


def _differences(a: dict, b: dict, tol: float) -> list[str]:
    out = []
    for key in sorted(set(a) | set(b)):
        if key not in b:
            out.append(f"{key}: missing now")
            continue
        if key not in a:
            out.append(f"{key}: new (not compared)")
            continue
        x, y = a[key], b[key]
        if x.shape != y.shape:
            out.append(f"{key}: shape {x.shape} before, {y.shape} now")
            continue
        if x.dtype.kind not in "fiub":
            if not np.array_equal(x, y):
                out.append(f"{key}: values differ")
            continue
        x64, y64 = x.astype(np.float64), y.astype(np.float64)
        same_nan = np.isnan(x64) == np.isnan(y64)
        diff = np.nanmax(np.abs(x64 - y64), initial=0.0)
        scale = max(1.0, float(np.nanmax(np.abs(x64), initial=0.0)))
        if not same_nan.all() or diff > tol * scale:
            out.append(f"{key}: max |difference| {diff:.3g} (scale {scale:.3g})")
    return out


def compare(folder: Path, tol: float) -> int:
    """Run everything again and compare with ``folder``; return the exit status."""
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        now = Path(tmp)
        names = {n: (n, []) for n in _builtins()} | EXTRA_RUNS
        jobs = [(f"run-{k}", lambda d, n=n, e=e: _run(n, e, d)) for k, (n, e) in names.items()]
        jobs += [(f"example-{s.stem}", lambda d, s=s: _example(s, d))
                 for s in sorted((ROOT / "examples").glob("*.py"))]
        for key, job in jobs:
            before = folder / f"{key}.npz"
            if not before.exists():
                print(f"{key}: new, nothing to compare with")
                continue
            job(now / f"{key}.npz")
            with np.load(before) as a, np.load(now / f"{key}.npz") as b:
                diffs = _differences(dict(a), dict(b), tol)
            text_before = before.with_suffix(".txt")
            if text_before.exists():
                if text_before.read_text() != (now / f"{key}.txt").read_text():
                    diffs.append("printed lines differ")
            bad = [d for d in diffs if "not compared" not in d]
            failures += bool(bad)
            print(f"{key}: {'same' if not bad else 'DIFFERENT'}"
                  + "".join(f"\n    {d}" for d in diffs))
        for key in json.loads((folder / "index.json").read_text()):
            stem = key if key.startswith("example-") else f"run-{key}"
            if not any(stem == k for k, _ in jobs):
                print(f"{stem}: gone")
                failures += 1
    print(f"{failures} of {len(jobs)} differ (tolerance {tol:g} of each variable's scale)")
    return 1 if failures else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=["save", "compare"])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--tol", type=float, default=1e-12)
    args = parser.parse_args()
    if args.action == "save":
        save(args.folder)
        return 0
    return compare(args.folder, args.tol)


if __name__ == "__main__":
    sys.exit(main())
