"""Parameter sweeps: many runs of one scenario with some values varied, on a Dask cluster.

A sweep file (TOML, validated strictly) names a base scenario, the values to vary and what
to record from every run::

    name = "gain-g"
    base = "paper-2d"            # a scenario file (relative to this file) or a built-in name
    mode = "grid"                # "grid": every combination; "zip": the i-th values together
    overrides = ["t_end=30"]     # applied to every run, before the swept values
    time_limit = 120             # optional: seconds of computing per run, then it fails

    [[parameters]]
    key = "field.g"              # an override key, as in ``coopgvf run --set``
    range = { start = 0.05, stop = 100, num = 14, spacing = "log" }

    [[parameters]]
    key = "field.k_c"
    values = [0.5, 1, 5]         # or random = { low, high, num, seed, distribution }

    [collect]
    times = [2, 5, 10, 15, 30]   # errors sampled at these times (s)
    thresholds = [1e-3]          # time after which the errors stay below each threshold
    summary = ["max_final_path_error", "min_field_norm"]

Every run is the base scenario loaded with ``overrides`` and then ``KEY=VALUE`` for each
swept parameter, simulated by :func:`run_point` on a worker; it returns a small record of
scalars. The records are written one file per run (``DIR/runs/<index>.json``) as they come
back, so an interrupted sweep resumes where it stopped, and are assembled into
``DIR/sweep.nc`` (an :class:`xarray.Dataset` with the swept parameters as dimensions) and
``DIR/sweep.csv`` (one row per run). A run that fails (an invalid scenario, a solver failure)
is recorded with ``status = "failed"`` and its message; the sweep goes on. With
``time_limit``, a run still integrating after that many seconds (wall clock, e.g. an adaptive
solver crawling through a near-singular input) stops and is recorded as failed.

Recorded quantities, per run (``NaN`` where they do not exist):

- ``coordination_error (..., time)``: ``max_ij |theta_i - theta_j - delta_ij|`` at each of
  ``collect.times`` (linear interpolation between stored samples; ``NaN`` after the end of the
  run); ``path_error (..., time)``: the largest path error over the agents.
- ``coordination_settle_time (..., threshold)``, ``path_settle_time (..., threshold)``: the
  first stored time after which every ``|coordination error|`` (every path error) stays below
  the threshold up to the end of the run; ``NaN`` if the last sample is above it or the run
  failed.
- the ``collect.summary`` fields of :meth:`coopgvf.engine.result.SimulationResult.summary`,
  ``status``, ``message`` and ``wall_time`` (seconds spent by :func:`run_point`).

Examples
--------
>>> sweep = load_sweep_text('''
... name = "demo"
... base = "paper-2d"
... overrides = ["t_end=3"]
... [[parameters]]
... key = "field.g"
... values = [0.5, 1.0]
... [[parameters]]
... key = "field.k_c"
... range = {start = 1, stop = 100, num = 3, spacing = "log"}
... ''')
>>> sweep.dims, sweep.shape, sweep.n_runs
(('field.g', 'field.k_c'), (2, 3), 6)
>>> sweep.points()[4].overrides
('t_end=3', 'field.g=1.0', 'field.k_c=10.0')
"""

# The sub-modules, one concept each; everything public is re-exported here (private names
# stay in their modules), and
# ``coopgvf.studies.sweep`` stays the one import path (docs/api.md documents this package):
#   errors    SweepError
#   spec      the pydantic models of the sweep file and their error messages
#   plan      Sweep (points, definition, digest) and Point
#   load      load_sweep, load_sweep_text and the built-in sweeps
# (coopgvf/studies/sweep/builtin/*.toml)
#   measures  what a run records from its result (errors at times, settle times)
#   worker    run_point: one run on a Dask worker, with its time limit
#   results   read_records, assemble (the xarray dataset) and the CSV
#   output    the output directory: refused, discarded or kept for resuming
#   cluster   the Dask client: a local cluster or a running scheduler
#   progress  the progress bar over runs
#   plot      plot_sweep
#   run       run_sweep and SweepOutcome
# (the ``coopgvf sweep`` command is coopgvf.cli.sweep)

from __future__ import annotations

from coopgvf.studies.sweep.errors import SweepError
from coopgvf.studies.sweep.load import (
    builtin_sweep_names,
    builtin_sweep_text,
    load_sweep,
    load_sweep_text,
)
from coopgvf.studies.sweep.plan import Point, Sweep
from coopgvf.studies.sweep.plot import plot_sweep
from coopgvf.studies.sweep.results import assemble, read_records
from coopgvf.studies.sweep.run import SweepOutcome, run_sweep
from coopgvf.studies.sweep.spec import (
    MAX_RUNS,
    SUMMARY_FIELDS,
    CollectSpec,
    ParameterSpec,
    SweepSpec,
)
from coopgvf.studies.sweep.spec import Count as Count
from coopgvf.studies.sweep.spec import RandomSpec as RandomSpec
from coopgvf.studies.sweep.spec import RangeSpec as RangeSpec
from coopgvf.studies.sweep.spec import Real as Real
from coopgvf.studies.sweep.spec import Scalar as Scalar
from coopgvf.studies.sweep.worker import run_point

__all__ = [
    "MAX_RUNS",
    "SUMMARY_FIELDS",
    "CollectSpec",
    "ParameterSpec",
    "Point",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "SweepSpec",
    "assemble",
    "builtin_sweep_names",
    "builtin_sweep_text",
    "load_sweep",
    "load_sweep_text",
    "plot_sweep",
    "read_records",
    "run_point",
    "run_sweep",
]
