"""``odokit calibrate drive`` end to end: ``example-data --drive KIND`` then the calibration
of its log against its ground truth, whose intervals contain the example model's values;
the file written reads back and dead-reckons; refusals are one line, exit 2.

One seeded example (seed 0, 2000 samples at 50 Hz) per kind, with the noise fields the
example path determines (``--fit-noise``; the coverage over many data sets is in
tests/calibration/test_drive_fit.py and docs/drives.md). The skid-steer is not here: on
seed 0 its x_icr interval (0.07048 to 0.07391) misses the truth 0.07 (one 95 % interval of
its seven). The wheels-gyro's noise is not determined by one example log: refused unless
``--fit-noise none``, which fits its systematic parameters alone and writes the noise
unchanged (docs/drives.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from input_helpers import cli, refused
from odokit.core.drives import drive_types, integrate_motion, noise_types, propagate
from odokit.io.drive_file import read_drive_robot
from odokit.io.drive_logs import read_drive_log
from odokit.io.robot_file import read_calibration

FIELDS = {
    "ackermann": "k_traction,steering,lateral",
    "tricycle": "steering,lateral",
    "mecanum": "lateral,turn_heading",
    "wheels-compass": "compass_sd",
}


@pytest.mark.parametrize("kind", sorted(FIELDS))
def test_the_calibration_of_an_example_contains_the_truth_and_dead_reckons(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ex = tmp_path / "ex"
    assert cli(capsys, "example-data", "--drive", kind, str(ex))[0] == 0
    out = tmp_path / "cal.toml"
    args = ["calibrate", "drive", "--robot", str(ex / "robot.toml"), "--log", str(ex / "log.csv")]
    args += ["--truth", str(ex / "ground_truth.csv"), "--fit-noise", FIELDS[kind]]
    code, text, _ = cli(capsys, *args, "-o", str(out), "--json")
    assert code == 0
    res = json.loads(text)
    drive, noise = drive_types()[kind].example(), noise_types()[kind].example()
    truth = dict(zip(drive.parameters, drive.parameter_values(), strict=True))
    truth |= {k: getattr(noise, k) for k in FIELDS[kind].split(",")}
    for name, value in truth.items():
        lo, hi = res["intervals"][name]
        assert lo <= value <= hi, (name, lo, value, hi)
    df = read_drive_robot(out)
    assert df.drive.kind == kind
    np.testing.assert_allclose(
        df.drive.parameter_values(), [res["estimates"][k] for k in drive.parameters], rtol=1e-15
    )
    table = read_calibration(out)
    assert table is not None and table["by"].endswith("calibrate drive")  # type: ignore[union-attr]
    assert table["intervals"][drive.parameters[0]] == pytest.approx(  # type: ignore[index]
        res["intervals"][drive.parameters[0]], rel=1e-15
    )
    # the calibrated file dead-reckons the log, nearer the ground truth than the nominal
    log = read_drive_log(ex / "log.csv", df.drive)
    assert df.noise is not None
    end = propagate(df.drive, log.readings, df.noise, log.dt).pose
    nominal = propagate(drive, log.readings, noise, log.dt).pose
    gt = np.loadtxt(ex / "ground_truth.csv", delimiter=",", skiprows=1)[-1, 1:]
    assert np.all(np.isfinite(end)) and np.hypot(*(end - gt)[:2]) < 0.5
    assert np.hypot(*(end - gt)[:2]) != np.hypot(*(nominal - gt)[:2])  # a new model
    again = ["-o", str(out)]
    assert "exists; pass --force" in refused(capsys, *args, *again)
    assert cli(capsys, *args, *again, "--force")[0] == 0


def test_the_gyro_s_systematic_parameters_alone_with_fit_noise_none_the_noise_written_unchanged(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ex = tmp_path / "ex"
    assert cli(capsys, "example-data", "--drive", "wheels-gyro", str(ex))[0] == 0
    out = tmp_path / "cal.toml"
    args = ["calibrate", "drive", "--robot", str(ex / "robot.toml"), "--log", str(ex / "log.csv")]
    args += ["--truth", str(ex / "ground_truth.csv"), "-o", str(out)]
    # one example log does not determine the gyro's noise: the refusal names the fields
    # and the flag
    line = refused(capsys, *args)
    assert "the noise's k_left, k_right, gyro_density not determined" in line
    assert "give --fit-noise none" in line and not out.exists()
    code, text, _ = cli(capsys, *args, "--fit-noise", "none", "--json")
    assert code == 0
    res = json.loads(text)
    drive, noise = drive_types()["wheels-gyro"].example(), noise_types()["wheels-gyro"].example()
    assert set(res["intervals"]) == set(drive.parameters)  # no noise field fitted
    for name, value in zip(drive.parameters, drive.parameter_values(), strict=True):
        lo, hi = res["intervals"][name]
        assert lo <= value <= hi, (name, lo, value, hi)
    df = read_drive_robot(out)
    assert df.noise == noise  # the robot file's noise, unchanged
    np.testing.assert_allclose(
        df.drive.parameter_values(), [res["estimates"][k] for k in drive.parameters], rtol=1e-15
    )
    table = read_calibration(out)
    assert table is not None and table["by"].endswith("calibrate drive --fit-noise none")  # type: ignore[union-attr]
    assert table["noise_fitted"] == []
    assert table["noise_held"] == ["k_left", "k_right", "gyro_density", "bias_density"]
    assert "the noise not fitted" in out.read_text()


def test_a_straight_line_cannot_determine_the_wheelbase_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ex = tmp_path / "ex"
    assert cli(capsys, "example-data", "--drive", "ackermann", str(ex))[0] == 0
    drive = drive_types()["ackermann"].example()
    n, dt = 600, 0.05
    readings = np.column_stack([np.full(n, 0.4), np.zeros(n)])  # traction angle, no steering
    t = dt * np.arange(n + 1)
    truth = integrate_motion(drive.motion(readings, np.full(n, dt)))
    rows = "\n".join(
        ",".join(repr(float(v)) for v in (a, *r)) for a, r in zip(t[1:], readings, strict=True)
    )
    (tmp_path / "line.csv").write_text(f"t,{','.join(drive.readings)}\n{rows}\n")
    grows = "\n".join(
        ",".join(repr(float(v)) for v in (a, *p)) for a, p in zip(t, truth, strict=True)
    )
    (tmp_path / "line_gt.csv").write_text(f"t,x,y,theta\n{grows}\n")
    out = tmp_path / "cal.toml"
    line = refused(
        capsys, "calibrate", "drive", "--robot", str(ex / "robot.toml"),
        "--log", str(tmp_path / "line.csv"), "--truth", str(tmp_path / "line_gt.csv"),
        "--fit-noise", "k_traction", "-o", str(out),
    )  # fmt: skip
    assert f"not writing {out}" in line and "do not determine" in line
    # on a straight line only tan(steering_offset) / wheelbase shows: neither alone
    assert "determine steering_offset, wheelbase of the ackermann drive" in line
    assert "turning" in line
    assert not out.exists()


def test_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ex = tmp_path / "ex"
    assert cli(capsys, "example-data", "--drive", "tricycle", str(ex))[0] == 0
    base = ["calibrate", "drive", "--robot", str(ex / "robot.toml")]
    log, gt = str(ex / "log.csv"), str(ex / "ground_truth.csv")
    assert "--log FILE" in refused(capsys, *base)
    assert "one --truth file per --log" in refused(capsys, *base, "--log", log, log, "--truth", gt)
    assert "--bundled does not apply" in refused(
        capsys, *base, "--log", log, "--truth", gt, "--bundled", "all"
    )
    assert "fields of the noise" in refused(
        capsys, *base, "--log", log, "--truth", gt, "--fit-noise", "k_middle"
    )
    (tmp_path / "far.csv").write_text("t,x,y,theta\n100.5,0,0,0\n200.5,1,0,0\n")
    assert "two or more of the cycles" in refused(
        capsys, *base, "--log", log, "--truth", str(tmp_path / "far.csv")
    )
    assert "applies to calibrate drive" in refused(
        capsys, "calibrate", "umbmark", "--bundled", "square", "--log", log
    )
    assert "one of --optiodom, --csv, --bundled" in refused(capsys, "calibrate", "umbmark")
