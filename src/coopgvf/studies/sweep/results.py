"""The records of a sweep: read back from ``DIR/runs/``, assembled into a dataset and a CSV."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from coopgvf.studies.sweep.plan import Sweep, toml_value


def _coordinate(values: list[Any]) -> np.ndarray:
    """A coordinate array: numbers as float (ints kept), anything mixed as text."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float)
    return np.array([v if isinstance(v, str) else toml_value(v) for v in values], dtype=str)


def _nan(value: Any) -> float:
    return float("nan") if value is None else float(value)


def assemble(sweep: Sweep, records: Mapping[int, Mapping[str, Any]]):
    """The sweep's :class:`xarray.Dataset` from the records by index.

    Runs without a record get ``status = "pending"``. Dimensions: one per parameter in mode
    ``grid``; ``run`` in mode ``zip`` (with a coordinate per parameter along it); plus
    ``time`` (``collect.times``) and ``threshold`` (``collect.thresholds``).
    """
    import xarray as xr

    from coopgvf import __version__

    c = sweep.spec.collect
    shape, n = sweep.shape, sweep.n_runs
    grid = sweep.spec.mode == "grid"
    dims = sweep.dims if grid else ("run",)
    status = np.full(n, "pending", dtype=object)
    message = np.full(n, "", dtype=object)
    wall = np.full(n, np.nan)
    per_time = {k: np.full((n, len(c.times)), np.nan) for k in ("coordination_error",
                                                                 "path_error")}
    per_threshold = {k: np.full((n, len(c.thresholds)), np.nan)
                     for k in ("coordination_settle_time", "path_settle_time")}
    summary = {f: np.full(n, np.nan) for f in c.summary}
    for i, rec in records.items():
        if not 0 <= i < n:
            continue
        status[i], message[i] = str(rec.get("status", "failed")), str(rec.get("message", ""))
        wall[i] = _nan(rec.get("wall_time"))
        for k, arr in (*per_time.items(), *per_threshold.items()):
            got = rec.get(k) or []
            if len(got) == arr.shape[1]:
                arr[i] = [_nan(v) for v in got]
        for f, arr in summary.items():
            arr[i] = _nan((rec.get("summary") or {}).get(f))

    def shaped(a: np.ndarray) -> np.ndarray:
        return a.reshape(shape + a.shape[1:])

    data: dict[str, Any] = {
        "status": (dims, shaped(status).astype(str), {"long_name": "success, failed, pending"}),
        "message": (dims, shaped(message).astype(str)),
        "wall_time": (dims, shaped(wall), {"units": "s", "long_name": "wall time of the run"}),
    }
    if c.times:
        data["coordination_error"] = (
            (*dims, "time"), shaped(per_time["coordination_error"]),
            {"units": "rad", "long_name": "max over edges of |theta_i - theta_j - delta_ij|"})
        data["path_error"] = ((*dims, "time"), shaped(per_time["path_error"]),
                              {"units": "m", "long_name": "max over agents of the path error"})
    if c.thresholds:
        data["coordination_settle_time"] = (
            (*dims, "threshold"), shaped(per_threshold["coordination_settle_time"]),
            {"units": "s", "long_name": "time after which every |coordination error| stays "
             "below the threshold (NaN: never, or the run failed)"})
        data["path_settle_time"] = (
            (*dims, "threshold"), shaped(per_threshold["path_settle_time"]),
            {"units": "s", "long_name": "time after which every path error stays below the "
             "threshold (NaN: never, or the run failed)"})
    for f, arr in summary.items():
        data[f] = (dims, shaped(arr), {"long_name": f"summary field {f}"})
    coords: dict[str, Any] = {}
    if grid:
        for key, values in zip(sweep.dims, sweep.values, strict=True):
            coords[key] = (key, _coordinate(values))
    else:
        coords["run"] = ("run", np.arange(n))
        for key, values in zip(sweep.dims, sweep.values, strict=True):
            coords[key] = ("run", _coordinate(values))
    if c.times:
        coords["time"] = ("time", np.array(c.times, dtype=float), {"units": "s"})
    if c.thresholds:
        coords["threshold"] = ("threshold", np.array(c.thresholds, dtype=float))
    attrs = {
        "name": sweep.name,
        "description": sweep.spec.description,
        "base": sweep.spec.base,
        "mode": sweep.spec.mode,
        "parameters": json.dumps(list(sweep.dims)),
        "overrides": json.dumps(list(sweep.spec.overrides)),
        "sweep_digest": sweep.digest,
        "sweep_file": sweep.text,
        "base_scenario": sweep.base_text,
        "coopgvf_version": __version__,
        "runs": n,
        "runs_finished": int(sum(s != "pending" for s in status)),
        "runs_failed": int(sum(s not in ("success", "pending") for s in status)),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def csv_text(sweep: Sweep, records: Mapping[int, Mapping[str, Any]]) -> str:
    """``sweep.csv``: one row per run, the swept values and the recorded scalars."""
    c = sweep.spec.collect
    header = ["index", *sweep.dims, "status", "message", "wall_time"]
    header += [f"coordination_error@t={t:g}" for t in c.times]
    header += [f"path_error@t={t:g}" for t in c.times]
    header += [f"coordination_settle_time@{h:g}" for h in c.thresholds]
    header += [f"path_settle_time@{h:g}" for h in c.thresholds]
    header += list(c.summary)

    def cell(value: Any) -> Any:
        return "" if value is None else value

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for point in sweep.points():
        rec = records.get(point.index, {})
        row = [point.index, *point.values, rec.get("status", "pending"), rec.get("message", ""),
               cell(rec.get("wall_time"))]
        for k, count in (("coordination_error", len(c.times)), ("path_error", len(c.times)),
                         ("coordination_settle_time", len(c.thresholds)),
                         ("path_settle_time", len(c.thresholds))):
            got = rec.get(k) or [None] * count
            row += [cell(v) for v in got]
        row += [cell((rec.get("summary") or {}).get(f)) for f in c.summary]
        writer.writerow(row)
    return buf.getvalue()


#: The list of the records a sweep wrote in ``DIR/runs/`` (in ``DIR``, one JSON line each).
RECORDS_LOG = ".coopgvf-records.jsonl"


def logged_records(directory: str | os.PathLike) -> dict[str, set[str]]:
    """The records log of ``DIR/runs/``: file name to the SHA-256 values written under it."""
    logged: dict[str, set[str]] = {}
    try:
        lines = (Path(directory) / RECORDS_LOG).read_text(encoding="utf-8").splitlines()
    except (OSError, ValueError):
        return logged
    for line in lines:
        try:
            item = json.loads(line)
            logged.setdefault(str(item["file"]), set()).add(str(item["sha256"]))
        except (ValueError, KeyError, TypeError):
            continue  # a line cut short by a kill
    return logged


def read_records(directory: str | os.PathLike) -> dict[int, dict[str, Any]]:
    """The finished runs' records in ``DIR/runs/`` by index (unreadable files are skipped,
    so that run is done again). Where the sweep keeps a records log, only the records it
    lists with the same contents are read."""
    import hashlib

    records: dict[int, dict[str, Any]] = {}
    folder = Path(directory) / "runs"
    if not folder.is_dir():
        return records
    logged = logged_records(directory) if (Path(directory) / RECORDS_LOG).is_file() else None
    for path in folder.glob("*.json"):
        if not path.stem.isdigit():
            continue
        try:
            data = path.read_bytes()
            if logged is not None and (hashlib.sha256(data).hexdigest()
                                       not in logged.get(path.name, ())):
                continue
            rec = json.loads(data.decode("utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("index") == int(path.stem):
            records[int(path.stem)] = rec
    return records
