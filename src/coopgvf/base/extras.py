"""The optional parts of coopgvf and the extra that installs each (pyproject.toml).

The base install runs, draws and saves a simulation (the paper's cases); the commands that
need more say in one line which extra to install when its package is missing:

========== ===================================== ============================================
extra      packages                              for
========== ===================================== ============================================
flight     jsbsim, pymavlink, pymap3d            JSBSim aircraft, ``fly``, ``sitl``, MAVLink
sweep      dask[distributed]                     ``sweep`` (a Dask cluster)
video      imageio-ffmpeg                        ``animate`` to MP4
export     rosbags                               ``export`` (MCAP of ROS 2 messages)
view       plotly                                ``view`` (plotly.js, put inside the page)
live       foxglove-sdk                          ``fly`` / ``sitl --foxglove`` (live stream)
docs       mkdocs, mkdocstrings[python]          ``make docs`` (the site)
test       all of the above and the test tools   ``make test``
========== ===================================== ============================================

Examples
--------
>>> missing_extra(ModuleNotFoundError("No module named 'jsbsim'", name="jsbsim"))
"coopgvf: this needs jsbsim, which is not installed: pip install 'coopgvf[flight]'"
>>> missing_extra(ModuleNotFoundError("No module named 'numpy'", name="numpy")) is None
True
"""

from __future__ import annotations

__all__ = ["EXTRAS", "missing_extra"]

#: The top-level module of each optional package, and the extra that installs it.
EXTRAS = {
    "jsbsim": "flight",
    "pymavlink": "flight",
    "pymap3d": "flight",
    "dask": "sweep",
    "distributed": "sweep",
    "imageio_ffmpeg": "video",
    "rosbags": "export",
    "plotly": "view",
    "foxglove": "live",
    "mkdocs": "docs",
    "mkdocstrings": "docs",
}


def missing_extra(err: ImportError) -> str | None:
    """The one line telling which extra installs the module whose import failed with
    ``err``, or None when that module is not one of :data:`EXTRAS`."""
    name = (err.name or "").split(".")[0]
    extra = EXTRAS.get(name)
    if extra is None:
        return None
    return f"coopgvf: this needs {name}, which is not installed: pip install 'coopgvf[{extra}]'"
