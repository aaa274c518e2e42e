"""The calibrated parameters' own uncertainty (a robot file's ``[systematic]``) in the log
flows: ``dead_reckon_log`` and ``odokit dead-reckon`` continue the sensitivity across
chunks, equal to one ``dead_reckon(..., systematic=)`` whatever the chunk size (issue 20
item 3)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError
from odokit.io.log_odometry import dead_reckon_history, dead_reckon_log
from odokit.io.logs import read_wheel_log
from odokit.io.robot_file import write_robot

ROBOT = DiffDrive(0.2, 0.084, 0.084, ticks_per_rev=2000.0)
NOISE = WheelNoise(1e-3, 2e-3)
SIGMA = np.array([[4e-6, 3e-6, 0.0], [3e-6, 4e-6, 0.0], [0.0, 0.0, 0.6e-3**2]])
UNC = SystematicUncertainty(("left_scale", "right_scale", "wheel_base"), SIGMA, sets=5)


def _log(path: Path) -> Path:
    """A square with spot turns and an arc at 10 Hz, as ticks per row."""
    per_m = ROBOT.ticks_per_rev / (math.pi * ROBOT.left_diameter)
    dl, dr = [], []
    for _ in range(4):
        dl += [0.01] * 40
        dr += [0.01] * 40
        turn = 0.5 * math.pi * ROBOT.wheel_base / 2 / 15
        dl += [-turn] * 15
        dr += [turn] * 15
    dl += [0.008] * 60
    dr += [0.012] * 60
    left = np.round(np.array(dl) * per_m)
    right = np.round(np.array(dr) * per_m)
    rows = ["t,ticks_left,ticks_right", "0.0,0,0"]
    rows += [
        f"{0.1 * (i + 1):.1f},{a:.0f},{b:.0f}"
        for i, (a, b) in enumerate(zip(left, right, strict=True))
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


def _one_shot(log: Path) -> tuple[np.ndarray, np.ndarray]:
    (c,) = list(read_wheel_log(log, ROBOT, chunk_rows=10**6))
    r = dead_reckon(c.d_left, c.d_right, ROBOT.wheel_base, noise=NOISE, systematic=UNC)
    return r.poses[1:], r.covs[1:]


@pytest.mark.parametrize("chunk_rows", [1, 7, 100, 10**6])
def test_chunks_equal_one_dead_reckon_with_the_systematic_term(
    tmp_path: Path, chunk_rows: int
) -> None:
    log = _log(tmp_path / "log.csv")
    poses, covs = _one_shot(log)
    parts = list(dead_reckon_log(log, ROBOT, NOISE, chunk_rows=chunk_rows, systematic=UNC))
    got = np.concatenate([p.covs for p in parts])
    np.testing.assert_allclose(np.concatenate([p.poses for p in parts]), poses, atol=1e-12)
    np.testing.assert_allclose(got, covs, rtol=0.0, atol=1e-12 * float(np.max(np.abs(covs))))
    # the term is there and matters: the heading sd at the end grows by the wheel base's part
    plain = list(dead_reckon_log(log, ROBOT, NOISE, chunk_rows=chunk_rows))[-1].covs[-1]
    assert got[-1, 2, 2] > plain[2, 2] + (0.6e-3 / ROBOT.wheel_base * 2 * math.pi) ** 2 * 0.9


def test_history_carries_it_and_bad_systematic_is_named(tmp_path: Path) -> None:
    log = _log(tmp_path / "log.csv")
    _, covs = _one_shot(log)
    h = dead_reckon_history(log, ROBOT, NOISE, systematic=UNC)
    np.testing.assert_allclose(h.covs[1:], covs, rtol=0.0, atol=1e-15)
    with pytest.raises(OdokitInputError, match="`systematic`"):
        dead_reckon_log(log, ROBOT, NOISE, systematic=SIGMA)  # type: ignore[arg-type]


def test_dead_reckon_command_uses_the_robot_files_table(tmp_path: Path) -> None:
    from odokit.cli import main

    log = _log(tmp_path / "log.csv")
    with_sys = write_robot(tmp_path / "r.toml", ROBOT, NOISE, systematic=UNC)
    without = write_robot(tmp_path / "plain.toml", ROBOT, NOISE)
    out = {}
    for name, robot in (("sys", with_sys), ("plain", without)):
        o = tmp_path / f"{name}.npz"
        argv = ["dead-reckon", str(log), "--robot", str(robot), "-o", str(o), "--no-progress"]
        assert main([*argv, "--chunk-rows", "13"]) == 0
        out[name] = np.load(o)
    _, covs = _one_shot(log)
    keys = set(out["sys"].files)
    assert "cov" in keys or "covs" in keys, keys
    key = "cov" if "cov" in keys else "covs"
    np.testing.assert_allclose(out["sys"][key][-covs.shape[0] :], covs, rtol=1e-12, atol=1e-15)
    assert out["sys"][key][-1, 2, 2] > out["plain"][key][-1, 2, 2]


def test_filter_log_runs_the_consider_filter(tmp_path: Path) -> None:
    """filter_log passes the robot's systematic term to the consider filter: Sigma_p = 0 is
    the plain filter exactly; the real one widens every covariance before the fix and the
    parameter part survives it (larger than the plain filter's at the end)."""
    from odokit.core.ekf import Fix
    from odokit.io.log_odometry import filter_log

    log = _log(tmp_path / "log.csv")
    poses, _ = _one_shot(log)
    fixes = [Fix(15.0, poses[149] + np.array([0.002, -0.001, 0.003]), np.eye(3) * 1e-4)]
    zero = SystematicUncertainty(UNC.names, np.zeros((3, 3)))

    def run(u: SystematicUncertainty | None) -> np.ndarray:
        parts = filter_log(log, ROBOT, NOISE, fixes, cov0=np.zeros((3, 3)), chunk_rows=50,
                           systematic=u)  # fmt: skip
        return np.concatenate([p.covs for p in parts])

    plain, with_zero, with_sys = run(None), run(zero), run(UNC)
    np.testing.assert_array_equal(with_zero, plain)
    assert np.all(with_sys[:149, 2, 2] >= plain[:149, 2, 2])
    assert with_sys[-1, 2, 2] > plain[-1, 2, 2] and with_sys[-1, 0, 0] > plain[-1, 0, 0]


def test_plot_covariance_draws_the_systematic_term(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``plot covariance`` draws the covariances dead_reckon_history gives with the robot
    file's [systematic] (and without it under --no-noise)."""
    pytest.importorskip("matplotlib")
    from odokit import plot as P
    from odokit.cli import main

    drawn: list[np.ndarray] = []
    monkeypatch.setattr(P, "plot_covariance_elements", lambda ax, t, covs: drawn.append(covs))
    log = _log(tmp_path / "log.csv")
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE, systematic=UNC)
    argv = ["plot", "covariance", str(log), "--robot", str(robot)]
    assert main([*argv, "-o", str(tmp_path / "a.png")]) == 0
    assert main([*argv, "--no-noise", "-o", str(tmp_path / "b.png")]) == 0
    _, covs = _one_shot(log)
    np.testing.assert_allclose(drawn[0][1:], covs, rtol=0.0, atol=1e-15)
    assert not np.any(drawn[1])
