"""The local East-North-Up frame ``{I}`` at a geodetic origin (WGS84), by :mod:`pymap3d`.

``{I}`` has ``x`` east, ``y`` north and ``z`` up, its origin at ``[origin] latitude,
longitude, altitude``. **Altitudes are heights above the WGS84 ellipsoid** (ellipsoidal, not
above mean sea level): JSBSim's sea level is its WGS84 ellipsoid (it has no geoid), so its
``position/h-sl-meters`` is this height (to a few millimetres), and a height above mean sea
level from a map differs from it by the local geoid undulation (about +50 m in central Europe),
which is not modelled. Every conversion goes through ECEF with pymap3d; there is no
flat-earth approximation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError

__all__ = ["LocalFrame"]

_WGS84 = pymap3d.Ellipsoid.from_name("wgs84")


@dataclass(frozen=True)
class LocalFrame:
    """The ENU frame at ``(latitude, longitude, altitude)`` (degrees, degrees, metres above
    the WGS84 ellipsoid).

    Examples
    --------
    >>> frame = LocalFrame(47.0, 8.0, 500.0)
    >>> lat, lon, alt = frame.to_geodetic([1000.0, 2000.0, 100.0])
    >>> x, y, z = frame.to_enu(lat, lon, alt)
    >>> round(float(x), 6), round(float(y), 6), round(float(z), 6)
    (1000.0, 2000.0, 100.0)
    """

    latitude: float
    longitude: float
    altitude: float = 0.0

    def __post_init__(self) -> None:
        for name, value, lo, hi in (("latitude", self.latitude, -90.0, 90.0),
                                    ("longitude", self.longitude, -180.0, 360.0),
                                    ("altitude", self.altitude, -1e4, 1e5)):
            v = float(value)
            if not math.isfinite(v) or not lo <= v <= hi:
                raise CoopGVFError(
                    f"origin.{name}: must be a number in [{lo:g}, {hi:g}], got {value!r}"
                )
        if abs(float(self.latitude)) > 89.0:
            raise CoopGVFError(
                f"origin.latitude: must be within 89 degrees of the equator (the local frame "
                f"and the course are ill-defined at a pole), got {self.latitude!r}"
            )

    def to_geodetic(self, enu: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """``(latitude, longitude, altitude)`` (deg, deg, m above the ellipsoid) of ENU
        points ``(..., 3)``."""
        p = np.asarray(enu, dtype=float)
        return pymap3d.enu2geodetic(p[..., 0], p[..., 1], p[..., 2], self.latitude,
                                    self.longitude, self.altitude, ell=_WGS84)

    def to_enu(self, latitude: ArrayLike, longitude: ArrayLike,
               altitude: ArrayLike) -> NDArray[np.float64]:
        """ENU coordinates ``(..., 3)`` of geodetic points."""
        e, n, u = pymap3d.geodetic2enu(latitude, longitude, altitude, self.latitude,
                                       self.longitude, self.altitude, ell=_WGS84)
        return np.stack([np.asarray(e, dtype=float), np.asarray(n, dtype=float),
                         np.asarray(u, dtype=float)], axis=-1)

    @cached_property
    def _ecef(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The origin in ECEF and the rotation ECEF -> ENU, both from pymap3d (ECEF to ENU
        is this rotation of the offset from the origin: pymap3d's ``ecef2enu`` is
        ``uvw2enu(x - x0, ...)``)."""
        x0 = np.array(pymap3d.geodetic2ecef(self.latitude, self.longitude, self.altitude,
                                            ell=_WGS84), dtype=float)
        eye = np.eye(3)
        rot = np.array(pymap3d.uvw2enu(eye[0], eye[1], eye[2], self.latitude,
                                       self.longitude), dtype=float)
        return x0, rot

    def ecef_to_enu(self, ecef: ArrayLike) -> NDArray[np.float64]:
        """ENU coordinates ``(..., 3)`` of ECEF points ``(..., 3)`` (m)."""
        x0, rot = self._ecef
        return (np.asarray(ecef, dtype=float) - x0) @ rot.T

    def ecef_vector_to_enu(self, vector: ArrayLike) -> NDArray[np.float64]:
        """``{I}`` components ``(..., 3)`` of vectors given in ECEF axes (e.g. a velocity)."""
        return np.asarray(vector, dtype=float) @ self._ecef[1].T

    def local_to_enu_vector(self, lat: float, lon: float, east: float, north: float,
                            up: float) -> NDArray[np.float64]:
        """A vector given in the local ENU axes at ``(lat, lon)`` (e.g. an aircraft's
        velocity) as components in ``{I}``: the axes differ by the earth's curvature between
        the two points, about 1.6e-4 rad per kilometre."""
        x, y, z = pymap3d.enu2uvw(east, north, up, lat, lon)
        return np.array(pymap3d.uvw2enu(x, y, z, self.latitude, self.longitude), dtype=float)

    def enu_to_local_vector(self, lat: float, lon: float,
                            vector: ArrayLike) -> NDArray[np.float64]:
        """The inverse of :meth:`local_to_enu_vector`: ``{I}`` components to the local ENU
        axes at ``(lat, lon)``."""
        v = np.asarray(vector, dtype=float)
        x, y, z = pymap3d.enu2uvw(v[0], v[1], v[2], self.latitude, self.longitude)
        return np.array(pymap3d.uvw2enu(x, y, z, lat, lon), dtype=float)
