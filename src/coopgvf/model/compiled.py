"""The compiled core (``coopgvf.model._core``, C): loading it, and the layout of the rows it reads.

One C header, ``_core.h``, holds the mathematics of one agent — the closed-form path, the
rigid frame, the field and its Jacobians, the rates of the built-in targets, the vehicle laws,
the consensus term — as inline functions, used by the library's entry points:

- ``coopgvf_rk4``, the fixed-step RK4 over agents (``_rk4.c``; :mod:`coopgvf.engine.compiled_rk4`),
  and
  ``coopgvf_rk4_vehicles``, the same for vehicle systems (the vehicle laws below);
- ``coopgvf_command``, the command of one agent on board (``_core.c``;
  :mod:`coopgvf.model.controller`);
- ``coopgvf_target_rate``, the rate of a unicycle or aircraft target
  (:func:`coopgvf.model.controller.target_rate`).

The numpy code (:mod:`coopgvf.model.field`, :mod:`coopgvf.model.vehicles`,
:mod:`coopgvf.model.formation`)
stays the readable reference; the tests compare the three at random states.

Every row passed to C has its layout defined once, as an enum of named offsets in
``_core.h``; the classes below mirror them (a test reads the header and compares). The
library is built by ``pip install`` (it needs a C compiler; see ``setup.py``) and loaded with
ctypes; :func:`available` says whether it was built. Without it, runs use the numpy engine and
the controller its numpy code, which compute the same numbers more slowly.

Examples
--------
>>> int(Set.BLOCKS + Block.COUNT * 2)  # where the frequency groups of a 2-D set begin
12
>>> isinstance(available(), bool)
True
"""

from __future__ import annotations

import ctypes

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "AVOID_MIRRORS",
    "IN_SLOT",
    "MIRRORS",
    "Avoid",
    "Block",
    "Coef",
    "Flag",
    "Frame2",
    "Frame3",
    "Group",
    "In",
    "Model",
    "Nbr",
    "ObstacleRow",
    "Out",
    "Set",
    "Target",
    "Vehicle",
    "available",
    "avoid_row",
    "frequency_groups",
    "library",
    "neighbour_pairs_compiled",
    "parameter_sets",
    "untyped",
]


class _Layout:
    """Named offsets (plain ints: read on every call of the hot paths)."""

    @classmethod
    def members(cls) -> dict[str, int]:
        """The names and values, as in the header without its prefix."""
        return {k: v for k, v in vars(cls).items() if k.isupper()}


class Model(_Layout):
    """Vehicle model codes (``enum cg_model``; ``VehicleModel.code``)."""

    INTEGRATOR = 0
    UNICYCLE = 1
    FIXED_WING = 2


class Set(_Layout):
    """A parameter set's scalars (``enum cg_set``); blocks of ``dim`` numbers follow."""

    G = 0
    SIGN = 1
    KC = 2
    NGROUPS = 3
    BLOCKS = 4


class Block(_Layout):
    """The blocks of a parameter set, at ``Set.BLOCKS + block * dim`` (``enum cg_block``)."""

    OFF = 0
    SLO = 1
    K = 2
    GX = 3
    COUNT = 4


class Group(_Layout):
    """A frequency group: ``W``, then ``Coef.COUNT`` numbers per coordinate (``cg_group``)."""

    W = 0
    COEF = 1


class Coef(_Layout):
    """The coefficients of one coordinate in a frequency group (``enum cg_coef``)."""

    C = 0
    S = 1
    WC = 2
    WS = 3
    COUNT = 4


class Frame2(_Layout):
    """What the field reads of a 2-D frame (``enum cg_frame2``)."""

    XD = 0
    COS = 2
    SIN = 3
    VD = 4
    W = 6
    SIZE = 7


class Frame3(_Layout):
    """What the field reads of a 3-D frame: ``C`` row-major, body rates ``W``."""

    XD = 0
    C = 3
    VD = 12
    W = 15
    SIZE = 18


class Vehicle(_Layout):
    """A vehicle's row: the code, then ``VehicleModel.row()`` (``enum cg_vehicle``)."""

    CODE = 0
    LO = 1
    HI = 2
    CONST = 3
    WMAX = 4
    KPSI = 5
    BANK = 6
    CLIMB = 7
    G0 = 8
    SIZE = 9


class Out(_Layout):
    """One agent's command (``enum cg_out``; vectors in slots of 3)."""

    SPEED = 0
    OMEGA = 1
    ROLL = 2
    CLIMB = 3
    PSI_D = 4
    THETADOT = 5
    PSID_DOT = 6
    NORM = 7
    CHI_THETA = 8
    XDOT = 9
    U = 12
    SIZE = 15


class In(_Layout):
    """The inputs of one command (``enum cg_in``; vectors in slots of :data:`IN_SLOT`).

    ``INPUTS`` holds the target's inputs at ``t``, ``t + h`` and ``t - h``, a slot each.
    """

    X = 0
    PSI = 3
    THETA = 4
    H = 5
    PITCH_LIMIT = 6
    FLAGS = 7
    ZETA = 8
    ZETADOT = 14
    ZDD = 20
    ZDS_PLUS = 26
    ZDS_MINUS = 32
    INPUTS = 38
    SIZE = 56


#: Numbers per vector slot of the :class:`In` row.
IN_SLOT = 6


class Target(_Layout):
    """How the command gets the target's rates (``enum cg_target``)."""

    RATES = 0
    STATIC = 1
    UNICYCLE = 2
    AIRCRAFT = 3


class Flag(_Layout):
    """What was measured of the target (``enum cg_flag``)."""

    ZETADOT = 1
    ZDD = 2


class Nbr(_Layout):
    """The rows of a command's neighbour array ``(ROWS, E)`` (``enum cg_nbr``)."""

    DELTA = 0
    WEIGHT = 1
    THETA = 2
    HEARD = 3
    ROWS = 4


#: The C enum of ``_core.h`` each class mirrors, with the prefix of its names there.
MIRRORS: dict[str, tuple[type[_Layout], str]] = {
    "cg_model": (Model, "CG_MODEL_"),
    "cg_set": (Set, "CG_SET_"),
    "cg_block": (Block, "CG_BLOCK_"),
    "cg_group": (Group, "CG_GROUP_"),
    "cg_coef": (Coef, "CG_COEF_"),
    "cg_frame2": (Frame2, "CG_F2_"),
    "cg_frame3": (Frame3, "CG_F3_"),
    "cg_vehicle": (Vehicle, "CG_V_"),
    "cg_out": (Out, "CG_OUT_"),
    "cg_in": (In, "CG_IN_"),
    "cg_target": (Target, "CG_TARGET_"),
    "cg_flag": (Flag, "CG_FLAG_"),
    "cg_nbr": (Nbr, "CG_NB_"),
}


class Avoid(_Layout):
    """The safety filter's parameters (``enum cg_avoid`` of ``_avoid.h``): the scalars, then
    ``NOBS`` obstacle rows of :class:`ObstacleRow` at ``OBS``."""

    SEP = 0
    GAMMA = 1
    RADIUS = 2
    LOOK = 3
    NOBS = 4
    OBS = 5


class ObstacleRow(_Layout):
    """One obstacle of :class:`Avoid` (``enum cg_obstacle``): centre (3 slots), radius, moving."""

    C = 0
    R = 3
    MOVING = 4
    SIZE = 5


#: The enums of ``_avoid.h`` (the safety filter) each class mirrors, with their prefixes.
AVOID_MIRRORS: dict[str, tuple[type[_Layout], str]] = {
    "cg_avoid": (Avoid, "CG_AV_"),
    "cg_obstacle": (ObstacleRow, "CG_OB_"),
}


def avoid_row(avoidance, dim: int) -> NDArray[np.float64]:
    """The :class:`Avoid` row of a :class:`coopgvf.model.avoidance.Avoidance`."""
    centers, radii, moving = avoidance.obstacle_rows(dim)
    row = np.zeros(Avoid.OBS + ObstacleRow.SIZE * len(radii))
    row[Avoid.SEP] = avoidance.separation
    row[Avoid.GAMMA] = avoidance.gamma
    row[Avoid.RADIUS] = avoidance.sensing_radius
    row[Avoid.LOOK] = avoidance.lookahead
    row[Avoid.NOBS] = len(radii)
    for k in range(len(radii)):
        o = Avoid.OBS + k * ObstacleRow.SIZE
        row[o + ObstacleRow.C:o + ObstacleRow.C + dim] = centers[k]
        row[o + ObstacleRow.R] = radii[k]
        row[o + ObstacleRow.MOVING] = float(moving[k])
    return row


# ----------------------------------------------------------------------------- the library

_LIBRARY: list = []  # [ctypes.CDLL or None], loaded on first use


def library() -> ctypes.CDLL | None:
    """The compiled library with its entry points typed, or None when it was not built."""
    if not _LIBRARY:
        import importlib.util

        lib = None
        try:
            spec = importlib.util.find_spec("coopgvf.model._core")
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.origin is not None:
            try:
                lib = ctypes.CDLL(spec.origin)
                i64, f64, ptr = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
                lib.coopgvf_rk4.restype = i64
                lib.coopgvf_rk4.argtypes = [i64, i64, i64, f64, ptr, ptr, i64, i64, i64, i64]
                lib.coopgvf_rk4.argtypes += [ptr] * 8
                lib.coopgvf_rk4_vehicles.restype = i64
                lib.coopgvf_rk4_vehicles.argtypes = lib.coopgvf_rk4.argtypes + [ptr] * 3 + [f64]
                lib.coopgvf_rk4_avoid.restype = i64
                lib.coopgvf_rk4_avoid.argtypes = lib.coopgvf_rk4_vehicles.argtypes + [i64,
                                                                                       ptr, ptr]
                lib.coopgvf_neighbours.restype = i64
                lib.coopgvf_neighbours.argtypes = [i64, i64, ptr, f64, ptr, ptr, i64]
                lib.coopgvf_command.restype = i64
                lib.coopgvf_command.argtypes = [i64, i64, i64, ptr, ptr, ptr, i64, ptr, ptr]
                lib.coopgvf_target_rate.restype = i64
                lib.coopgvf_target_rate.argtypes = [i64, ptr, ptr, f64, ptr]
            except (OSError, AttributeError):
                lib = None
        _LIBRARY.append(lib)
    return _LIBRARY[0]


def available() -> bool:
    """Whether the compiled core was built at install (it needs a C compiler)."""
    return library() is not None


def untyped(name: str):
    """Entry point ``name`` without argument conversion, or None when the core is not built.

    For the hot paths: called with ctypes objects made once (``ctypes.c_int64``,
    ``ctypes.c_void_p``), a call costs about 0.4 us instead of 1.5 to 2. It runs holding the
    interpreter's lock (the entry points take microseconds).
    """
    lib = library()
    if lib is None:
        return None
    fn = ctypes.PyDLL(lib._name)[name]
    fn.restype = ctypes.c_int64
    return fn


# ----------------------------------------------------------------------------- parameter sets


def frequency_groups(path) -> list[tuple[float, NDArray[np.float64]]]:
    """A :class:`~coopgvf.model.paths.TrigPath`'s sinusoids by frequency, in the kernel's layout.

    Returns ``[(W, coef (dim, 4))]``: ``coef[a] = (C, S, W C, W S)`` with ``C = sum A cos(phi)``
    and ``S = sum A sin(phi)`` over the terms ``A cos(W theta + phi)`` of coordinate ``a``
    with that frequency: :meth:`~coopgvf.model.paths.TrigPath.frequency_groups` (``C = a``,
    ``S = -b``) with the products by ``W`` the kernel reads.
    """
    out = []
    for frq, a, b in path.frequency_groups():
        coef = np.empty((path.dim, Coef.COUNT))
        coef[:, Coef.C] = a
        coef[:, Coef.S] = 0.0 - b  # -b, and +0.0 (not -0.0) where b is 0, as the sum gave
        coef[:, Coef.WC:] = frq * coef[:, :Coef.WC]
        out.append((frq, coef))
    return out


def parameter_sets(sets, dim: int) -> NDArray[np.float64]:
    """Rows of ``(field, k_c)`` pairs in the layout of :class:`Set`: one row per pair.

    Examples
    --------
    >>> from coopgvf.model.field import GuidingField
    >>> from coopgvf.model.paths import Circle
    >>> row = parameter_sets([(GuidingField(Circle(2.0), k=3.0), 0.5)], 2)[0]
    >>> float(row[Set.KC]), int(row[Set.NGROUPS]), float(row[Set.BLOCKS + Block.K * 2])
    (0.5, 1, 3.0)
    """
    grouped = [frequency_groups(fld.path) for fld, _ in sets]
    width = Group.COEF + Coef.COUNT * dim
    head = Set.BLOCKS + Block.COUNT * dim
    rows = np.zeros((len(sets), head + width * max(1, max(len(g) for g in grouped))))
    for row, (fld, k_c), groups in zip(rows, sets, grouped, strict=True):
        path = fld.path

        def block(b):
            return slice(Set.BLOCKS + b * dim, Set.BLOCKS + (b + 1) * dim)

        row[block(Block.OFF)] = path._offset
        row[block(Block.SLO)] = path._slope
        row[block(Block.K)] = fld.k
        row[block(Block.GX)] = fld.g_x
        row[Set.G], row[Set.SIGN], row[Set.KC] = fld.g, fld.sign, k_c
        row[Set.NGROUPS] = len(groups)
        for k, (frq, coef) in enumerate(groups):
            start = head + k * width
            row[start + Group.W] = frq
            row[start + Group.COEF:start + width] = coef.ravel()
    return rows


def neighbour_pairs_compiled(points, radius: float) -> NDArray[np.int64] | None:
    """:func:`coopgvf.model.avoidance.grid.neighbour_pairs` by the compiled core's grid
    (``coopgvf_neighbours``, ``_avoid.h``), or None when the core is not built."""
    lib = library()
    if lib is None:
        return None
    p = np.ascontiguousarray(points, dtype=float)
    n_pts, dim = p.shape
    ptr = np.zeros(n_pts + 1, dtype=np.int64)
    cap = 16 * n_pts + 16
    while True:
        nbr = np.zeros(cap, dtype=np.int64)
        total = lib.coopgvf_neighbours(dim, n_pts, p.ctypes.data, float(radius),
                                       ptr.ctypes.data, nbr.ctypes.data, cap)
        if total < 0:
            raise MemoryError("the compiled neighbour search ran out of memory")
        if total <= cap:
            break
        cap = int(total)
    i = np.repeat(np.arange(n_pts), np.diff(ptr))
    return np.stack([i, nbr[:total]], axis=1)
