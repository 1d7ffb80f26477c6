"""A transformation given by formulas in text: :class:`ExpressionTransform`, with the exact
Jacobian and time derivative from sympy."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from coopgvf.errors import TransformError
from coopgvf.model.formula import Formula
from coopgvf.model.transforms.base import DEFAULT_MAX_CONDITION
from coopgvf.model.transforms.callable_map import CallableTransform


class ExpressionTransform(CallableTransform):
    """A transformation given by formulas, with an exact symbolic Jacobian and feedforward.

    The formulas may use the inertial coordinates ``x``, ``y`` (and ``z`` in 3-D), the time
    ``t`` and the names of the target's state (``zeta_names``, e.g. ``x_d, y_d, psi`` of a
    unicycle target). ``J``, ``dF/dzeta`` and ``dF/dt`` are differentiated by sympy.

    Examples
    --------
    A rigid motion combined with a time-varying scale ``s(t) = 1 + 0.2 sin(t)``:

    >>> tf = ExpressionTransform(
    ...     ["((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / (1 + 0.2*sin(t))",
    ...      "(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / (1 + 0.2*sin(t))"],
    ...     zeta_names=["x_d", "y_d", "psi"])
    >>> np.round(tf.forward([1.0, 0.0], [0.0, 0.0, 0.0], 0.0), 12)
    array([1., 0.])
    """

    def __init__(
        self,
        components: Sequence[str],
        zeta_names: Sequence[str] = (),
        *,
        max_condition: float = DEFAULT_MAX_CONDITION,
    ):
        dim = len(components)
        if dim not in (2, 3):
            raise TransformError(f"an expression transformation needs 2 or 3 formulas, got {dim}")
        coords = ("x", "y", "z")[:dim]
        zeta_names = tuple(zeta_names)
        clash = set(zeta_names) & (set(coords) | {"t"})
        if clash:
            raise TransformError(f"state names {sorted(clash)} clash with coordinates or t")
        variables = (*coords, *zeta_names, "t")
        self.components = tuple(Formula(c, variables) for c in components)
        self.texts = tuple(f.text for f in self.components)
        syms = self.components[0].symbols
        xs, zs, ts = syms[:dim], syms[dim : dim + len(zeta_names)], syms[-1]
        exprs = [f.expr for f in self.components]

        import sympy  # the Jacobian and the feed-forward terms are symbolic derivatives

        def compile_(e):
            return Formula.from_expr(sympy.simplify(e), variables)

        self._fwd = self.components
        self._j = [[compile_(sympy.diff(e, v)) for v in xs] for e in exprs]
        self._dz = [[compile_(sympy.diff(e, v)) for v in zs] for e in exprs]
        self._dtf = [compile_(sympy.diff(e, ts)) for e in exprs]
        super().__init__(
            self._eval_forward,
            dim,
            zeta_names,
            jacobian=self._eval_jacobian,
            dzeta=self._eval_dzeta if zeta_names else None,
            dt=self._eval_dt,
            max_condition=max_condition,
        )

    def _args(self, x, zeta, t):
        x = np.asarray(x, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        return [x[..., k] for k in range(self.dim)] + list(zeta) + [t], x.shape[:-1]

    @staticmethod
    def _table(formulas, args, shape):
        return np.array(
            [[np.broadcast_to(f(*args), shape) for f in row] for row in formulas], dtype=float
        )

    def _eval_forward(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table([self._fwd], args, shape)[0], 0, -1)

    def _eval_jacobian(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table(self._j, args, shape), (0, 1), (-2, -1))

    def _eval_dzeta(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table(self._dz, args, shape), (0, 1), (-2, -1))

    def _eval_dt(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table([self._dtf], args, shape)[0], 0, -1)

    def __repr__(self) -> str:
        return f"ExpressionTransform({list(self.texts)!r}, zeta_names={list(self.zeta_names)!r})"
