"""Outputs that scale: derived quantities in blocks, the results file's encoding and checksums,
the float32 option, and a summary.json bounded in size for any number of agents."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from coopgvf.engine.derived import blocks, edge_error_series, field_series
from coopgvf.model.field import GuidingField
from coopgvf.model.formation import Formation
from coopgvf.model.paths import TrigPath
from coopgvf.model.rotations import body_to_inertial_zyx
from coopgvf.model.transforms import CallableTransform, Rigid2D, Rigid3D

# swarm runs through the command line and hypothesis over derived quantities
pytestmark = pytest.mark.slow

# -- derived quantities against a straightforward reference ---------------------------------


def reference_trig(path: TrigPath, theta, order: int):
    """The closed form term by term on full ``(..., n, K)`` arrays (the formula of the docs)."""
    arg = theta[..., None, None] * path._freq + (path._phase + order * np.pi / 2)
    terms = np.sum(path._amp * path._freq**order * np.cos(arg), axis=-1)
    if order == 0:
        return path._offset + path._slope * theta[..., None] + terms
    return terms + (path._slope if order == 1 else 0.0)


def reference_derived(field: GuidingField, kind: str, t, zeta, x, theta):
    """Positions in {P}, path errors and field norms, time by time and agent by agent."""
    n_t = x.shape[0]
    x_p = np.empty_like(x)
    for k in range(n_t):
        if kind == "rigid2d":
            c, s = np.cos(zeta[k, 2]), np.sin(zeta[k, 2])
            rot = np.array([[c, -s], [s, c]])
            x_p[k] = (x[k] - zeta[k, :2]) @ rot
        elif kind == "rigid3d":
            x_p[k] = (x[k] - zeta[k, :3]) @ body_to_inertial_zyx(zeta[k, 3:])
        else:
            x_p[k] = x[k] * (1.0 + 0.1 * t[k])
    f = reference_trig(field.path, theta, 0)
    d1 = reference_trig(field.path, theta, 1)
    phi = x_p - f
    err = np.sqrt(np.sum(phi**2, axis=-1))
    chi_x = field.sign * d1 - field.g_x * field.k * phi
    chi_t = field.sign + field.g * np.sum(field.k * phi * d1, axis=-1)
    norm = np.sqrt(np.sum(chi_x**2, axis=-1) + chi_t**2)
    return x_p, err, norm


def _close(a, b, scale) -> None:
    """Equal to 1e-12 relative, or to 1e-12 of the magnitudes involved (round-off near 0)."""
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


@st.composite
def derived_cases(draw):
    n = draw(st.sampled_from([2, 3]))
    n_terms = draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    amp = rng.uniform(-3, 3, (n, n_terms)) * (rng.random((n, n_terms)) > 0.2)
    freq = rng.choice([0.0, 0.5, 1.0, 2.0, 3.0, 1.7], (n, n_terms))
    offset = rng.uniform(-1, 1, n)
    slope = rng.uniform(-1, 1, n) * (rng.random(n) > 0.5)
    assume(np.any(slope) or np.any(amp * freq != 0))  # a single point is refused (not a path)
    path = TrigPath(offset, slope, amp, freq, rng.uniform(-np.pi, np.pi, (n, n_terms)))
    field = GuidingField(path, k=rng.uniform(0.2, 3, n), g=rng.uniform(0.1, 2),
                         g_x=rng.uniform(0.5, 2, n), direction=int(rng.choice([-1, 1])))
    kind = draw(st.sampled_from(["rigid", "callable"]))
    kind = f"rigid{n}d" if kind == "rigid" else kind
    n_t, n_agents = draw(st.integers(1, 9)), draw(st.integers(1, 40))
    t = np.sort(rng.uniform(0, 30, n_t))
    m = 3 if n == 2 else 6
    zeta = rng.uniform(-5, 5, (n_t, m))
    x = rng.uniform(-10, 10, (n_t, n_agents, n))
    theta = rng.uniform(-50, 50, (n_t, n_agents))
    block = draw(st.sampled_from([1, 3, 7, 16, 1 << 14]))
    return field, kind, t, zeta, x, theta, block


def _transform(kind: str, n: int):
    if kind == "rigid2d":
        return Rigid2D()
    if kind == "rigid3d":
        return Rigid3D()
    return CallableTransform(lambda x, z, t: x * (1.0 + 0.1 * t), dim=n,
                             zeta_names=[f"z{i}" for i in range(3 if n == 2 else 6)])


@settings(max_examples=60, deadline=None)
@given(derived_cases())
def test_blocked_derived_quantities_equal_the_reference(case):
    field, kind, t, zeta, x, theta, block = case
    x_p, err, norm = field_series(field, _transform(kind, x.shape[-1]), t, zeta, x, theta,
                                  block=block)
    ref_xp, ref_err, ref_norm = reference_derived(field, kind, t, zeta, x, theta)
    scale = 1.0 + np.max(np.abs(x)) + np.max(np.abs(zeta)) + np.sum(np.abs(field.path._amp))
    _close(x_p, ref_xp, scale)
    _close(err, ref_err, scale)
    _close(norm, ref_norm, scale * (1 + np.max(field.k)) * (1 + np.max(np.abs(field.path._freq))))


@settings(max_examples=40, deadline=None)
@given(derived_cases())
def test_closed_form_path_equals_the_term_by_term_formula(case):
    path, theta = case[0].path, case[5]
    scale = 1.0 + np.sum(np.abs(path._amp)) + np.max(np.abs(path._offset))
    for order in range(4):
        w = 1.0 + np.max(np.abs(path._freq)) ** order
        _close(path.derivative(theta, order), reference_trig(path, theta, order),
               scale * w * (1 + np.max(np.abs(theta))))
    together = path.evaluate_with_derivatives(theta, 2)
    for order, value in enumerate(together):  # the same numbers as one order at a time
        np.testing.assert_array_equal(value, path.derivative(theta, order))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.integers(2, 30), st.sampled_from([1, 2, 5, 64]),
       st.integers(0, 2**32 - 1))
def test_blocked_edge_errors_equal_the_reference(n_t, n_agents, block, seed):
    rng = np.random.default_rng(seed)
    order = rng.permutation(n_agents) + 1  # a random spanning chain, then random chords
    chosen = [(int(order[k]), int(order[k + 1])) for k in range(n_agents - 1)]
    for i, j in rng.integers(1, n_agents + 1, (5, 2)).tolist():
        if i != j and (i, j) not in chosen and (j, i) not in chosen:
            chosen.append((i, j))
    potential = rng.uniform(-1, 1, n_agents)  # offsets that add up to 0 around any cycle
    form = Formation(n_agents, chosen, [potential[i - 1] - potential[j - 1] for i, j in chosen])
    theta = rng.uniform(-20, 20, (n_t, n_agents))
    ref = np.array([[theta[k, i - 1] - theta[k, j - 1] - d
                     for (i, j), d in zip(chosen, form.offsets, strict=True)]
                    for k in range(n_t)])
    np.testing.assert_array_equal(edge_error_series(form, theta, block=block), ref)


def test_threads_handle_floating_point_errors_as_the_caller(monkeypatch):
    """Overflow in the workers is ignored when the caller ignores it, raised when it raises."""
    monkeypatch.setenv("COOPGVF_THREADS", "2")
    field = GuidingField(TrigPath([0.0, 0.0], [0.0, 0.0], [[1.0], [1.0]], [[1.0], [1.0]],
                                  [[0.0], [-np.pi / 2]]))
    n_t, n_agents = 40, 4000  # enough agent-samples for two threads
    x = np.full((n_t, n_agents, 2), 1e200)
    args = (field, Rigid2D(), np.zeros(n_t), np.zeros((n_t, 3)), x, np.zeros((n_t, n_agents)))
    with np.errstate(all="ignore"):
        _, err, _ = field_series(*args)
    assert np.all(np.isinf(err))
    with np.errstate(over="raise"), pytest.raises(FloatingPointError):
        field_series(*args)


@given(st.integers(0, 50), st.integers(0, 50), st.integers(1, 100))
def test_blocks_cover_every_entry_once(n_t, n, size):
    seen = np.zeros((n_t, n), dtype=int)
    for rows, cols in blocks(n_t, n, size):
        assert (rows.stop - rows.start) * (cols.stop - cols.start) <= size
        seen[rows, cols] += 1
    assert np.all(seen == 1)


def test_build_result_uses_the_blocks_and_threads_give_the_same_numbers(monkeypatch):
    """A run large enough for several threads equals the one-thread computation exactly."""
    from coopgvf.engine.simulate import simulate
    from coopgvf.scenario import load_scenario

    sc = load_scenario("ring-2d", ["ring.agents=400", "t_end=4", "solver.method=rk4",
                                   "solver.step=0.01", "solver.output_interval=0.01"])
    monkeypatch.setenv("COOPGVF_THREADS", "3")
    many = simulate(sc.build_system(), **sc.simulate_kwargs())
    monkeypatch.setenv("COOPGVF_THREADS", "1")
    one = simulate(sc.build_system(), **sc.simulate_kwargs())
    for name in ("position_moving", "path_error", "field_norm", "coordination_error"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))
    sys_ = sc.build_system()
    zeta, x, theta = sys_.split(np.concatenate(
        [many.target_state, many.position.reshape(len(many.t), -1), many.theta], axis=1))
    ref_xp, ref_err, ref_norm = reference_derived(sys_.field, "rigid2d", many.t, zeta, x, theta)
    _close(many.position_moving, ref_xp, 10.0)
    _close(many.path_error, ref_err, 10.0)
    _close(many.field_norm, ref_norm, 10.0)


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])


# -- the results file: chunks, checksums, compression, precision ----------------------------

import json  # noqa: E402
from pathlib import Path  # noqa: E402

import netCDF4  # noqa: E402
import xarray as xr  # noqa: E402

from coopgvf.base.output_folder import MANIFEST_NAME  # noqa: E402
from coopgvf.cli import main  # noqa: E402
from coopgvf.engine.result import SimulationResult  # noqa: E402
from coopgvf.outputs.netcdf_encoding import CHUNK_BYTES, COMPRESS_MAX_BYTES, chunk_shape  # noqa: E402
from coopgvf.outputs.run_data import read_results  # noqa: E402

#: 300 agents sampled every step for 5 s: positions of 2.4 MB, stored uncompressed
SWARM = ["--set", "ring.agents=300", "--set", "t_end=5", "--set", "solver.method=rk4",
         "--set", "solver.step=0.01", "--set", "solver.output_interval=0.01"]


def run_swarm(out: Path, *more: str) -> Path:
    assert main(["run", "ring-2d", *SWARM, *more, "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    return out


@pytest.fixture(scope="module")
def swarm64(tmp_path_factory) -> Path:
    return run_swarm(tmp_path_factory.mktemp("swarm") / "f64")


@pytest.fixture(scope="module")
def swarm32(tmp_path_factory) -> Path:
    return run_swarm(tmp_path_factory.mktemp("swarm") / "f32",
                     "--set", "solver.output_precision=float32")


def test_every_variable_is_chunked_with_a_checksum(swarm64):
    with netCDF4.Dataset(swarm64 / "results.nc") as nc:
        assert len(nc.variables) >= 15
        for name, var in nc.variables.items():
            filters = var.filters()
            assert filters["fletcher32"], name
            chunks = var.chunking()
            assert chunks != "contiguous", name
            itemsize = 8 if var.dtype is str else var.dtype.itemsize
            assert np.prod(chunks) * itemsize <= CHUNK_BYTES, name
            nbytes = var.size * itemsize
            if var.dtype is not str:  # compressed (zlib 1, shuffle) exactly when small
                assert filters["zlib"] == (nbytes <= COMPRESS_MAX_BYTES), name
                assert filters["shuffle"] == filters["zlib"], name
                assert filters["complevel"] == (1 if filters["zlib"] else 0), name
        assert nc["position"].chunking() == list(chunk_shape(("time", "agent", "axis"),
                                                              (501, 300, 2), 8))
        assert nc["position"].chunking()[0] < 501  # split along time and agents
        assert not nc["position"].filters()["zlib"] and nc["time"].filters()["zlib"]
    with xr.open_dataset(swarm64 / "results.nc") as ds:  # xarray's own choice of engine
        assert ds["position"].shape == (501, 300, 2)
        assert ds["position"].dtype == np.float64


@given(st.lists(st.integers(0, 3000), min_size=1, max_size=3),
       st.sampled_from([4, 8]))
def test_chunks_are_bounded_and_split_evenly(shape, itemsize):
    dims = ("time", "agent", "axis")[: len(shape)]
    chunks = chunk_shape(dims, tuple(shape), itemsize)
    assert all(c >= 1 for c in chunks)
    assert all(c <= max(1, n) for c, n in zip(chunks, shape, strict=True))
    if len(shape) > 1:  # at most CHUNK_BYTES, unless one agent alone is larger
        one_agent = itemsize * chunks[0] * int(np.prod(chunks[2:]))
        assert np.prod(chunks) * itemsize <= max(CHUNK_BYTES, one_agent)
    for c, n in zip(chunks, shape, strict=True):  # pieces differ by less than one piece
        if n:
            pieces = -(-n // c)
            assert pieces * c - n < c


def test_float32_option_halves_the_file_and_reads_back_as_float64(swarm64, swarm32, capsys):
    big = (swarm64 / "results.nc").stat().st_size
    small = (swarm32 / "results.nc").stat().st_size
    assert 0.3 < small / big < 0.55  # half, and the smaller variables compress better
    with netCDF4.Dataset(swarm32 / "results.nc") as nc:
        for name in ("position", "position_moving", "theta", "path_error",
                     "coordination_error", "field_norm"):
            assert nc[name].dtype == np.float32, name
        for name in ("time", "target_position", "target_attitude", "edge_offset"):
            assert nc[name].dtype == np.float64, name
    a = SimulationResult.from_xarray(read_results(swarm64))
    b = SimulationResult.from_xarray(read_results(swarm32))
    for name in ("position", "position_moving", "theta", "path_error", "coordination_error",
                 "field_norm"):
        got, want = getattr(b, name), getattr(a, name)
        assert got.dtype == np.float64, name
        np.testing.assert_array_equal(got, want.astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(b.t, a.t)
    np.testing.assert_array_equal(b.target_state, a.target_state)
    # summary.json comes from the unrounded numbers
    s64 = json.loads((swarm64 / "summary.json").read_text())
    s32 = json.loads((swarm32 / "summary.json").read_text())
    assert s32["max_final_path_error"] == s64["max_final_path_error"]


def test_every_command_reads_a_float32_file(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["run", "paper-2d", "--set", "solver.output_precision=float32", "--set",
                 "t_end=3", "--out", str(out), "--quiet"]) == 0
    with xr.open_dataset(out / "results.nc") as ds:
        assert ds["position"].dtype == np.float32
    assert main(["plot", str(out)]) == 0
    assert (out / "figures" / "summary.png").stat().st_size > 10_000
    assert main(["view", str(out), "--out", str(out / "view.html")]) == 0
    assert (out / "view.html").stat().st_size > 10_000
    assert main(["animate", str(out), "--fps", "5"]) == 0
    assert (out / "animation.gif").stat().st_size > 1_000


def test_unknown_precision_is_refused(tmp_path, capsys):
    code = main(["run", "paper-2d", "--set", "solver.output_precision=float16",
                 "--out", str(tmp_path / "x"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "output_precision" in err[0]
    assert not (tmp_path / "x" / "results.nc").exists()


def _flip_a_byte_in_a_chunk(path: Path, variable: str) -> None:
    """Change one byte inside the first stored chunk of an uncompressed variable."""
    with netCDF4.Dataset(path) as nc:
        var = nc[variable]
        assert not var.filters()["zlib"]
        index = tuple(slice(0, c) for c in var.chunking())
        chunk = np.ascontiguousarray(var[index]).astype(var.dtype.newbyteorder("<")).tobytes()
    data = bytearray(path.read_bytes())
    at = data.find(chunk)
    assert at > 0 and data.find(chunk, at + 1) < 0  # found exactly once
    data[at + len(chunk) // 2] ^= 0x5A
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("command", ["plot", "view", "animate"])
def test_a_corrupted_results_file_is_refused(tmp_path, capsys, command):
    out = run_swarm(tmp_path / "run")
    _flip_a_byte_in_a_chunk(out / "results.nc", "position")
    capsys.readouterr()
    # in its run folder the manifest's digest refuses the changed file first
    assert main([command, str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "changed or replaced" in err[0], err
    # without a manifest (a copied file, an earlier version's run) the chunk checksums do
    (out / MANIFEST_NAME).unlink()
    assert main([command, str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert str(out / "results.nc") in err[0] and "damaged" in err[0]
    assert "Traceback" not in err[0]
    assert not (out / "figures").exists() and not (out / "view.html").exists()


def test_a_results_file_without_checksums_still_reads(tmp_path):
    """Files written before the checksums (contiguous, no filters) open as before."""
    out = tmp_path / "run"
    assert main(["run", "paper-2d", "--set", "t_end=2", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    with xr.open_dataset(out / "results.nc") as ds:
        ds.load()
        for var in ds.variables.values():
            var.encoding = {}
        ds.to_netcdf(tmp_path / "old.nc", engine="netcdf4")
    (tmp_path / "old.nc").replace(out / "results.nc")
    (out / MANIFEST_NAME).unlink()  # such files came without coopgvf's manifest too
    with netCDF4.Dataset(out / "results.nc") as nc:
        assert not nc["position"].filters()["fletcher32"]
    assert main(["plot", str(out)]) == 0


# -- summary.json: bounded and strict --------------------------------------------------------


def _refuse(name: str):
    raise ValueError(f"not strict JSON: {name}")


def synthetic_result(n_agents: int, n_t: int = 50, seed: int = 0, **bad) -> SimulationResult:
    """A ring result with random numbers (no simulation), ``bad``: entries to overwrite."""
    rng = np.random.default_rng(seed)
    edges = tuple((i, i % n_agents + 1) for i in range(1, n_agents + 1)) if n_agents > 2 else (
        ((1, 2),) if n_agents == 2 else ())
    t = np.linspace(0.0, 10.0, n_t)
    decay = np.exp(-t)[:, None]
    res = SimulationResult(
        t=t, position=rng.normal(size=(n_t, n_agents, 2)),
        position_moving=rng.normal(size=(n_t, n_agents, 2)),
        theta=rng.normal(size=(n_t, n_agents)), target_state=rng.normal(size=(n_t, 3)),
        path_error=decay * rng.uniform(0.5, 2, (n_t, n_agents)),
        coordination_error=decay * rng.normal(size=(n_t, len(edges))),
        field_norm=rng.uniform(0.5, 2, (n_t, n_agents)), edges=edges,
        offsets=np.zeros(len(edges)), status="success", message="ok", name="synthetic",
    )
    res.extra["speed"] = (("time", "agent"), rng.uniform(0, 3, (n_t, n_agents)), {})
    for name, (index, value) in bad.items():
        getattr(res, name)[index] = value
    return res


def _text(result: SimulationResult) -> str:
    return json.dumps(result.summary(), indent=2, allow_nan=False)


def test_small_runs_list_every_agent_and_edge():
    for n in (1, 2, 5, 20):
        s = json.loads(_text(synthetic_result(n)), parse_constant=_refuse)
        assert list(s["final_path_error"]) == [str(i) for i in range(1, n + 1)]
        assert len(s["final_coordination_error"]) == s["n_edges"]
        assert len(s["max_abs"]["speed"]) == n
        assert s["listed"]["rule"] == "every agent and edge"


def test_summary_size_does_not_grow_with_the_number_of_agents():
    sizes = {}
    for n in (21, 100, 1000, 20000):
        res = synthetic_result(n)
        s = json.loads(_text(res), parse_constant=_refuse)
        sizes[n] = len(_text(res))
        pe = res.path_error[-1]
        worst = np.argsort(-pe)[:10] + 1
        assert list(s["final_path_error"]) == [str(i) for i in worst]  # largest first
        assert s["max_final_path_error"] == pe.max()
        assert s["final_path_error_stats"] == pytest.approx(
            {"max": pe.max(), "median": np.median(pe), "mean": pe.mean()})
        ce = np.abs(res.coordination_error[-1])
        assert list(s["final_coordination_error"]) == [res.edge_labels[k]
                                                       for k in np.argsort(-ce)[:10]]
        assert s["final_coordination_error_stats"]["max"] == ce.max()
        assert len(s["max_abs"]["speed"]) == 10
        assert s["max_abs"]["speed"][str(np.argmax(res.extra["speed"][1].max(0)) + 1)] == (
            res.extra["speed"][1].max())
        assert s["listed"]["agents"] == 10 and s["n_agents"] == n
    assert max(sizes.values()) < 6000
    assert max(sizes.values()) - min(sizes.values()) < 300  # only the digits of labels grow


def test_settling_statistics():
    res = synthetic_result(30, n_t=101)
    s = res.summary()["settling_time_stats"]
    above = res.path_error >= 1e-3
    per_agent = []
    for i in range(30):
        idx = np.nonzero(above[:, i])[0]
        if len(idx) and idx[-1] == len(res.t) - 1:
            continue
        per_agent.append(res.t[idx[-1] + 1] if len(idx) else res.t[0])
    assert s["agents_settled"] == len(per_agent)
    assert s["agents_not_settled"] == 30 - len(per_agent)
    if per_agent:
        assert s["max"] == pytest.approx(max(per_agent))
        assert s["median"] == pytest.approx(np.median(per_agent))
    assert res.summary()["path_error_below_1e-3_after"] == s["max"]


@pytest.mark.parametrize("n", [3, 50])
def test_non_finite_values_are_null_with_a_reason(n):
    res = synthetic_result(n, path_error=((-1, 1), np.inf), coordination_error=((-1, 0), np.nan),
                           field_norm=((3, 2), np.nan))
    res.extra["speed"][1][:, 0] = np.nan  # never finite for agent 1
    text = _text(res)
    s = json.loads(text, parse_constant=_refuse)
    reasons = s["null_reasons"]
    assert s["max_final_path_error"] is None and reasons["max_final_path_error"] == "inf"
    assert s["final_path_error"]["2"] is None and reasons["final_path_error.2"] == "inf"
    assert next(iter(s["final_path_error"])) == "2" or n <= 20  # a blow-up ranks first
    assert s["max_final_coordination_error"] is None
    assert reasons["max_final_coordination_error"] == "nan"
    assert s["min_field_norm"] is None and reasons["min_field_norm"] == "nan"
    if n <= 20:
        assert s["max_abs"]["speed"]["1"] is None
        assert reasons["max_abs.speed.1"] == "nan"
    else:  # an agent whose series is never finite ranks last: not among the largest
        assert "1" not in s["max_abs"]["speed"]


def test_a_run_that_blows_up_writes_strict_json(tmp_path, capsys):
    out = tmp_path / "blow"
    assert main(["run", "paper-2d", "--set", "agents.1.position=[1e200, 0]",
                 "--set", "solver.method=rk4", "--set", "solver.step=0.01", "--set", "t_end=1",
                 "--out", str(out), "--no-figures"]) == 0
    text = (out / "summary.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    s = json.loads(text, parse_constant=_refuse)
    assert s["max_final_path_error"] is None
    assert s["null_reasons"]["max_final_path_error"] == "inf"


def test_a_batch_computes_its_derived_quantities_together_with_the_same_numbers():
    from coopgvf import Ellipse, Static, Unicycle
    from coopgvf.engine.assemble import build_result, build_results
    from coopgvf.engine.simulate import simulate
    from coopgvf.engine.system import CooperativeSystem

    rng = np.random.default_rng(3)
    field = GuidingField(Ellipse(2.0, 1.0))
    other = GuidingField(Ellipse(1.0, 0.5), k=2.0)
    target = Unicycle([0.0, 0.0], 0.3, speed=1.0, turn_rate=0.2)
    form = Formation.ring(3)
    systems = [CooperativeSystem(field, target, rng.uniform(-3, 3, (3, 2)), [0.0, 1.0, 2.0],
                                 form, 1.0) for _ in range(4)]
    systems.append(CooperativeSystem(other, target, rng.uniform(-3, 3, (3, 2)), np.zeros(3),
                                     form, 1.0))  # another field
    systems.append(CooperativeSystem(field, Static([1.0, 0.0]), rng.uniform(-3, 3, (1, 2)),
                                     [0.0]))  # another target, one agent, no graph
    runs = []
    for sys_ in systems:
        res = simulate(sys_, 2.0, method="rk4", step=0.01, output_interval=0.1)
        y = np.concatenate([res.target_state, res.position.reshape(len(res.t), -1),
                            res.theta], axis=1)
        runs.append((res.t, y, res.status, res.message, res.nfev))
    together = build_results(systems, runs, wall_time=0.0, method="rk4",
                             names=[f"r{k}" for k in range(len(systems))])
    for sys_, (t, y, status, msg, nfev), got in zip(systems, runs, together, strict=True):
        want = build_result(sys_, t, y, status=status, message=msg, nfev=nfev, wall_time=0.0,
                            method="rk4")
        for name in ("position", "position_moving", "theta", "target_state", "path_error",
                     "coordination_error", "field_norm", "offsets"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), name)
        assert got.edges == want.edges and got.path is sys_.field.path
    assert [r.name for r in together] == [f"r{k}" for k in range(len(systems))]
