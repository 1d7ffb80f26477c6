"""MkDocs hook: generate the scenario file reference and the CLI reference at build time.

Two pages hold a marker that this hook replaces while the site is built:

- ``scenario-reference.md``: ``<!-- generated: scenario-reference -->`` becomes one table per
  section of a scenario file, walked from the pydantic models of
  :mod:`coopgvf.scenario.models` (every key, its type, default, and the unit and description
  kept in :data:`KEYS` below);
- ``cli.md``: ``<!-- generated: cli-reference -->`` becomes one section per subcommand of
  :func:`coopgvf.cli.build_parser` (usage line, arguments, options, defaults, help).

Types, defaults, constraints, kinds and dimensions come from the models themselves, so they
cannot drift. Units and descriptions are written here, keyed by ``Model.field``, unless the
model gives them itself (``Field(description="rad/s. Largest turn rate ...")``: a leading
unit from :data:`UNITS` followed by ``". "`` goes to the unit column);
``tests/test_docs.py`` checks that every field of every model has an entry and that no entry
is stale, so adding a key to the models without documenting it fails the tests (and the
build: a field without an entry raises). A description given on the model itself takes
precedence over the one here.

Registered in ``mkdocs.yml`` (``hooks: [docs/gen_pages.py]``); also importable on its own:
``scenario_reference()`` and ``cli_reference()`` return the Markdown. The generated content is
also committed in the pages, between the marker and :data:`END`, so that they read whole in the
repository: ``python docs/gen_pages.py`` (``make pages``) writes it, ``--check`` only says
whether it is out of date (``tests/test_generated_pages.py`` fails when it is). The same
command writes the tables of names of ``api.md`` (docs/gen_api.py), and the hook gives the
site its mkdocstrings directives instead.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import re
import types
import typing
from typing import Any

GENERATED = {
    "scenario-reference.md": "<!-- generated: scenario-reference -->",
    "cli.md": "<!-- generated: cli-reference -->",
}

THETA = "θ"  # unit of the path parameter: rad for the closed forms, m for splines

#: ``"Model.field": (unit, description)`` for every key of a scenario file except ``kind``.
KEYS: dict[str, tuple[str, str]] = {
    # the whole file
    "Scenario.name": ("", "Name of the run; the default output directory is `out/<name>`."),
    "Scenario.description": ("", "One line, shown by `coopgvf scenarios`."),
    "Scenario.dimension": (
        "",
        "2 (the plane) or 3 (space); every position and vector in the file has this many "
        "entries, and some kinds exist in one dimension only.",
    ),
    "Scenario.t_end": ("s", "Duration of the run, from t = 0."),
    "Scenario.path": ("", "The desired path `f(theta)`, fixed in the moving frame {P}."),
    "Scenario.target": ("", "The target whose kinematics carry the frame {P}."),
    "Scenario.transform": (
        "",
        "The map `P X = F(I X, zeta, t)` from {I} to {P}; without it, the target's rigid "
        "frame.",
    ),
    "Scenario.field": ("", "Gains of the guiding vector field and the coordination gain."),
    "Scenario.agents": (
        "",
        "One table per agent, numbered 1, 2, ... in the order written (or use `[ring]`).",
    ),
    "Scenario.edges": ("", "The communication graph: one table per undirected link."),
    "Scenario.ring": (
        "",
        "Generate the agents and a ring graph instead of listing `[[agents]]` and "
        "`[[edges]]`.",
    ),
    "Scenario.solver": ("", "How the equations are integrated and sampled."),
    # [path]
    "LinePath.point": ("m", "A point of the line, `f(0)`."),
    "LinePath.direction": (
        "m",
        "Direction vector, `f'(theta)`; its length sets the speed along the line. Not all "
        "zeros.",
    ),
    "CirclePath.radius": ("m", "Radius."),
    "CirclePath.center": ("m", "Centre, in {P}."),
    "EllipsePath.a": ("m", "Semi-axis along the x axis of {P}: `f = (a cos theta, b sin theta)`."),
    "EllipsePath.b": ("m", "Semi-axis along the y axis of {P}."),
    "EllipsePath.center": ("m", "Centre, in {P}."),
    "LissajousPath.amplitude": (
        "m",
        "`A_i` in `f_i = offset_i + A_i cos(w_i theta + p_i)`, one per axis.",
    ),
    "LissajousPath.frequency": (
        "",
        "`w_i` (multiplies `theta`), one per axis; rational ratios give a closed path.",
    ),
    "LissajousPath.phase": ("rad", "`p_i`, one per axis (zeros when not given)."),
    "LissajousPath.offset": ("m", "`offset_i`, one per axis (zeros when not given)."),
    "TrefoilPath.scale": (
        "m",
        "Size: `scale (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t)`; in 2-D the first two "
        "components (a curve that crosses itself three times).",
    ),
    "LemniscatePath.a": ("m", "Half-width: `f = (a cos theta, b sin theta cos theta)`."),
    "LemniscatePath.b": ("m", "Height factor of the figure eight (it crosses itself at 0)."),
    "HelixPath.radius": ("m", "Radius about the z axis of {P}."),
    "HelixPath.pitch": ("m", "Rise per turn (per 2π of theta); the helix is open."),
    "ExpressionPathSpec.x": ("m", "Formula in `theta` for the x component."),
    "ExpressionPathSpec.y": ("m", "Formula in `theta` for the y component."),
    "ExpressionPathSpec.z": (
        "m",
        "Formula in `theta` for the z component: required in 3-D, refused in 2-D.",
    ),
    "ExpressionPathSpec.period": (
        THETA,
        "Period of a closed path, when known (needed by `[ring]`, used by plots).",
    ),
    "SplinePathSpec.waypoints": (
        "m",
        "Points the cubic spline passes through, in order: at least 2 (3 when closed), "
        "consecutive points distinct. `theta` is the cumulative chord length (m).",
    ),
    "SplinePathSpec.closed": (
        "",
        "`true`: a periodic spline back to the first point (period = total chord length); "
        "`false`: a natural spline continued by straight lines beyond its ends.",
    ),
    # [target]
    "StaticTarget.position": ("m", "Position of the target in {I}."),
    "StaticTarget.attitude": (
        "rad",
        "Heading (2-D: one number) or `[roll, pitch, yaw]` (3-D); zero when not given.",
    ),
    "UnicycleTarget.position": ("m", "Start position in {I}."),
    "UnicycleTarget.heading": (
        "rad",
        "Start heading `psi`: angle of the target's x axis from the inertial x axis, "
        "counter-clockwise.",
    ),
    "UnicycleTarget.speed": ("m/s", "Forward speed `v(t)`."),
    "UnicycleTarget.turn_rate": ("rad/s", "Turn rate `omega(t) = psidot`."),
    "AircraftTarget.position": ("m", "Start position in {I}."),
    "AircraftTarget.attitude": (
        "rad",
        "`[roll, pitch, yaw]` at t = 0 (Z-Y-X Euler angles); |pitch| must stay below π/2.",
    ),
    "AircraftTarget.body_velocity": ("m/s", "`[u, v, w]`, expressed in {P}."),
    "AircraftTarget.body_rates": ("rad/s", "`[p, q, r]`, expressed in {P}."),
    "PrescribedTarget.state": (
        "m, rad",
        "The target's state as formulas in `t`: `[x_d, y_d, psi]` in 2-D, `[x_d, y_d, z_d, "
        "roll, pitch, yaw]` in 3-D; its derivative is exact (sympy).",
    ),
    # [transform]
    "ExpressionTransformSpec.components": (
        "m",
        "One formula per axis for `P X`, in the inertial coordinates `x, y[, z]`, the time "
        "`t` and the target's state names (`x_d, y_d, psi` in 2-D; `x_d, y_d, z_d, roll, "
        "pitch, yaw` in 3-D). Its Jacobian is exact and checked for invertibility at every "
        "step.",
    ),
    "ExpressionTransformSpec.max_condition": (
        "",
        "Largest accepted condition number of the Jacobian `J` (1e8 when not given); the run "
        "stops with an error beyond it.",
    ),
    # [field]
    "FieldSpec.k": (
        "",
        "Gains `k_i > 0` of `V = 1/2 sum k_i phi_i^2`: one number for every axis or one per "
        "axis.",
    ),
    "FieldSpec.g": (
        "",
        "Last entry of `G`, the weight of the gradient on `theta`. The paper's sufficient "
        "bound for coordination is `0 < g <= 1`; larger values run, with a warning.",
    ),
    "FieldSpec.g_x": ("", "First n entries of `G`: one number or one per axis."),
    "FieldSpec.k_c": (
        "",
        "Coordination gain (>= 0). With more than one agent, `k_c > 0` needs `[[edges]]` "
        "or `[ring]`; 0 switches coordination off.",
    ),
    "FieldSpec.direction": (
        "",
        "`1` travels in the paper's direction (sign `(-1)^n`), `-1` the other way.",
    ),
    # [[agents]]
    "AgentSpec.position": ("m", "Initial position in {I}, one entry per axis."),
    "AgentSpec.theta": (THETA, "Initial virtual coordinate `theta_i(0)`."),
    # [[edges]]
    "EdgeSpec.between": (
        "",
        "Two agent numbers `[i, j]`, counted from 1; the order fixes the sign of `delta`.",
    ),
    "EdgeSpec.delta": (
        THETA,
        "Desired offset: `theta_i - theta_j -> delta`. Around every cycle of the graph the "
        "offsets must add up to 0.",
    ),
    "EdgeSpec.weight": ("", "Weight `a_ij > 0` of the link in the consensus term."),
    # [ring]
    "RingSpec.agents": ("", "Number of agents, linked in the ring 1-2-...-N-1."),
    "RingSpec.seed": ("", "Seed of the random initial positions (same seed, same positions)."),
    "RingSpec.radius": (
        "m",
        "Initial positions are uniform in the disk (2-D) or ball (3-D) of this radius about "
        "the target's start.",
    ),
    "RingSpec.theta": (THETA, "Initial `theta` of every agent."),
    # [solver]
    "SolverSpec.method": (
        "",
        "An adaptive method of `scipy.integrate.solve_ivp`, or `rk4` (fixed step, needs "
        "`step`); case-insensitive.",
    ),
    "SolverSpec.rtol": ("", "Relative tolerance of the adaptive methods."),
    "SolverSpec.atol": ("m, θ", "Absolute tolerance of the adaptive methods."),
    "SolverSpec.step": (
        "s",
        "Step of `rk4` (required with it, at most `t_end`); an adaptive method ignores it, "
        "with a warning.",
    ),
    "SolverSpec.time_limit": (
        "s",
        "Wall-clock seconds after which a run still integrating stops, marked failed, with "
        "the samples computed so far; no limit by default.",
    ),
    "SolverSpec.output_interval": (
        "s",
        "Sampling interval of the stored results; by default the step for `rk4`, else "
        "`min(0.01, t_end / 1500)`. With `rk4`, a whole multiple of `step`.",
    ),
    "SolverSpec.output_precision": (
        "",
        "How `results.nc` stores the agents' and edges' time series (positions, `theta`, "
        "errors, field norms): `float64` as computed, or `float32`, half the size with about "
        "7 significant digits. Time, the target and the edge offsets stay `float64`; "
        "`summary.json` is computed before rounding.",
    ),
    # [communication]
    "Scenario.communication": (
        "",
        "Sampled, delayed, lossy exchange of `theta` between agents (needs `rk4`); without "
        "it, every agent knows its neighbours' `theta` at every instant.",
    ),
    "CommunicationSpec.rate": (
        "Hz",
        "Broadcast rate of every agent (its period a whole multiple of `solver.step`), or "
        '`"continuous"` (then no delay, jitter or loss).',
    ),
    "CommunicationSpec.delay": ("s", "Latency of every link."),
    "CommunicationSpec.jitter": ("s", "Extra latency per message, uniform in `[0, jitter]`."),
    "CommunicationSpec.loss": (
        "",
        "Probability that a message is lost, independently per link and message (0 to 1).",
    ),
    "CommunicationSpec.seed": ("", "Seed of the random draws (losses, jitter, phases)."),
    "CommunicationSpec.estimator": (
        "",
        "How a neighbour's `theta` is estimated between messages: `extrapolate` "
        "(`theta_j + thetadot_j * age`) or `hold` (the last value received).",
    ),
    "CommunicationSpec.thetadot": (
        "",
        "Which rate a message carries for the extrapolation: `guidance`, the sender's "
        "path-following rate `chi_theta` (its `thetadot` without its own consensus "
        "correction), or `total`, its whole `thetadot`.",
    ),
    "CommunicationSpec.timeout": (
        "s",
        "A neighbour not heard for longer than this is left out of the consensus sum.",
    ),
    "CommunicationSpec.stagger": (
        "",
        "Give each agent a random broadcast phase instead of broadcasting all together.",
    ),
    "CommunicationSpec.dropouts": ("", "Agents that leave (and possibly rejoin) the run."),
    "CommunicationSpec.topology": ("", "Switches of the set of active edges, in time order."),
    "DropoutSpec.agent": ("", "Agent number, counted from 1."),
    "DropoutSpec.leave": ("s", "When the agent stops moving and broadcasting."),
    "DropoutSpec.rejoin": ("s", "When it comes back (after `leave`); never if not given."),
    "TopologySpec.time": ("s", "From this time on (times must increase)..."),
    "TopologySpec.edges": (
        "",
        "...only these edges `[[i, j], ...]` are on; each must be one of `[[edges]]`.",
    ),
}

#: How the section tables of a scenario are introduced.
SECTION_INTROS = {
    "path": "The desired path `f(theta)` in the moving frame {P}. `kind` selects one of:",
    "target": "The target whose kinematics produce `zeta(t)` and carry {P}. `kind` selects:",
    "transform": (
        "Optional. The map `P X = F(I X, zeta, t)`; leave it out for the target's rigid frame. "
        "`kind` selects:"
    ),
}


# ----------------------------------------------------------------------------- helpers


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell: ``|`` escaped, except inside code spans
    (where the table parser leaves it alone and a backslash would show)."""
    parts = re.split(r"(`+[^`]*`+)", " ".join(str(text).split()))
    return "".join(p if p.startswith("`") else p.replace("|", "\\|") for p in parts)


def _toml(value: Any) -> str:
    """A default value as it would be written in the TOML file."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return str(value)


def _models():
    from coopgvf.scenario import models

    return models


def _known_types() -> list[tuple[Any, str]]:
    """The annotated aliases of the models module, and how the reference names them."""
    m = _models()
    table = [
        ("PositiveNumber", "number > 0"),
        ("NonNegativeNumber", "number >= 0"),
        ("Number", "number"),
        ("PositiveScalars", "number > 0, or list of numbers > 0"),
        ("Scalars", "number, or list of numbers"),
        ("TimeValue", "number or formula in `t`"),
        ("ThetaFormula", "number or formula in `theta`"),
        ("FormulaText", "formula"),
        ("StrictInt", "integer"),
    ]
    return [(getattr(m, name), text) for name, text in table if hasattr(m, name)]


def _constraints(metadata: list[Any]) -> list[str]:
    out = []
    for item in metadata:
        for attr, sign in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            value = getattr(item, attr, None)
            if value is not None:
                out.append(f"{sign} {value:,}".replace(",", " ") if isinstance(value, int)
                           else f"{sign} {value}")
        if getattr(item, "min_length", None):
            out.append(f"at least {item.min_length} character")
    return out


def type_text(hint: Any, unknown: list[str] | None = None) -> str:
    """Readable type of an annotation of the scenario models (``unknown`` collects misses)."""
    for alias, text in _known_types():
        if hint == alias:
            return text
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Annotated:
        inner = type_text(args[0], unknown)
        extra = _constraints(list(args[1:]))
        for item in args[1:]:
            extra += _constraints(list(getattr(item, "metadata", [])))
        return f"{inner} ({', '.join(extra)})" if extra else inner
    if origin is typing.Literal:
        return " or ".join(f"`{_toml(a)}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        kept = [a for a in args if a is not type(None)]
        return " or ".join(type_text(a, unknown) for a in kept)
    if origin is list:
        inner = type_text(args[0], unknown) if args else "values"
        if inner.startswith("list of "):
            return f"list of lists of {inner[len('list of '):]}"
        if inner == "number":
            return "list of numbers"
        return f"list of ({inner})" if " " in inner else f"list of {inner}s"
    simple = {bool: "boolean", str: "string", int: "integer", float: "number"}
    if hint in simple:
        return simple[hint]
    if unknown is not None:
        unknown.append(repr(hint))
    return f"`{hint!r}`"


def models_in(hint: Any) -> list[type]:
    """The pydantic models an annotation refers to (through unions, lists, Annotated)."""
    from pydantic import BaseModel

    if inspect.isclass(hint) and issubclass(hint, BaseModel):
        return [hint]
    out: list[type] = []
    for arg in typing.get_args(hint):
        for model in models_in(arg):
            if model not in out:
                out.append(model)
    return out


def _is_list(hint: Any) -> bool:
    if typing.get_origin(hint) is typing.Annotated:
        return _is_list(typing.get_args(hint)[0])
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return any(_is_list(a) for a in typing.get_args(hint) if a is not type(None))
    return typing.get_origin(hint) is list


def _hints(model: type) -> dict[str, Any]:
    return typing.get_type_hints(model, include_extras=True)


def _kinds(model: type) -> tuple[Any, ...]:
    info = model.model_fields.get("kind")
    return typing.get_args(info.annotation) if info is not None else ()


def all_models() -> list[type]:
    """Every model a scenario file reaches, from :class:`Scenario` down, in file order."""
    m = _models()
    out: list[type] = [m.Scenario]
    k = 0
    while k < len(out):
        model = out[k]
        k += 1
        hints = _hints(model)
        for name in model.model_fields:
            for sub in models_in(hints[name]):
                if sub not in out:
                    out.append(sub)
    return out


def field_keys() -> list[str]:
    """``Model.field`` of every key a scenario file can hold, except the ``kind`` selectors."""
    return [
        f"{model.__name__}.{name}"
        for model in all_models()
        for name in model.model_fields
        if name != "kind"
    ]


#: Units a ``Field(description=...)`` may start with, as in ``"rad/s. Largest turn rate"``.
UNITS = frozenset({"m", "s", "rad", "m/s", "rad/s", "1/s", "Hz", "m/s^2", "rad/s^2", "θ"})


def _split_unit(description: str) -> tuple[str, str]:
    """``("rad/s", "Largest turn rate")`` from ``"rad/s. Largest turn rate"``."""
    head, dot, rest = description.partition(". ")
    if dot and head.strip() in UNITS:
        return head.strip(), rest.strip()
    return "", description


def _describe(model: type, name: str) -> tuple[str, str]:
    """Unit and description of a key: from ``KEYS``, or from the model's own description."""
    key = f"{model.__name__}.{name}"
    info = model.model_fields[name]
    if key not in KEYS and not info.description:
        raise KeyError(
            f"{key}: no unit and description in docs/gen_pages.py KEYS (nor a "
            "Field(description=...) on the model); add one for the new scenario key"
        )
    unit, text = KEYS.get(key, ("", ""))
    if info.description:
        own_unit, text = _split_unit(info.description)
        unit = own_unit or unit
    return unit, text


def _default_text(info: Any) -> str:
    from pydantic import BaseModel
    from pydantic_core import PydanticUndefined

    if info.is_required():
        return "**required**"
    default = info.default
    if default is PydanticUndefined and info.default_factory is not None:
        default = info.default_factory()
    if default is None:
        return "not set"
    if isinstance(default, BaseModel):
        return "all defaults"
    if isinstance(default, list) and not default:
        return "none"
    return f"`{_toml(default)}`"


def _dims_note(model: type) -> str:
    dims = getattr(model, "dims", (2, 3))
    return "" if tuple(dims) == (2, 3) else f" ({dims[0]}-D only)"


def _first_paragraph(model: type) -> str:
    """The first paragraph of the model's own docstring (not an inherited one)."""
    doc = inspect.cleandoc(model.__dict__.get("__doc__") or "")
    text = " ".join(doc.split("\n\n")[0].split()).replace("``", "`")
    return re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)  # Sphinx roles: plain code


def _fields_table(model: type, unknown: list[str], prefix: str = "") -> list[str]:
    """The table of a model's keys; ``prefix`` is the key path of the model's section."""
    hints = _hints(model)
    vectors = set(getattr(model, "vectors", ()))
    rows = ["| key | type | unit | default | description |", "| --- | --- | --- | --- | --- |"]
    for name, info in model.model_fields.items():
        if name == "kind":
            kinds = " or ".join(f"`{_toml(k)}`" for k in _kinds(model))
            default = "**required**" if info.is_required() else f"`{_toml(info.default)}`"
            rows.append(f"| `kind` | {kinds} | | {default} | Selects this kind. |")
            continue
        unit, text = _describe(model, name)
        if models_in(hints[name]):
            path = f"{prefix}.{name}" if prefix else name
            key = f"[[{path}]]" if _is_list(hints[name]) else f"[{path}]"
            kind = "array of tables" if _is_list(hints[name]) else "table"
            kind += f", see [`{key}`](#{_anchor(path)})"
        else:
            kind = type_text(hints[name], unknown)
            if name in vectors:
                kind += ", one per axis"
        rows.append(
            f"| `{name}` | {_cell(kind)} | {_cell(unit)} | {_cell(_default_text(info))} | "
            f"{_cell(text)} |"
        )
    return rows


def _anchor(path: str) -> str:
    return path.replace(".", "-")


# ----------------------------------------------------------------------------- scenario


def _sections(model: type, prefix: str, unknown: list[str], level: int) -> list[str]:
    """One section per key of ``model`` that holds tables, recursively."""
    out: list[str] = []
    hints = _hints(model)
    for name in model.model_fields:
        subs = models_in(hints[name])
        if not subs:
            continue
        path = f"{prefix}.{name}" if prefix else name
        anchor = _anchor(path)
        header = f"[[{path}]]" if _is_list(hints[name]) else f"[{path}]"
        out += [f"{'#' * level} `{header}` {{#{anchor}}}", ""]
        _, text = _describe(model, name)
        if len(subs) > 1 or _kinds(subs[0]):
            out += [SECTION_INTROS.get(path, f"{text} `kind` selects one of:"), ""]
            links = [f"[`{_kinds(s)[0]}`](#{anchor}-{_kinds(s)[0]})" for s in subs if _kinds(s)]
            out += [", ".join(links), ""]
            for sub in subs:
                kinds = _kinds(sub)
                title = " / ".join(f'kind = "{k}"' for k in kinds)
                sub_anchor = f"{anchor}-{kinds[0]}" if kinds else f"{anchor}-{sub.__name__}"
                out += [f"{'#' * (level + 1)} `{title}`{_dims_note(sub)} {{#{sub_anchor}}}", ""]
                doc = _first_paragraph(sub)
                if doc:
                    out += [doc, ""]
                out += [*_fields_table(sub, unknown, path), ""]
                out += _sections(sub, path, unknown, level + 2)
        else:
            sub = subs[0]
            out += [_first_paragraph(sub) or text, "", *_fields_table(sub, unknown, path), ""]
            out += _sections(sub, path, unknown, level + 1)
    return out


def scenario_reference() -> str:
    """The Markdown of the scenario file reference, generated from the pydantic models."""
    from coopgvf.base.limits import MEMORY_BUDGET

    m = _models()
    unknown: list[str] = []
    out = ["## Top-level keys", "", *_fields_table(m.Scenario, unknown), ""]
    out += _sections(m.Scenario, "", unknown, 2)
    if unknown:
        raise TypeError(
            "docs/gen_pages.py cannot name these scenario types; add them to _known_types: "
            + ", ".join(sorted(set(unknown)))
        )
    limits = [
        f"- at most {m.MAX_AGENTS:,} agents, listed in `[[agents]]` or generated by "
        "`[ring]`;".replace(",", " "),
        f"- at most {m.MAX_OUTPUT_SAMPLES:,} output samples "
        "(`t_end / output_interval`);".replace(",", " "),
        f"- at most {MEMORY_BUDGET / 1e9:g} GB for the stored results, and separately for the "
        "target's trajectory that the compiled RK4 engine computes first (about 528 bytes "
        "per step in 2-D, 1344 in 3-D), both estimated before the run "
        "(`coopgvf.base.limits`);",
        f"- `solver.method` is one of {', '.join(f'`{x}`' for x in m.METHODS)}.",
    ]
    out += ["## Limits", "", *limits, ""]
    return "\n".join(out)


# ----------------------------------------------------------------------------- CLI

#: Help for arguments that ``build_parser()`` gives none, keyed by ``(command, dest)``. An
#: option without help that another command documents (``--set``) borrows that help. The
#: tests check that every entry still names an argument without its own help, so an entry
#: is deleted once the parser documents the argument itself.
FALLBACK_HELP: dict[tuple[str, str], str] = {}


def _usage(parser: argparse.ArgumentParser) -> str:
    formatter = argparse.HelpFormatter(parser.prog, width=88)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, "")
    return formatter.format_help().strip()


def _borrowed_help(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Help of each option string, as given by any subcommand that documents it."""
    out: dict[str, str] = {}
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for command in sub.choices.values():
        for action in command._actions:
            for option in action.option_strings:
                if action.help and option not in out:
                    out[option] = action.help
    return out


def _help(action: argparse.Action, command: str, borrowed: dict[str, str]) -> str:
    if action.help:
        return action.help
    if (command, action.dest) in FALLBACK_HELP:
        return FALLBACK_HELP[(command, action.dest)]
    for option in action.option_strings:
        if option in borrowed:
            return borrowed[option]
    return ""


def _action_row(action: argparse.Action, help_text: str) -> str | None:
    if isinstance(action, argparse._SubParsersAction | argparse._HelpAction):
        return None
    if action.option_strings:
        names = ", ".join(f"`{s}`" for s in action.option_strings)
        takes = action.nargs != 0
        if takes:
            names += f" `{action.metavar or action.dest.upper()}`"
    else:
        names = f"`{action.metavar or action.dest}`"
    if isinstance(action, argparse._VersionAction):
        default = ""
    elif action.nargs == 0:
        default = "off (flag)"
    elif isinstance(action, argparse._AppendAction):
        default = "none (repeatable)"
    elif action.default in (None, argparse.SUPPRESS):
        default = "" if not action.option_strings else "not set"
    else:
        default = f"`{action.default}`"
    if action.choices:
        choices = ", ".join(f"`{c}`" for c in action.choices)
        default = f"{default}; one of {choices}" if default else f"one of {choices}"
    kind = "required" if not action.option_strings or action.required else "option"
    if action.type is not None and getattr(action.type, "__name__", "") in ("int", "float"):
        kind += f", {action.type.__name__}"
    return f"| {names} | {kind} | {_cell(default)} | {_cell(help_text)} |"


def _actions_table(
    parser: argparse.ArgumentParser, command: str = "", borrowed: dict[str, str] | None = None
) -> list[str]:
    borrowed = borrowed or {}
    rows = [
        row
        for action in parser._actions
        if (row := _action_row(action, _help(action, command, borrowed))) is not None
    ]
    if not rows:
        return ["No arguments.", ""]
    head = ["| argument | kind | default | meaning |", "| --- | --- | --- | --- |"]
    return [*head, *rows, ""]


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:] + ("." if text and not text.endswith(".") else "")


def cli_reference() -> str:
    """The Markdown of the command-line reference, generated from ``build_parser()``."""
    from coopgvf.cli import build_parser
    from coopgvf.cli import parser as exits
    from coopgvf.cli.fly import EXIT_CODES

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    borrowed = _borrowed_help(parser)
    out = [
        "## `coopgvf`",
        "",
        parser.description or "",
        "",
        "```text",
        _usage(parser),
        "```",
        "",
        *_actions_table(parser),
        "Commands:",
        "",
        *[f"- [`{name}`](#coopgvf-{name}): {helps.get(name, '')}" for name in sub.choices],
        "",
    ]
    for name, command in sub.choices.items():
        out += [
            f"## `coopgvf {name}` {{#coopgvf-{name}}}",
            "",
            _sentence(helps.get(name) or ""),
            "",
            "```text",
            _usage(command),
            "```",
            "",
            *_actions_table(command, name, borrowed),
        ]
    codes = [
        ("0", "success"),
        (str(exits.EXIT_FAILED_RUN), "the run failed (partial results are written, marked failed)"),
        (str(exits.EXIT_ERROR), "bad input: one line `coopgvf: error: ...` on stderr"),
        (str(exits.EXIT_INTERRUPTED), "interrupted with Ctrl-C (partial results are written)"),
        (str(EXIT_CODES["degraded"]), "`fly` only: flown to the end, but received messages were "
         "refused or commands withheld (`degraded` in summary.json)"),
    ]
    out += [
        "## Exit codes",
        "",
        "| code | meaning |",
        "| --- | --- |",
        *[f"| {c} | {t} |" for c, t in codes],
        "",
    ]
    return "\n".join(out)


# ----------------------------------------------------------------------------- mkdocs hook

GENERATORS = {"scenario-reference.md": scenario_reference, "cli.md": cli_reference}


END = "<!-- end of generated content -->"


def fill(markdown: str, src: str) -> str:
    """``markdown`` of page ``src`` with its generated content anew: whatever stands between
    its marker and :data:`END` (or after the marker, when there is no end yet) is replaced by
    the generated Markdown, followed by :data:`END`."""
    marker = GENERATED[src]
    if marker not in markdown:
        raise ValueError(f"docs/{src} must contain the marker {marker} (generated content)")
    head, rest = markdown.split(marker, 1)
    tail = rest.split(END, 1)[1] if END in rest else "\n"
    return f"{head}{marker}\n\n{GENERATORS[src]().strip()}\n\n{END}{tail}"


#: The API page, whose directives come with generated blocks (docs/gen_api.py).
API_PAGE = "api.md"


def gen_api():
    """docs/gen_api.py as a module (it sits beside this hook, which mkdocs loads by path)."""
    import importlib.util
    import sys
    from pathlib import Path

    if "coopgvf_gen_api" not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            "coopgvf_gen_api", Path(__file__).resolve().with_name("gen_api.py"))
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules["coopgvf_gen_api"] = module
    return sys.modules["coopgvf_gen_api"]


def write_pages(docs: str | None = None, *, check: bool = False) -> list[str]:
    """Write the generated content into the pages of :data:`GENERATED` and :data:`API_PAGE`
    in ``docs`` (this folder by default), so that they read whole in the repository too; with
    ``check``, write nothing. Returns the pages that were (or, with ``check``, would be)
    changed."""
    from pathlib import Path

    folder = Path(docs) if docs is not None else Path(__file__).resolve().parent
    stale = []
    for src in [*GENERATED, API_PAGE]:
        page = folder / src
        text = page.read_text(encoding="utf-8")
        new = gen_api().fill_api(text) if src == API_PAGE else fill(text, src)
        if new != text:
            stale.append(src)
            if not check:
                page.write_text(new, encoding="utf-8")
    return stale


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Put the generated Markdown of a generated page in place (fresh, whatever the committed
    page holds; tests/test_generated_pages.py checks that the committed one is up to date)."""
    src = page.file.src_uri
    if src == API_PAGE:  # the directives for mkdocstrings, without the blocks for the repository
        return gen_api().site_api(markdown)
    if src not in GENERATED:
        return markdown
    try:  # the site shows the content without the markers around it
        return fill(markdown, src).replace(GENERATED[src], "").replace(END, "")
    except ValueError as err:
        from mkdocs.exceptions import PluginError

        raise PluginError(str(err)) from None


if __name__ == "__main__":  # python docs/gen_pages.py [--check]: write (or check) the pages
    import sys

    changed = write_pages(check="--check" in sys.argv[1:])
    verb = "out of date" if "--check" in sys.argv[1:] else "written"
    print(f"docs/gen_pages.py: {', '.join(changed) or 'no page'} {verb}")
    sys.exit(1 if changed and "--check" in sys.argv[1:] else 0)
