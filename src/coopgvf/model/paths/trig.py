"""Closed-form paths built from sums of cosines plus a linear term.

Every named path here is a :class:`TrigPath`: component ``i`` is

    f_i(theta) = c_i + m_i theta + sum_k A_ik cos(w_ik theta + p_ik)

so that derivatives of every order are exact:
``d^n/dtheta^n A cos(w theta + p) = A w^n cos(w theta + p + n pi/2)``.
"""

from __future__ import annotations

from fractions import Fraction
from math import gcd, lcm

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import PathError
from coopgvf.model.paths.base import AbstractPath, check_order

__all__ = [
    "Circle",
    "Ellipse",
    "FigureEight",
    "Helix",
    "Lemniscate",
    "Line",
    "Lissajous",
    "Trefoil",
    "TrigPath",
]

_HALF_PI = np.pi / 2


def _vector(value, name: str, dim: int | None = None) -> NDArray[np.float64]:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim):
        want = f"{dim} numbers" if dim is not None else "a vector"
        raise PathError(f"{name} must be {want}, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise PathError(f"{name} must be finite, got {value!r}")
    return arr


def _positive(value, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise PathError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _common_period(frequencies: NDArray[np.float64]) -> float | None:
    """Smallest T > 0 with w T in 2 pi Z for every non-zero w, when the ratios are rational."""
    nonzero = [abs(w) for w in frequencies.ravel() if w != 0]
    if not nonzero:
        return None
    fracs = [Fraction(w).limit_denominator(1000) for w in nonzero]
    if any(abs(float(f) - w) > 1e-12 * max(1.0, w) for f, w in zip(fracs, nonzero, strict=True)):
        return None
    # gcd of fractions: gcd(numerators) / lcm(denominators)
    num = 0
    den = 1
    for f in fracs:
        num = gcd(num, f.numerator)
        den = lcm(den, f.denominator)
    return 2 * np.pi * den / num


class TrigPath(AbstractPath):
    """``f_i = offset_i + slope_i theta + sum_k amplitude_ik cos(frequency_ik theta + phase_ik)``.

    Parameters
    ----------
    offset : array_like, shape (n,)
        Constant term ``c``.
    slope : array_like, shape (n,)
        Linear term ``m`` (non-zero makes the path open).
    amplitude, frequency, phase : array_like, shape (n, K)
        The cosine terms; pad unused terms with amplitude 0.

    Examples
    --------
    >>> import numpy as np
    >>> p = TrigPath([0, 0], [0, 0], [[1.0], [1.0]], [[1.0], [1.0]], [[0.0], [-np.pi / 2]])
    >>> np.round(p.evaluate(np.pi / 2), 12)  # the unit circle
    array([0., 1.])
    """

    def __init__(self, offset, slope, amplitude, frequency, phase):
        self._offset = _vector(offset, "offset")
        self.dim = int(self._offset.shape[0])
        self._slope = _vector(slope, "slope", self.dim)
        shape = np.shape(amplitude)
        arrays = []
        for name, value in (("amplitude", amplitude), ("frequency", frequency), ("phase", phase)):
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 2 or arr.shape[0] != self.dim or np.shape(value) != shape:
                raise PathError(
                    f"{name} must have shape ({self.dim}, K) like amplitude, got {np.shape(value)}"
                )
            if not np.all(np.isfinite(arr)):
                raise PathError(f"{name} must be finite, got {value!r}")
            arrays.append(arr)
        self._amp, self._freq, self._phase = arrays
        if not (np.any(self._slope != 0) or np.any(self._amp * self._freq != 0)):
            raise PathError(
                "every amplitude (or its frequency) and the slope are zero, so the path is a "
                "single point; give a non-zero amplitude and frequency"
            )
        active = self._amp != 0
        self.period = (
            None if np.any(self._slope != 0) else _common_period(self._freq[active])
        )
        self._groups = self.frequency_groups()

    def frequency_groups(self) -> list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]:
        """The cosine terms gathered by frequency: ``[(w, a (n,), b (n,))]``.

        ``sum_k A_ik cos(w theta + p_ik) = a_i cos(w theta) + b_i sin(w theta)`` with
        ``a_i = sum A cos(p)``, ``b_i = -sum A sin(p)`` over the terms of frequency ``w``
        (terms with amplitude 0 are left out), so that one cosine and one sine per frequency
        give the path and all its derivatives.

        Examples
        --------
        >>> [(w, a.round(12).tolist(), b.round(12).tolist())
        ...  for w, a, b in Ellipse(2.0, 1.0).frequency_groups()]
        [(1.0, [2.0, 0.0], [0.0, 1.0])]
        """
        groups: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for i in range(self.dim):
            for amp, frq, pha in zip(self._amp[i], self._freq[i], self._phase[i], strict=True):
                if amp == 0.0:
                    continue
                a, b = groups.setdefault(float(frq), (np.zeros(self.dim), np.zeros(self.dim)))
                a[i] += amp * np.cos(pha)
                b[i] -= amp * np.sin(pha)
        return [(w, a, b) for w, (a, b) in groups.items()]

    def _orders(self, theta: ArrayLike, order: int) -> list[NDArray[np.float64]]:
        """``[f, f', ..., f^(order)]``: one cosine and one sine per frequency, component by
        component on arrays the shape of ``theta`` (no ``(..., n, K)`` temporaries)."""
        theta = np.asarray(theta, dtype=float)
        outs = [np.zeros(theta.shape + (self.dim,)) for _ in range(order + 1)]
        for i in range(self.dim):
            outs[0][..., i] = self._offset[i] + self._slope[i] * theta
            if order >= 1:
                outs[1][..., i] = self._slope[i]
        buf = np.empty(theta.shape)
        cos, sin = np.empty(theta.shape), np.empty(theta.shape)
        for w, a, b in self._groups:
            if w == 0.0:  # constant terms: A cos(p)
                outs[0] += a
                continue
            np.multiply(theta, w, out=buf)
            np.cos(buf, out=cos)
            np.sin(buf, out=sin)
            for out in outs:  # d/dtheta (a cos + b sin) = w b cos - w a sin
                for i in range(self.dim):
                    for coef, wave in ((a[i], cos), (b[i], sin)):
                        if coef != 0.0:
                            np.multiply(wave, coef, out=buf)
                            out[..., i] += buf
                a, b = w * b, -w * a
        return outs

    def evaluate(self, theta: ArrayLike) -> NDArray[np.float64]:
        return self._orders(theta, 0)[0]

    def derivative(self, theta: ArrayLike, order: int = 1) -> NDArray[np.float64]:
        order = check_order(order)
        return self._orders(theta, order)[order]

    def evaluate_with_derivatives(
        self, theta: ArrayLike, order: int = 1
    ) -> tuple[NDArray[np.float64], ...]:
        return tuple(self._orders(theta, check_order(order)))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim})"


class Line(TrigPath):
    """Straight line ``f(theta) = point + theta * direction`` (open, any dimension).

    Examples
    --------
    >>> Line([0, 0], [1, 0]).evaluate(2.0)
    array([2., 0.])
    """

    def __init__(self, point, direction):
        point = _vector(point, "point")
        direction = _vector(direction, "direction", point.shape[0])
        if not np.any(direction):
            raise PathError("direction of a line must be non-zero, got all zeros")
        n = point.shape[0]
        super().__init__(point, direction, np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, 1)))
        self.point, self.direction = point, direction

    def __repr__(self) -> str:
        return f"Line(point={self.point.tolist()}, direction={self.direction.tolist()})"


class Lissajous(TrigPath):
    """Lissajous curve ``f_i = offset_i + amplitude_i cos(frequency_i theta + phase_i)``.

    Any dimension. The paper's 3-D path ``(2 cos theta, sin theta, cos(theta/2))`` is
    ``Lissajous([2, 1, 1], [1, 1, 0.5], [0, -pi/2, 0])`` (see :meth:`paper_3d`).

    Examples
    --------
    >>> p = Lissajous.paper_3d()
    >>> p.dim, round(p.period / np.pi, 12)
    (3, 4.0)
    """

    def __init__(self, amplitude, frequency, phase=None, offset=None):
        amp = _vector(amplitude, "amplitude")
        n = amp.shape[0]
        freq = _vector(frequency, "frequency", n)
        ph = np.zeros(n) if phase is None else _vector(phase, "phase", n)
        off = np.zeros(n) if offset is None else _vector(offset, "offset", n)
        super().__init__(off, np.zeros(n), amp[:, None], freq[:, None], ph[:, None])
        self.amplitude, self.frequency, self.phase, self.offset = amp, freq, ph, off

    @classmethod
    def paper_3d(cls) -> Lissajous:
        """The path of the paper's Simulation 2: ``(2 cos theta, sin theta, cos(theta/2))``."""
        return cls([2.0, 1.0, 1.0], [1.0, 1.0, 0.5], [0.0, -_HALF_PI, 0.0])

    def __repr__(self) -> str:
        return (
            f"Lissajous(amplitude={self.amplitude.tolist()}, frequency={self.frequency.tolist()}, "
            f"phase={self.phase.tolist()}, offset={self.offset.tolist()})"
        )


class Ellipse(Lissajous):
    """Ellipse ``(a cos theta, b sin theta) + center`` in the plane, period ``2 pi``.

    The paper's Simulation 1 uses ``Ellipse(2, 1)``.

    Examples
    --------
    >>> np.round(Ellipse(2.0, 1.0).evaluate([0.0, np.pi / 2]), 12)
    array([[2., 0.],
           [0., 1.]])
    """

    def __init__(self, a: float, b: float, center=(0.0, 0.0)):
        a, b = _positive(a, "a"), _positive(b, "b")
        super().__init__([a, b], [1.0, 1.0], [0.0, -_HALF_PI], _vector(center, "center", 2))
        self.a, self.b, self.center = a, b, self.offset

    def __repr__(self) -> str:
        return f"Ellipse(a={self.a}, b={self.b}, center={self.center.tolist()})"


class Circle(Ellipse):
    """Circle of radius ``radius`` about ``center``: ``(r cos theta, r sin theta) + center``.

    Examples
    --------
    >>> np.round(Circle(2.0).evaluate(np.pi), 12)
    array([-2.,  0.])
    """

    def __init__(self, radius: float, center=(0.0, 0.0)):
        radius = _positive(radius, "radius")
        super().__init__(radius, radius, center)
        self.radius = radius

    def __repr__(self) -> str:
        return f"Circle(radius={self.radius}, center={self.center.tolist()})"


class Trefoil(TrigPath):
    """Trefoil knot, ``scale * (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t)``, period ``2 pi``.

    With ``dim=2`` the planar projection (first two components), which crosses itself three
    times: a path whose ordinary guiding vector field must have singular points.

    Examples
    --------
    >>> Trefoil().dim, Trefoil(dim=2).dim
    (3, 2)
    """

    def __init__(self, scale: float = 1.0, dim: int = 3):
        scale = _positive(scale, "scale")
        if dim not in (2, 3):
            raise PathError(f"dim of a trefoil must be 2 or 3, got {dim!r}")
        amp = scale * np.array([[1.0, 2.0], [1.0, -2.0], [-1.0, 0.0]])
        freq = np.array([[1.0, 2.0], [1.0, 2.0], [3.0, 0.0]])
        phase = np.array([[-_HALF_PI, -_HALF_PI], [0.0, 0.0], [-_HALF_PI, 0.0]])
        super().__init__(np.zeros(dim), np.zeros(dim), amp[:dim], freq[:dim], phase[:dim])
        self.scale = scale

    def __repr__(self) -> str:
        return f"Trefoil(scale={self.scale}, dim={self.dim})"


class Lemniscate(TrigPath):
    """Figure-eight (lemniscate of Gerono) ``(a cos theta, b sin theta cos theta)``.

    It crosses itself at the origin, period ``2 pi``.

    Examples
    --------
    >>> np.round(Lemniscate(2.0, 2.0).evaluate(np.pi / 4), 6)
    array([1.414214, 1.      ])
    """

    def __init__(self, a: float = 1.0, b: float = 1.0):
        a, b = _positive(a, "a"), _positive(b, "b")
        # b sin t cos t = (b / 2) cos(2t - pi/2)
        super().__init__(
            np.zeros(2),
            np.zeros(2),
            [[a], [b / 2]],
            [[1.0], [2.0]],
            [[0.0], [-_HALF_PI]],
        )
        self.a, self.b = a, b

    def __repr__(self) -> str:
        return f"{type(self).__name__}(a={self.a}, b={self.b})"


FigureEight = Lemniscate


class Helix(TrigPath):
    """Helix ``(r cos theta, r sin theta, pitch * theta / (2 pi))`` about the z axis (open).

    ``pitch`` is the rise per turn.

    Examples
    --------
    >>> np.round(Helix(1.0, 2.0).evaluate(2 * np.pi), 12) + 0.0
    array([1., 0., 2.])
    """

    def __init__(self, radius: float = 1.0, pitch: float = 1.0):
        radius = _positive(radius, "radius")
        pitch = float(pitch)
        if not np.isfinite(pitch):
            raise PathError(f"pitch must be finite, got {pitch!r}")
        super().__init__(
            np.zeros(3),
            [0.0, 0.0, pitch / (2 * np.pi)],
            [[radius], [radius], [0.0]],
            [[1.0], [1.0], [0.0]],
            [[0.0], [-_HALF_PI], [0.0]],
        )
        self.radius, self.pitch = radius, pitch

    def __repr__(self) -> str:
        return f"Helix(radius={self.radius}, pitch={self.pitch})"
