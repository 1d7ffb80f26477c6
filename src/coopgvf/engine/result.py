"""The one result object of a simulation, with fixed documented shapes.

The result holds data only: the engine builds it from a run's stored states
(:func:`coopgvf.engine.assemble.build_result`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from coopgvf.model.paths.base import AbstractPath
    from coopgvf.model.transforms import AbstractTransform

__all__ = ["ATTITUDE_NAMES", "AXES", "SimulationResult"]

AXES = ("x", "y", "z")
ATTITUDE_NAMES = {2: ("psi",), 3: ("roll", "pitch", "yaw")}


@dataclass
class SimulationResult:
    """Samples of a run at the output times, with the errors the paper plots.

    Shapes (``n_t`` samples, ``N`` agents, ``n`` dimensions, ``E`` edges, ``m`` target state):

    ============================  ====================  =======================================
    attribute                     shape                 meaning
    ============================  ====================  =======================================
    ``t``                         ``(n_t,)``            time, s
    ``position``                  ``(n_t, N, n)``       agents in ``{I}``, m
    ``position_moving``           ``(n_t, N, n)``       agents in ``{P}``, m
    ``theta``                     ``(n_t, N)``          virtual coordinates
    ``target_state``              ``(n_t, m)``          ``zeta``: position then attitude (rad)
    ``path_error``                ``(n_t, N)``          ``|P X_i - f(theta_i)|``, m
    ``coordination_error``        ``(n_t, E)``          ``theta_i - theta_j - Delta_ij``
    ``field_norm``                ``(n_t, N)``          ``|chi_P|`` (all ``n + 1`` components)
    ============================  ====================  =======================================

    ``extra`` holds further labelled arrays, ``name -> (dims, array, attrs)`` (the headings,
    speeds and commands of :mod:`coopgvf.model.vehicles`); they go to ``results.nc`` too.

    ``status`` is ``"success"``, ``"failed"`` or ``"interrupted"``; ``message`` says why;
    ``success`` is ``status == "success"``. A failed run holds every sample computed before
    the failure.
    """

    t: NDArray[np.float64]
    position: NDArray[np.float64]
    position_moving: NDArray[np.float64]
    theta: NDArray[np.float64]
    target_state: NDArray[np.float64]
    path_error: NDArray[np.float64]
    coordination_error: NDArray[np.float64]
    field_norm: NDArray[np.float64]
    edges: tuple[tuple[int, int], ...]
    offsets: NDArray[np.float64]
    status: str
    message: str
    nfev: int = 0
    wall_time: float = 0.0
    method: str = ""
    name: str = ""
    path: AbstractPath | None = field(default=None, repr=False)
    transform: AbstractTransform | None = field(default=None, repr=False)
    attrs: dict[str, Any] = field(default_factory=dict, repr=False)
    #: Labelled extra arrays, ``name -> (dims, array[, attrs])`` with dims among ``time``,
    #: ``agent``, ``axis``, ``edge`` (e.g. the headings and commands of vehicle models).
    extra: dict[str, tuple] = field(default_factory=dict, repr=False)

    # -- shapes and names -----------------------------------------------------------------
    @property
    def success(self) -> bool:
        return self.status == "success"

    @property
    def dim(self) -> int:
        return int(self.position.shape[-1])

    @property
    def n_agents(self) -> int:
        return int(self.position.shape[1])

    @property
    def edge_labels(self) -> tuple[str, ...]:
        return tuple(f"{i}-{j}" for i, j in self.edges)

    @property
    def target_position(self) -> NDArray[np.float64]:
        """``(n_t, n)``: the target's position in ``{I}``."""
        return self.target_state[:, : self.dim]

    @property
    def theta_unit(self) -> str:
        """Unit of ``theta`` and of the coordination errors: the path's (``"rad"`` if unknown)."""
        return getattr(self.path, "theta_unit", "rad") if self.path is not None else "rad"

    @property
    def target_attitude(self) -> NDArray[np.float64]:
        """``(n_t, 1)`` heading in 2-D, ``(n_t, 3)`` roll, pitch, yaw in 3-D (rad)."""
        return self.target_state[:, self.dim :]

    # -- summaries ------------------------------------------------------------------------
    def settling_time(self, threshold: float = 1e-3) -> float | None:
        """First time after which every path error stays below ``threshold`` (None: never)."""
        worst = np.max(self.path_error, axis=1)
        above = np.nonzero(~(worst < threshold))[0]
        if len(above) == 0:
            return float(self.t[0])
        last = above[-1]
        return None if last == len(self.t) - 1 else float(self.t[last + 1])

    def summary(self) -> dict[str, Any]:
        """The numbers ``summary.json`` holds: strict JSON, bounded in size for any number
        of agents (see :mod:`coopgvf.engine.summary`)."""
        from coopgvf.engine.summary import run_summary

        return run_summary(self)

    # -- conversions ----------------------------------------------------------------------
    def to_xarray(self) -> xarray.Dataset:
        """An :class:`xarray.Dataset` with labelled coordinates (see the README)."""
        import xarray as xr

        coords, data, attrs = self.variables()
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def variables(self) -> tuple[dict, dict, dict]:
        """``(coords, data_vars, attrs)``: the labelled layout of ``results.nc``.

        Each coordinate and variable is ``(dims, values, attrs)``; :meth:`to_xarray` and the
        NetCDF writer of :mod:`coopgvf.outputs.run_data` both build from it.
        """
        n = self.dim
        coords = {
            "time": ("time", self.t, {"units": "s"}),
            "agent": ("agent", np.arange(1, self.n_agents + 1)),
            "axis": ("axis", list(AXES[:n])),
            "edge": ("edge", list(self.edge_labels)),
            "angle": ("angle", list(ATTITUDE_NAMES[n])),
        }
        data = {
            "position": (("time", "agent", "axis"), self.position,
                         {"units": "m", "long_name": "agent position in {I}"}),
            "position_moving": (("time", "agent", "axis"), self.position_moving,
                                {"units": "m", "long_name": "agent position in {P}"}),
            "theta": (("time", "agent"), self.theta,
                      {"units": self.theta_unit, "long_name": "virtual coordinate"}),
            "path_error": (("time", "agent"), self.path_error,
                           {"units": "m", "long_name": "|P X - f(theta)|"}),
            "coordination_error": (("time", "edge"), self.coordination_error,
                                   {"units": self.theta_unit,
                                    "long_name": "theta_i - theta_j - delta_ij"}),
            "field_norm": (("time", "agent"), self.field_norm,
                           {"long_name": "norm of the extended field chi_P"}),
            "target_position": (("time", "axis"), self.target_position,
                                {"units": "m", "long_name": "target position in {I}"}),
            "target_attitude": (("time", "angle"), self.target_attitude,
                                {"units": "rad", "long_name": "target attitude"}),
            "edge_offset": (("edge",), self.offsets, {"long_name": "delta_ij"}),
            "edge_tail": (("edge",), np.array([e[0] for e in self.edges], dtype=np.int64)),
            "edge_head": (("edge",), np.array([e[1] for e in self.edges], dtype=np.int64)),
        }
        attrs = {
            "name": self.name,
            "status": self.status,
            "message": self.message,
            "method": self.method,
            "rhs_evaluations": int(self.nfev),
            "wall_time_s": float(self.wall_time),
        }
        for name, (dims, arr, *more) in self.extra.items():
            data[name] = (tuple(dims), np.asarray(arr),
                          {**(more[0] if more else {}), "coopgvf_extra": 1})
        # values NetCDF cannot hold (flags, tables, None) are stored as JSON text
        encoded = [k for k, v in self.attrs.items()
                   if v is None or isinstance(v, bool | dict | list | tuple)]
        attrs.update({k: json.dumps(v) if k in encoded else v for k, v in self.attrs.items()})
        if encoded:
            attrs["json_attrs"] = " ".join(encoded)
        return coords, data, attrs

    @classmethod
    def from_xarray(
        cls,
        ds: xarray.Dataset,
        path: AbstractPath | None = None,
        transform: AbstractTransform | None = None,
    ) -> SimulationResult:
        """Rebuild a result from :meth:`to_xarray` output (e.g. a saved ``results.nc``).

        Raises
        ------
        CoopGVFError
            When ``path`` or ``transform`` (rebuilt from the stored scenario) do not fit the
            data; the message names the file the dataset was read from.
        """
        _check_matches(ds, path, transform)
        edges = tuple(
            (int(a), int(b)) for a, b in zip(ds["edge_tail"].values, ds["edge_head"].values,
                                             strict=True)
        )
        known = {"name", "status", "message", "method", "rhs_evaluations", "wall_time_s",
                 "json_attrs"}
        encoded = set(str(ds.attrs.get("json_attrs", "")).split())

        def values(name: str) -> NDArray[np.float64]:  # float32 files come back as float64
            return np.asarray(ds[name].values, dtype=float)

        return cls(
            t=values("time"),
            position=values("position"),
            position_moving=values("position_moving"),
            theta=values("theta"),
            target_state=np.concatenate(
                [values("target_position"), values("target_attitude")], axis=1
            ),
            path_error=values("path_error"),
            coordination_error=values("coordination_error").reshape(len(ds["time"]), -1),
            field_norm=values("field_norm"),
            edges=edges,
            offsets=ds["edge_offset"].values.reshape(-1),
            status=str(ds.attrs.get("status", "")),
            message=str(ds.attrs.get("message", "")),
            nfev=int(ds.attrs.get("rhs_evaluations", 0)),
            wall_time=float(ds.attrs.get("wall_time_s", 0.0)),
            method=str(ds.attrs.get("method", "")),
            name=str(ds.attrs.get("name", "")),
            path=path,
            transform=transform,
            attrs={k: json.loads(v) if k in encoded else v for k, v in ds.attrs.items()
                   if k not in known},
            extra={
                name: (var.dims,
                       var.values.astype(float) if var.dtype == np.float32 else var.values,
                       {k: v for k, v in var.attrs.items() if k != "coopgvf_extra"})
                for name, var in ds.data_vars.items() if var.attrs.get("coopgvf_extra")
            },
        )


def _check_matches(ds: xarray.Dataset, path: AbstractPath | None,
                   transform: AbstractTransform | None) -> None:
    """Refuse a path or transformation whose sizes differ from the stored data's."""
    from coopgvf.errors import CoopGVFError

    source = ds.encoding.get("source")
    where = f"{source}: " if source else ""
    dim = int(ds["position"].shape[-1])
    zeta = int(ds["target_position"].shape[-1] + ds["target_attitude"].shape[-1])
    if path is not None and path.dim != dim:
        raise CoopGVFError(
            f"{where}the stored scenario does not match the data: its path is {path.dim}-D, "
            f"the positions are {dim}-D"
        )
    if transform is not None and transform.zeta_size != zeta:
        raise CoopGVFError(
            f"{where}the stored scenario does not match the data: its transformation reads a "
            f"target state of {transform.zeta_size} entries, the file holds {zeta}"
        )
