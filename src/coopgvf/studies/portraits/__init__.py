"""Field portraits: the ordinary guiding vector field of a planar path against the non-singular one.

This is the paper's Fig. 1 ("a planar curve homologous to a circle could be homologous to a line
in 3-D after stretching") made computable, plus slices of the non-singular field of any path.

The *ordinary* (2-D, non-extended) guiding vector field of a planar path given implicitly by
``phi(x, y) = 0`` is Yao et al.'s field (the paper's eq. "yao vector field" with ``n = 2``)::

    chi = E grad(phi) - k phi grad(phi),    E = [[0, -1], [1, 0]]

Because ``E grad(phi)`` is orthogonal to ``grad(phi)`` and as long, ``|chi|^2 = |grad phi|^2
(1 + k^2 phi^2)``: ``chi`` vanishes exactly at the critical points of ``phi``. For a circle,
``phi = |X - c|^2 - r^2`` and the centre ``c`` is such a *singular point*; every closed planar
path has at least one.

The *non-singular* field (docs/theory.md section 3,
:class:`coopgvf.model.field.GuidingField`) lives in
``(P X, theta)`` and never vanishes. At a fixed ``theta`` its norm over all positions is
bounded below by :func:`min_norm_bound`.

Like :mod:`coopgvf.outputs.figures.panels`, this module uses matplotlib's object API only (no
:mod:`matplotlib.pyplot`): figures are plain :class:`matplotlib.figure.Figure` objects; pass
axes of your own to draw elsewhere.

Examples
--------
>>> import numpy as np
>>> np.round(ordinary_field_circle(0.0, 0.0, radius=1.0, k=1.0), 12) + 0.0  # the centre
array([0., 0.])
>>> np.round(ordinary_field_circle(1.0, 0.0, radius=1.0, k=1.0), 12) + 0.0  # on the circle
array([0., 2.])
>>> from coopgvf.model.field import GuidingField
>>> from coopgvf.model.paths import Circle
>>> round(float(min_norm_bound(GuidingField(Circle(1.0)), 0.0)), 12)  # sqrt(1 + r^2)
1.414213562373
"""

# The sub-modules, one concept each; everything public is re-exported here, and
# ``coopgvf.studies.portraits`` stays the one import path (docs/api.md documents this package):
#   checks    PortraitError and the checks of arguments
#   style     DPI, PATH_COLOR and the colour map shared by the figures
#   ordinary  the ordinary 2-D field, implicit paths and its singular points
#   bound     the non-singular field's lower bound at a fixed theta (min_norm_bound/_point)
#   slices    path samples and the grids on which a slice of the field is evaluated
#   drawing   plot_field_slice and plot_norm_along_theta
#   figure1   the paper's Fig. 1 (plot_figure1)
#   portrait  field_portrait: the figure of a source (Fig. 1, a path kind or a scenario)
#   output    save_portrait: writing a figure to a file
# (the ``coopgvf field`` command is coopgvf.cli.field)

from __future__ import annotations

from coopgvf.studies.portraits.bound import min_norm_bound, min_norm_point
from coopgvf.studies.portraits.checks import PortraitError
from coopgvf.studies.portraits.drawing import plot_field_slice, plot_norm_along_theta
from coopgvf.studies.portraits.figure1 import plot_figure1
from coopgvf.studies.portraits.ordinary import (
    find_singular_points,
    implicit_circle,
    implicit_lemniscate,
    ordinary_field,
    ordinary_field_circle,
    singular_points_circle,
)
from coopgvf.studies.portraits.output import save_portrait
from coopgvf.studies.portraits.portrait import PATH_KINDS, field_portrait
from coopgvf.studies.portraits.slices import path_samples
from coopgvf.studies.portraits.style import DPI, PATH_COLOR

__all__ = [
    "DPI",
    "PATH_COLOR",
    "PATH_KINDS",
    "PortraitError",
    "field_portrait",
    "find_singular_points",
    "implicit_circle",
    "implicit_lemniscate",
    "min_norm_bound",
    "min_norm_point",
    "ordinary_field",
    "ordinary_field_circle",
    "path_samples",
    "plot_field_slice",
    "plot_figure1",
    "plot_norm_along_theta",
    "save_portrait",
    "singular_points_circle",
]
