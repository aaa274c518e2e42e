"""dead_reckon: shapes, agreement with a sample-by-sample recursion, far from the origin."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from odokit import arc_covariance, dead_reckon, integrate, propagate_arc
from odokit.core.engine import _BLOCK
from references import relerr


def sequential(
    dl: np.ndarray,
    dr: np.ndarray,
    b: float,
    kl: float,
    kr: float,
    pose0: np.ndarray,
    cov0: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """P_k = T P_{k-1} T^T + U_k, one sample at a time (Chong & Kleeman eq. 23)."""
    poses = integrate(dl, dr, b, pose0)
    u = arc_covariance(dl, dr, b, kl, kr, heading0=poses[:-1, 2])
    covs = np.empty((len(dl) + 1, 3, 3))
    covs[0] = p = cov0
    t = np.eye(3)
    for i in range(len(dl)):
        t[0, 2] = -(poses[i + 1, 1] - poses[i, 1])
        t[1, 2] = poses[i + 1, 0] - poses[i, 0]
        p = t @ p @ t.T + u[i]
        covs[i + 1] = p
    return poses, covs


def test_shapes_and_initial_state() -> None:
    r = dead_reckon(
        [0.1, 0.2, 0.1], [0.1, 0.1, 0.3], 0.4, 0.01, 0.01, pose0=(1, 2, 3), cov0=np.eye(3) * 1e-4
    )
    assert r.poses.shape == (4, 3) and r.covs.shape == (4, 3, 3)
    assert r.poses[0].tolist() == [1.0, 2.0, 3.0]
    assert np.array_equal(r.covs[0], np.eye(3) * 1e-4)
    assert np.array_equal(r.pose, r.poses[-1]) and np.array_equal(r.cov, r.covs[-1])


def test_empty_log() -> None:
    r = dead_reckon([], [], 0.4, 0.01, 0.01, pose0=(1, 2, 3))
    assert r.poses.shape == (1, 3) and r.covs.shape == (1, 3, 3)


ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(
            importlib.util.find_spec("numba") is None, reason="numba not installed"
        ),
    ),
]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("n", [1, _BLOCK - 1, _BLOCK, _BLOCK + 1, 3 * _BLOCK**2 + 17])
def test_matches_propagate_step_by_step(n: int, engine: str) -> None:
    rng = np.random.default_rng(n)
    dl = 0.02 + 0.01 * rng.standard_normal(n)
    dr = 0.02 + 0.01 * rng.standard_normal(n)
    pose0 = np.array([3.0, -1.0, 0.4])
    cov0 = np.diag([1e-4, 2e-4, 3e-5])
    r = dead_reckon(dl, dr, 0.3, 0.01, 0.02, pose0=pose0, cov0=cov0, engine=engine)
    poses, covs = sequential(dl, dr, 0.3, 0.01, 0.02, pose0, cov0)
    if engine == "numpy":
        assert np.array_equal(r.poses, poses)  # same running sums, same bits
    else:  # libm's sines against numpy's: an ulp here and there
        np.testing.assert_allclose(r.poses, poses, rtol=0, atol=1e-13 * (1 + n * 0.05))
    worst = max(relerr(r.covs[k], covs[k]) for k in range(0, n + 1, max(1, n // 500)))
    assert worst < 1e-12
    if n < 50:  # and the public one-step function agrees
        p, c = pose0, cov0
        for i in range(n):
            p, c = propagate_arc(p, c, dl[i], dr[i], 0.3, 0.01, 0.02)
        assert relerr(r.cov, c) < 1e-13


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("start", [(0.0, 0.0), (1e4, -1e4)])
def test_ten_km_log_far_from_origin(start: tuple[float, float], engine: str) -> None:
    """10 km in 5 cm samples, ending 10 km from where it starts: 1e-9 relative everywhere.

    From the world origin, naive prefix sums happen to survive a straight run; started
    14 km from the origin they lose about nine digits (1e-7 here). Blocked sums do not care.
    """
    rng = np.random.default_rng(7)
    n = 200_000
    ds = 0.05 + 0.002 * rng.standard_normal(n)
    dth = 1e-4 * rng.standard_normal(n)
    b = 0.4
    dl, dr = ds - dth * b / 2, ds + dth * b / 2
    pose0 = np.array([*start, 0.3])
    r = dead_reckon(dl, dr, b, 0.001, 0.0012, pose0=pose0, engine=engine)
    assert np.hypot(*(r.pose[:2] - pose0[:2])) > 9.5e3
    poses, covs = sequential(dl, dr, b, 0.001, 0.0012, pose0, np.zeros((3, 3)))
    idx = np.unique(np.geomspace(1, n, 400).astype(int))
    assert max(relerr(r.covs[k], covs[k]) for k in idx) < 1e-9
    if start != (0.0, 0.0):  # the naive method fails here: the test can fail
        u = arc_covariance(dl, dr, b, 0.001, 0.0012, heading0=poses[:-1, 2])
        naive = _naive_prefix(poses, u)
        assert max(relerr(naive[k], covs[k]) for k in idx) > 1e-8


def _naive_prefix(poses: np.ndarray, u: np.ndarray) -> np.ndarray:
    def t(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        m = np.zeros((*dx.shape, 3, 3))
        m[..., 0, 0] = m[..., 1, 1] = m[..., 2, 2] = 1.0
        m[..., 0, 2], m[..., 1, 2] = -dy, dx
        return m

    x, y = poses[1:, 0], poses[1:, 1]
    s = np.cumsum(t(-x, -y) @ u @ np.swapaxes(t(-x, -y), -1, -2), axis=0)
    out = t(x, y) @ s @ np.swapaxes(t(x, y), -1, -2)
    return np.concatenate((np.zeros((1, 3, 3)), out))


def test_zero_noise_zero_covariance_exactly() -> None:
    r = dead_reckon([1.0, 2.0], [2.0, 1.0], 0.5)
    assert not np.any(r.covs)


def test_initial_covariance_only_is_path_independent() -> None:
    """Kelly 2.4: the initial-condition response depends on the end points only."""
    cov0 = np.diag([1e-3, 2e-3, 5e-3])
    a = dead_reckon([1.0, 0.5, 2.0], [1.0, 1.5, 2.0], 0.4, cov0=cov0)
    # another path to the same end pose: a closed loop back to the start gives cov0 back
    loop = dead_reckon(
        [2.0, -0.2 * np.pi, 2.0, -0.2 * np.pi], [2.0, 0.2 * np.pi] * 2, 0.4, cov0=cov0
    )
    assert np.allclose(loop.pose[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(loop.cov, cov0, atol=1e-15)
    assert relerr(a.cov, cov0) > 0.1


@pytest.mark.parametrize("seed", range(3))
def test_numba_engine_matches_numpy(seed: int) -> None:
    """Same poses and covariances from both engines, over arcs of every kind."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    n = 5000
    ds = rng.normal(0.02, 0.05, n)
    dth = rng.normal(0.0, 0.05, n)
    big = rng.random(n) < 0.05  # some arcs past the series switch, some spot turns
    dth[big] = rng.normal(0.0, 4.0, big.sum())
    ds[rng.random(n) < 0.05] = 0.0
    b = 0.3
    dl, dr = ds - dth * b / 2, ds + dth * b / 2
    cov0 = np.diag([1e-4, 2e-4, 3e-5])
    a = dead_reckon(dl, dr, b, 0.01, 0.02, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numpy")
    c = dead_reckon(dl, dr, b, 0.01, 0.02, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numba")
    np.testing.assert_allclose(c.poses, a.poses, rtol=0, atol=1e-12)
    assert max(relerr(c.covs[k], a.covs[k]) for k in range(0, n + 1, 7)) < 1e-12
    assert c.covs.shape == a.covs.shape == (n + 1, 3, 3)


def test_unknown_engine() -> None:
    from odokit import OdokitInputError

    with pytest.raises(OdokitInputError, match="`engine` to be one of"):
        dead_reckon([1.0], [1.0], 0.4, 0.01, 0.01, engine="gpu")


# ------------------------------------------- `odokit dead-reckon`'s compiled fast paths
needs_numba = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None, reason="the compiled paths need numba"
)


def _g17_reference(table: np.ndarray, sep: str) -> str:
    return "".join(sep.join(f"{v:.17g}" for v in row) + "\n" for row in table.tolist())


def _awkward_table(m: int) -> np.ndarray:
    """Every magnitude, signs, zeros, subnormals, NaN, infinities, powers of ten and their
    neighbours, 17-digit integers and halves."""
    rng = np.random.default_rng(3)
    wide = rng.normal(size=6000) * 10.0 ** rng.integers(-320, 308, size=6000)
    tens = 10.0 ** np.arange(-300, 300)
    near = np.concatenate([np.nextafter(tens, 0), tens, np.nextafter(tens, np.inf)])
    ints = [2.0**53, 2.0**53 + 2, 1e16 - 1, 99999999999999999.0, 12345678901234567.0]
    special = [0.0, -0.0, 5e-324, -5e-324, np.inf, -np.inf, np.nan, 1e-280, 1e280, 1e-5]
    x = np.concatenate([wide, near, -near, ints, np.arange(-50, 50) + 0.5, special])
    return np.resize(x, (x.size // m + 1, m))


@needs_numba
@pytest.mark.parametrize(("m", "sep"), [(10, ","), (8, " "), (1, ",")])
def test_compiled_g17_is_exactly_percent_g(m: int, sep: str) -> None:
    """The compiled formatting writes the text of ``"%.17g" % x``, as the numpy one."""
    from odokit.io import _format

    table = _awkward_table(m)
    ref = _g17_reference(table, sep)
    assert bytes(_format._format_compiled(table, sep)).decode("ascii") == ref
    assert _format._format_numpy(table, sep) == ref
    assert _format.format_g17_bytes(table, sep) == ref.encode("ascii")
    assert _format.format_g17(table[:0], sep) == ""


@needs_numba
def test_compiled_g17_on_a_trajectory() -> None:
    """A trajectory's numbers (mostly plain), in big tables: the same text both ways."""
    from odokit.io import _format

    dl, dr = np.full(50_000, 0.02), np.full(50_000, 0.021)
    r = dead_reckon(dl, dr, 0.3, 1e-3, 1e-3, engine="numpy")
    table = np.column_stack((np.arange(50_001) * 0.05, r.poses, r.covs.reshape(-1, 9)))
    text = bytes(_format._format_compiled(table, ","))
    assert text.decode("ascii") == _format._format_numpy(table, ",")
    assert text[:2000].decode("ascii") == _g17_reference(table[:40], ",")[:2000]


@needs_numba
def test_compiled_parsing_is_loadtxts() -> None:
    """Plain cells parse to the very doubles of ``np.loadtxt``; any other cell falls back
    (None) to ``np.loadtxt`` and its error messages."""
    import io

    import numba  # noqa: F401  (the compiled parsing runs once numba is loaded)

    from odokit.io import _csv, _csv_compiled

    rng = np.random.default_rng(5)
    x = rng.normal(size=(60_000, 3)) * 10.0 ** rng.integers(-3, 7, size=(60_000, 3))
    digits = rng.integers(1, 13, size=x.shape).tolist()  # within 1e-22 of a power of ten
    cells = [
        [f"%.{d}g" % v for v, d in zip(r, dd, strict=True)]
        for r, dd in zip(x.tolist(), digits, strict=True)
    ]
    cells[0] = ["-0", "+1.5", "2.5E-3"]
    cells[1] = ["0.050000", "17", ".5"]
    cells[2] = ["5.", "1e22", "-3e-22"]
    text = "\n".join(",".join(r) for r in cells)
    chunk = _csv.Chunk(text, range(2, 2 + len(cells)))
    got = _csv_compiled.parse_compiled(chunk.text, len(chunk.rows), 3, [0, 1, 2])
    ref = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2, comments=None)
    assert got is not None
    assert np.array_equal(got, ref) and np.array_equal(np.signbit(got), np.signbit(ref))
    some = _csv_compiled.parse_compiled(chunk.text, len(chunk.rows), 3, [2, 0])
    assert some is not None and np.array_equal(some, ref[:, [2, 0]])
    for bad in (
        "x",
        "",
        " 1",
        "1 ",
        "1e",
        "nan",
        "inf",
        "1e23",
        "12345678901234567890",
        "1_0",
        "0x10",
        "1.2.3",
        "--1",
        "1\r",
    ):
        lines = [*text.split("\n")[:20000], f"1,{bad},3"]
        c = _csv.Chunk("\n".join(lines), range(2, 2 + len(lines)))
        assert _csv_compiled.parse_compiled(c.text, len(c.rows), 3, [0, 1, 2]) is None, bad


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize("end", ["\n", ""])
def test_chunks_are_readlines_chunks(tmp_path, gz: bool, end: str) -> None:  # type: ignore[no-untyped-def]
    """The chunks end where ``readlines(size_hint)`` ended them: the rows of each call of
    the engine, hence the output's last bits, are as they always were."""
    import gzip

    from odokit.io._csv import CsvFile

    rng = np.random.default_rng(2)
    lines = [
        f"{i * 0.05:.6f},{a},{b}" for i, (a, b) in enumerate(rng.integers(-99, 999, (5000, 2)))
    ]
    data = ("t,l,r\n" + "\n".join(lines) + end).encode()
    path = tmp_path / "log.csv"
    path.write_bytes(gzip.compress(data) if gz else data)
    for hint in (1, 17, 18, 19, 100, 3200, 65536, 1 << 22):
        with CsvFile(path) as f:
            got = [list(c.rows) for c in f.chunks(hint)]
        want, row = [], 2
        with gzip.open(path) if gz else path.open("rb") as fh:
            fh.readline()
            while part := fh.readlines(hint):
                want.append(list(range(row, row + len(part))))
                row += len(part)
        assert got == want, hint


def test_cli_output_is_the_reference_text(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``odokit dead-reckon`` on a log long enough for the compiled formatting and parsing
    (when numba is installed) writes the text of the numpy formatting of the numpy
    engine's chunks: a log under 4e6 rows stays on the numpy engine, numba loaded or not."""
    import subprocess
    import sys

    from odokit import DiffDrive, WheelNoise
    from odokit.io._format import _format_numpy
    from odokit.io.logs import iter_log_chunks
    from odokit.io.outputs import CSV_HEADER
    from odokit.io.robot_file import write_robot

    rng = np.random.default_rng(4)
    n = 230_000  # over 2**21 / 10 rows by the CLI's estimate of 24 bytes a row
    ticks = rng.integers(5, 40, size=(n, 2)).tolist()
    t = (np.arange(n) * 0.05).tolist()
    log = tmp_path / "log.csv"
    body = "".join(f"{a:.6f},{b},{c}\n" for a, (b, c) in zip(t, ticks, strict=True))
    log.write_text("t,ticks_left,ticks_right\n" + body)
    robot, noise = DiffDrive(0.2, 0.084, 0.084, 2796.8), WheelNoise(2e-3, 2e-3)
    rf = write_robot(tmp_path / "robot.toml", robot, noise)
    out = tmp_path / "out.csv"
    argv = ["dead-reckon", str(log), "--robot", str(rf), "-o", str(out)]
    res = subprocess.run([sys.executable, "-m", "odokit", *argv], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    ref = [CSV_HEADER + "\n"]
    pose, cov = np.zeros(3), np.zeros((3, 3))
    for tc, left, right in iter_log_chunks(log):
        dl, dr = robot.wheel_distances(left, right)
        r = dead_reckon(dl, dr, robot, pose0=pose, cov0=cov, noise=noise, engine="numpy")
        pose, cov = r.pose, r.cov
        table = np.column_stack((tc, r.poses[1:], r.covs[1:].reshape(-1, 9)[:, [0, 1, 2, 4, 5, 8]]))
        ref.append(_format_numpy(table, ","))
    assert out.read_text() == "".join(ref)
