"""Paths ``f(theta)`` in the moving frame: closed forms, formulas and splines."""

from coopgvf.model.paths.base import AbstractPath, finite_difference_derivative
from coopgvf.model.paths.expression import ExpressionPath
from coopgvf.model.paths.spline import SplinePath
from coopgvf.model.paths.trig import (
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
