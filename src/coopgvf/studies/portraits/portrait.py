"""The figure ``coopgvf field SOURCE`` draws (:func:`field_portrait`), and its sources.

A source is the paper's Fig. 1 (``figure1`` or ``circle``), a path kind of :data:`PATH_KINDS`
or a scenario (a file or a built-in name).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from coopgvf.model.field import GuidingField
from coopgvf.model.paths import AbstractPath, Circle, Ellipse, Lemniscate, Trefoil
from coopgvf.studies.portraits.checks import PortraitError, check_finite
from coopgvf.studies.portraits.drawing import plot_field_slice, plot_norm_along_theta
from coopgvf.studies.portraits.figure1 import plot_figure1
from coopgvf.studies.portraits.style import DPI

__all__ = ["PATH_KINDS", "field_portrait"]

#: Path kinds ``coopgvf field`` draws with default parameters, and their ``--set`` keys.
PATH_KINDS: dict[str, dict[str, float]] = {
    "circle": {"radius": 1.0},
    "ellipse": {"a": 2.0, "b": 1.0},
    "lemniscate": {"a": 2.0, "b": 2.0},
    "trefoil": {"scale": 1.0},
}

_FIELD_KEYS = {"k": 1.0, "g": 1.0}
_FIGURE1_SOURCES = ("circle", "figure1")


def _build_kind(kind: str, overrides: Sequence[str]) -> tuple[AbstractPath, GuidingField]:
    from coopgvf.scenario import parse_override

    params = dict(PATH_KINDS[kind])
    gains = dict(_FIELD_KEYS)
    for text in overrides:
        parts, value = parse_override(text)
        key = ".".join(parts)
        target = params if key in params else gains if key in gains else None
        if target is None:
            allowed = ", ".join([*params, *gains])
            raise PortraitError(
                f"bad override {text!r}: a {kind} path takes --set {allowed}"
            )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise PortraitError(f"bad override {text!r}: {key} must be a number")
        target[key] = float(value)
    builders: dict[str, Callable[..., AbstractPath]] = {
        "circle": Circle,
        "ellipse": Ellipse,
        "lemniscate": Lemniscate,
        "trefoil": lambda scale: Trefoil(scale, dim=2),
    }
    path = builders[kind](**params)
    return path, GuidingField(path, k=gains["k"], g=gains["g"])


def _unknown_source(source: str) -> PortraitError:
    from coopgvf.scenario import builtin_names

    return PortraitError(
        f"unknown source {source!r}: give a scenario file, a built-in scenario "
        f"({', '.join(builtin_names())}), a path kind ({', '.join(PATH_KINDS)}) or figure1"
    )


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "portrait"


def field_portrait(
    source: str, theta: float | None = 0.0, overrides: Sequence[str] = ()
) -> tuple[Figure, str]:
    """The figure ``coopgvf field SOURCE`` writes, and the name of its default file.

    Parameters
    ----------
    source : str
        ``"figure1"`` or ``"circle"`` (the Fig. 1 comparison, :func:`plot_figure1`); a path
        kind among ``ellipse``, ``lemniscate``, ``trefoil`` (2-D); or a scenario file or
        built-in scenario name. For all but Fig. 1 the figure is :func:`plot_field_slice` at
        ``theta`` beside :func:`plot_norm_along_theta`.
    theta : float or None
        The slice's ``theta`` (rad); ``None`` means 0.
    overrides : sequence of str
        ``KEY=VALUE``: for a scenario, as ``coopgvf run --set``; for a path kind, its
        parameters (:data:`PATH_KINDS`) and the gains ``k``, ``g``.

    Returns
    -------
    (matplotlib.figure.Figure, str)
        The figure (at :data:`DPI`) and a file-name-safe name (the kind or scenario name).

    Raises
    ------
    PortraitError
        For an unknown source or a bad override or value.
    coopgvf.errors.ScenarioError
        For an invalid scenario file.

    Examples
    --------
    >>> fig, name = field_portrait("lemniscate", 0.5)
    >>> name, [ax.get_xlabel() for ax in fig.axes if ax.get_label() != "<colorbar>"]
    ('lemniscate', ['x (m)', '$\\\\theta$ (rad)'])
    """
    from coopgvf.scenario import builtin_names, load_scenario

    if not isinstance(source, str | os.PathLike):
        raise PortraitError(f"source must be a file name or a name, got {source!r}")
    source = os.fspath(source)
    theta = 0.0 if theta is None else check_finite(theta, "theta")
    overrides = list(overrides or ())
    if source in _FIGURE1_SOURCES:
        path, field = _build_kind("circle", overrides)
        return plot_figure1(path.radius, float(field.k[0])), source
    if source in PATH_KINDS:
        path, field = _build_kind(source, overrides)
        name = source
        title = f"{source} {_describe_params(path)}"
    elif Path(source).is_file() or source in builtin_names():
        scenario = load_scenario(source, overrides)
        field = scenario.build_system().field
        path, name = field.path, scenario.name
        title = f"scenario {scenario.name} ({type(path).__name__} path, {path.dim}-D)"
    else:
        raise _unknown_source(source)
    fig = Figure(figsize=(14.0, 6.0), dpi=DPI, layout="constrained")
    plot_field_slice(path, field, theta, ax=fig.add_subplot(1, 2, 1))
    plot_norm_along_theta(field, theta, ax=fig.add_subplot(1, 2, 2))
    gains = f"k = {_fmt_list(field.k)}, g = {field.g:g}"
    fig.suptitle(f"Non-singular guiding vector field of {title}, {gains}")
    return fig, _safe_name(name)


def _describe_params(path: AbstractPath) -> str:
    names = [n for n in ("radius", "a", "b", "scale") if hasattr(path, n)]
    return "(" + ", ".join(f"{n} = {getattr(path, n):g}" for n in names) + ")"


def _fmt_list(values) -> str:
    values = np.asarray(values, dtype=float)
    if np.all(values == values[0]):
        return f"{values[0]:g}"
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"
