"""One run of a sweep, on a Dask worker: :func:`run_point` and its time limit."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from coopgvf.studies.sweep.measures import fill_record


def run_point(
    base_source: str,
    base_dir: str | None,
    overrides: Sequence[str],
    collect: Mapping[str, Any] | None = None,
    *,
    base_text: str | None = None,
    time_limit: float | None = None,
) -> dict[str, Any]:
    """Load the base scenario with ``overrides``, run it, and return a record of scalars.

    Pure and picklable (it imports what it needs), so it runs on any Dask worker that can
    import coopgvf. ``base_text``, when given, is the scenario's TOML (so workers need no
    access to the file) and ``base_source`` only names it in messages; otherwise
    ``base_source`` is a file (relative to ``base_dir``) or a built-in name.

    Never raises for a bad scenario or a failed run: the record's ``status`` is
    ``"success"`` or ``"failed"`` (``"interrupted"`` after Ctrl-C), with the ``message``.
    A run still integrating ``time_limit`` seconds (wall clock) after the call began stops
    and is recorded as failed.
    Warnings (e.g. about ``field.g > 1``) are kept in ``warnings``, not shown (recording
    them is process-wide, so give workers one thread each, as the local cluster does).
    ``None`` stands for "no value" (JSON has no NaN).

    Examples
    --------
    >>> rec = run_point("paper-2d", None, ["t_end=2", "field.k_c=-1"])
    >>> rec["status"], rec["message"]
    ('failed', 'invalid scenario: paper-2d: field.k_c: must be >= 0, got -1.0')
    >>> rec = run_point("paper-2d", None, ["t_end=2"], {"times": [1, 2, 3]})
    >>> rec["status"], rec["coordination_error"][2] is None
    ('success', True)
    >>> run_point("paper-2d", None, ["t_end=2"], time_limit=1e-9)["message"][:42]
    'run failed: over the time limit of 1e-09 s'
    """
    import traceback
    import warnings

    from coopgvf.errors import CoopGVFError
    from coopgvf.scenario import load_scenario, load_text
    from coopgvf.scenario.runner import run

    start = time.perf_counter()
    collect = dict(collect or {})
    times = [float(t) for t in collect.get("times", ())]
    thresholds = [float(t) for t in collect.get("thresholds", (1e-3,))]
    fields = list(collect.get("summary", ()))
    record: dict[str, Any] = {
        "status": "failed",
        "message": "",
        "t_final": None,
        "coordination_error": [None] * len(times),
        "path_error": [None] * len(times),
        "coordination_settle_time": [None] * len(thresholds),
        "path_settle_time": [None] * len(thresholds),
        "summary": dict.fromkeys(fields),
        "warnings": [],
        "traceback": None,
    }
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if base_text is not None:
                scenario = load_text(base_text, list(overrides), source=base_source)
            else:
                where = Path(base_dir or ".") / base_source
                source = where if base_dir is not None and where.is_file() else base_source
                scenario = load_scenario(source, list(overrides))
        except CoopGVFError as err:
            record["message"] = f"invalid scenario: {err}"
        except Exception as err:
            record["message"] = f"invalid scenario: {type(err).__name__}: {err}"
            record["traceback"] = traceback.format_exc()
        else:
            from coopgvf.engine.simulate import with_time_limit

            try:  # a run over the time limit ends failed, with its samples so far
                result = run(scenario, progress=with_time_limit(None, time_limit, start))
            except CoopGVFError as err:
                record["message"] = f"run failed: {err}"
            except Exception as err:
                record["message"] = f"run failed: {type(err).__name__}: {err}"
                record["traceback"] = traceback.format_exc()
            else:
                fill_record(record, result, times, thresholds, fields)
    record["warnings"] = sorted({str(w.message) for w in caught})
    record["wall_time"] = time.perf_counter() - start
    return record
