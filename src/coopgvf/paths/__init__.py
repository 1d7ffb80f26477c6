"""Paths ``f(theta)`` in the moving frame: closed forms, formulas and splines."""

from coopgvf.paths.base import AbstractPath, finite_difference_derivative
from coopgvf.paths.expression import ExpressionPath
from coopgvf.paths.spline import SplinePath
from coopgvf.paths.trig import (
    Circle,
    Ellipse,
    FigureEight,
    Helix,
    Lemniscate,
    Line,
    Lissajous,
    Trefoil,
    TrigPath,
)

__all__ = [
    "AbstractPath",
    "Circle",
    "Ellipse",
    "ExpressionPath",
    "FigureEight",
    "Helix",
    "Lemniscate",
    "Line",
    "Lissajous",
    "SplinePath",
    "Trefoil",
    "TrigPath",
    "finite_difference_derivative",
]
