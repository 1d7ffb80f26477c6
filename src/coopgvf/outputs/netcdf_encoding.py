"""How ``results.nc`` stores its variables: chunks, checksums, compression and precision.

Every variable is chunked and carries an HDF5 Fletcher-32 checksum per chunk, which HDF5
verifies whenever a chunk is read: a file whose bytes changed after it was written is refused
(:func:`coopgvf.outputs.run_data.read_results`) instead of being plotted with wrong numbers.

Chunks (:func:`chunk_shape`) span up to :data:`TIME_CHUNK` output times and as many agents
(or edges) as fit in :data:`CHUNK_BYTES`, with the whole ``axis``; their sizes divide the
dimensions as evenly as possible, so the partial chunks at the ends waste little. Reading one
agent's trajectory or one instant of the swarm touches few chunks either way.

Compression (:func:`compress`): zlib level 1 with the byte shuffle, for variables of at most
:data:`COMPRESS_MAX_BYTES`. Measured on the trajectories of 10,000 agents
(``benchmarks/RESULTS.md``): shuffle + zlib keeps 75 to 83 % of the bytes of float64 samples
(58 to 80 % in float32) but writes at about 30 MB/s, ten times slower than storing them, so it
pays only on small variables (a small run, the target, the coordinates), where it costs a few
milliseconds. The faster filters (Blosc, Zstandard) are left out: a file written with them
opens only where the HDF5 library has those plugins, and ``results.nc`` must open anywhere.

Precision (:data:`PRECISIONS`): ``"float64"`` (default) stores every number as computed;
``"float32"`` stores the per-agent and per-edge time series (positions, ``theta``, errors,
field norms, the vehicles' series) in single precision, half the size, with about 7
significant digits (``theta`` of 30 rad to about 2e-6 rad). Time, the target and the edge
offsets stay in float64. Readers get float64 arrays back either way
(:meth:`coopgvf.engine.result.SimulationResult.from_xarray`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "CHUNK_BYTES",
    "COMPRESS_MAX_BYTES",
    "PRECISIONS",
    "TIME_CHUNK",
    "chunk_shape",
    "compress",
    "stored_dtype",
    "variable_encoding",
    "write_values",
]

#: Largest chunk, bytes (HDF5 reads and checks a chunk as a whole).
CHUNK_BYTES = 1 << 20
#: Most output times in one chunk.
TIME_CHUNK = 64
#: Largest variable compressed (zlib level 1 with shuffle), bytes.
COMPRESS_MAX_BYTES = 1 << 20
#: Precisions of the stored time series.
PRECISIONS = ("float64", "float32")
#: Dimensions that make a variable a time series of the swarm (stored in float32 on request).
_SWARM_DIMS = ("agent", "edge")


def _even(length: int, most: int) -> int:
    """The chunk length closest to ``most`` that splits ``length`` into equal pieces."""
    if length <= 0:
        return 1
    pieces = math.ceil(length / max(1, most))
    return math.ceil(length / pieces)


def chunk_shape(dims: tuple[str, ...], shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Chunk sizes of a variable: ``time`` in up to :data:`TIME_CHUNK`, the next dimension
    (agents, edges) filling :data:`CHUNK_BYTES`, the remaining dimensions whole.

    Examples
    --------
    >>> chunk_shape(("time", "agent", "axis"), (301, 10000, 2), 8)
    (61, 1000, 2)
    >>> chunk_shape(("time", "agent"), (3, 2), 8)
    (3, 2)
    >>> chunk_shape(("edge",), (0,), 8)
    (1,)
    """
    chunks = [max(1, n) for n in shape]
    rest = itemsize
    first = 0
    if dims and dims[0] == "time":
        chunks[0] = _even(shape[0], TIME_CHUNK)
        rest *= chunks[0]
        first = 1
    for k in range(first + 1, len(shape)):
        rest *= chunks[k]
    if first < len(shape):
        chunks[first] = _even(shape[first], max(1, CHUNK_BYTES // rest))
    return tuple(chunks)


def stored_dtype(dims: tuple[str, ...], dtype: np.dtype, precision: str = "float64") -> np.dtype:
    """The type a variable is stored in: float32 for the swarm's float time series when
    ``precision`` is ``"float32"``, else its own.

    Examples
    --------
    >>> stored_dtype(("time", "agent"), np.dtype("f8"), "float32")
    dtype('float32')
    >>> stored_dtype(("time", "axis"), np.dtype("f8"), "float32")
    dtype('float64')
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    swarm = len(dims) >= 2 and dims[0] == "time" and dims[1] in _SWARM_DIMS
    if precision == "float32" and swarm and dtype.kind == "f":
        return np.dtype("float32")
    return dtype


def compress(nbytes: int) -> bool:
    """Whether a variable of ``nbytes`` is compressed (see the module docstring)."""
    return 0 < nbytes <= COMPRESS_MAX_BYTES


def variable_encoding(
    dims: tuple[str, ...], values: np.ndarray, precision: str = "float64"
) -> tuple[np.dtype | type, dict[str, Any]]:
    """``(dtype, keyword arguments of netCDF4.Dataset.createVariable)`` for one variable.

    Strings are stored as variable-length text; every variable gets chunks and a checksum.

    Examples
    --------
    >>> kind, kw = variable_encoding(("time", "agent"), np.zeros((10, 3)), "float32")
    >>> kind, kw["chunksizes"], kw["fletcher32"], kw["compression"]
    (dtype('float32'), (10, 3), True, 'zlib')
    """
    text = values.dtype.kind in "US" or values.dtype == object
    kind: np.dtype | type = str if text else stored_dtype(dims, values.dtype, precision)
    itemsize = 8 if text else np.dtype(kind).itemsize
    kw: dict[str, Any] = {"chunksizes": chunk_shape(dims, values.shape, itemsize),
                          "fletcher32": True}
    if not text:
        kw["fill_value"] = False  # every value is written: no pre-fill pass
        if compress(values.size * itemsize):
            kw.update(compression="zlib", complevel=1, shuffle=True)
    return kind, kw


def write_values(var: Any, values: np.ndarray) -> None:
    """``var[:] = values`` in slabs of whole chunks along the first dimension.

    Each slab is converted (to the stored type, to contiguous memory) on its own, so the
    temporaries stay the size of one row of chunks, and every chunk is written whole once.
    """
    chunks = var.chunking()
    step = chunks[0] if isinstance(chunks, list) and values.ndim else 0
    if not step or values.shape[0] <= step:
        var[:] = values
        return
    for start in range(0, values.shape[0], step):
        var[start : start + step] = values[start : start + step]
