"""Outputs (issue 13, the output side): checked before the work, written atomically.

One test per cause: (1) ``--force`` replaces only an earlier output of the same kind;
(2) a failed or interrupted write leaves nothing new and an earlier file unchanged;
(3) an output may not be one of the inputs; (9) a bad output path is one line of error,
found before any computation. Every pre-existing file is compared byte for byte.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from odokit import DiffDrive, WheelNoise
from odokit.cli import main
from odokit.errors import OutputError
from odokit.io.outputs import CSV_HEADER, atomic_dir, atomic_file, check_output, is_output_of_kind
from odokit.io.robot_file import write_robot
from odokit.io.trajectories import TrajectoryWriter, format_rows

ROBOT = DiffDrive(0.3, 0.1, 0.102, 1000.0)


@pytest.fixture()
def robot_file(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, WheelNoise(0.002, 0.003))


def make_log(path: Path, n: int = 2000, bad_row: int | None = None) -> Path:
    rng = np.random.default_rng(0)
    rows = [f"{0.02 * i:.2f},{rng.integers(10, 30)},{rng.integers(10, 30)}" for i in range(n)]
    if bad_row is not None:
        rows[bad_row] = f"{0.02 * bad_row:.2f},nan,3"
    path.write_text("t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n")
    return path


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden temporaries included) and its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def one_error(capsys: pytest.CaptureFixture[str], argv: list[str], match: str) -> str:
    """Run the command; assert exit 2 and one line ``odokit: error: ...`` matching."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("odokit: error: ") and err.count("\n") == 1, err
    assert match in err, err
    return err


# ------------------------------------------------------------------ earlier outputs by kind
def _earlier(kind: str, p: Path) -> Path:
    """An output of ``kind`` as odokit writes it, at ``p``."""
    if kind == "trajectory-csv":
        w = TrajectoryWriter(p)
        w.write(np.zeros(2), np.zeros((2, 3)), np.zeros((2, 3, 3)))
        w.close()
    elif kind == "trajectory-npz":
        with TrajectoryWriter(p) as w:
            w.write(np.zeros(2), np.zeros((2, 3)), np.zeros((2, 3, 3)))
    elif kind == "trajectory-tum":
        with TrajectoryWriter(p) as w:
            w.write(np.ones(2), np.zeros((2, 3)), np.zeros((2, 3, 3)))
    elif kind == "robot":
        write_robot(p, ROBOT)
    elif kind == "figure":
        import matplotlib.pyplot as plt

        from odokit.plot import save_figure

        fig = plt.figure(figsize=(1, 1))
        save_figure(fig, p)
        plt.close(fig)
    elif kind == "report":
        p.mkdir()
        (p / "report.md").write_text("# odokit demo report\n")
        (p / "umbmark.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    elif kind == "reproduce":
        p.mkdir()
        (p / "chong_kleeman_1997.md").write_text(
            "# Chong & Kleeman 1997, Tables 1-7, reproduced by odokit\n"
        )
        (p / "chong_kleeman_1997.csv").write_text("table,column,quantity,paper_theory\n")
    elif kind == "rosbag":
        p.mkdir()
        (p / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
        (p / "out_0.db3").write_bytes(b"SQLite format 3\0")
    return p


def _unrelated(kind: str, p: Path) -> Path:
    """Something at ``p`` that the user owns and odokit must never replace."""
    if kind in ("report", "reproduce", "rosbag"):
        p.mkdir()
        (p / "thesis.tex").write_text("my thesis\n")
        if kind == "rosbag":
            (p / "metadata.yaml").write_text("x\n")
        if kind == "report":
            (p / "report.md").write_text("mine\n")
    elif kind == "trajectory-npz":
        np.savez(p, data=np.arange(3))
    elif kind == "figure":
        p.write_bytes(b"GIF89a holiday")
    else:
        p.write_text("t,x,y\n1,2,3\n" if kind != "robot" else "name = 'my config'\n")
    return p


KIND_PATHS = {
    "trajectory-csv": ("trajectory", "out.csv"),
    "trajectory-npz": ("trajectory", "out.npz"),
    "trajectory-tum": ("trajectory", "out.tum"),
    "robot": ("robot", "robot_out.toml"),
    "figure": ("figure", "fig.png"),
    "report": ("report", "report"),
    "reproduce": ("reproduce", "repro"),
    "rosbag": ("rosbag", "bag"),
}


@pytest.mark.parametrize("case", sorted(KIND_PATHS))
def test_force_replaces_an_earlier_output_of_the_same_kind(tmp_path: Path, case: str) -> None:
    kind, name = KIND_PATHS[case]
    p = _earlier(case, tmp_path / name)
    assert is_output_of_kind(p, kind)
    with pytest.raises(OutputError, match="exists; pass --force"):
        check_output(p, kind=kind)
    assert check_output(p, kind=kind, force=True) == p


def _look_alike(case: str, p: Path) -> Path:
    """A file of the user's own in the very format odokit writes: a matplotlib PNG, SVG or
    PDF, a hand-written robot file with every key, a TUM ground truth, an odokit-like PNG
    that merely starts with the signature."""
    if case in ("png", "svg", "pdf"):
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(1, 1))
        fig.savefig(p, format=case)  # matplotlib's own metadata, not odokit's
        plt.close(fig)
    elif case == "signature":
        p.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 4)
    elif case == "robot":
        p.write_text(
            "# DO NOT LOSE: measured by hand\nwheel_base = 0.2\nleft_diameter = 0.084\n"
            "right_diameter = 0.084\nticks_per_rev = 2796.8\n"
        )
    else:
        p.write_text("1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0 1\n")  # mocap ground truth
    return p


LOOK_ALIKES = {
    "png": ("figure", "holiday.png"),
    "svg": ("figure", "holiday.svg"),
    "pdf": ("figure", "holiday.pdf"),
    "signature": ("figure", "twelve.png"),
    "robot": ("robot", "handwritten.toml"),
    "tum": ("trajectory", "mocap_groundtruth.tum"),
}


@pytest.mark.parametrize("case", sorted(LOOK_ALIKES))
def test_force_never_replaces_a_look_alike_of_the_users_own(tmp_path: Path, case: str) -> None:
    """Seen by a new user: --force overwrote a matplotlib PNG, a hand-written robot file
    with the four geometry keys and a TUM ground truth (eight numbers a line): odokit's own
    outputs carry a mark (the figure's metadata, the robot file's and TUM file's first
    line), the user's do not."""
    kind, name = LOOK_ALIKES[case]
    p = _look_alike(case, tmp_path / name)
    before = p.read_bytes()
    assert not is_output_of_kind(p, kind)
    with pytest.raises(OutputError, match="is not an earlier odokit"):
        check_output(p, kind=kind, force=True)
    assert p.read_bytes() == before


def test_odokit_figures_carry_the_mark_in_every_format(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    from odokit.io.outputs import FIGURE_FORMATS, FIGURE_MARK
    from odokit.plot import FIGURE_MARK as PLOT_MARK
    from odokit.plot import save_figure

    assert PLOT_MARK == FIGURE_MARK  # plot imports nothing of io: the two held equal here
    for suffix in FIGURE_FORMATS:
        fig = plt.figure(figsize=(1, 1))
        save_figure(fig, tmp_path / f"f{suffix}", format=suffix[1:])
        plt.close(fig)
        assert is_output_of_kind(tmp_path / f"f{suffix}", "figure"), suffix


@pytest.mark.parametrize("case", sorted(KIND_PATHS))
def test_force_never_replaces_an_unrelated_file_or_folder(tmp_path: Path, case: str) -> None:
    """Cause 1: `ros-odometry IN -o DIR --force` deleted DIR's files."""
    kind, name = KIND_PATHS[case]
    p = _unrelated(case, tmp_path / name)
    before = snapshot(tmp_path)
    assert not is_output_of_kind(p, kind)
    for force in (False, True):
        with pytest.raises(OutputError, match="is not an earlier odokit"):
            check_output(p, kind=kind, force=force)
    assert snapshot(tmp_path) == before


def test_cli_force_refuses_unrelated_outputs(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = make_log(tmp_path / "log.csv", n=50)
    notes = tmp_path / "notes.csv"
    notes.write_text("my,notes\n1,2\n")
    folder = _unrelated("report", tmp_path / "work")
    before = snapshot(tmp_path)
    msg = "is not an earlier odokit"
    dr = ["dead-reckon", str(log), "--robot", str(robot_file), "--force", "-o"]
    one_error(capsys, [*dr, str(notes)], msg)
    one_error(capsys, ["demo", "-o", str(folder), "--force"], msg)
    one_error(capsys, ["reproduce", "chong-kleeman-1997", "-o", str(folder), "--force"], msg)
    cal = ["calibrate", "umbmark", "--optiodom", "x", "--force", "--write-robot"]
    one_error(capsys, [*cal, str(notes)], "a robot file is TOML: give a name ending .toml")
    mine = tmp_path / "mine.toml"
    mine.write_text("# my own robot\nwheel_base = 0.2\n")
    before = snapshot(tmp_path)
    one_error(capsys, [*cal, str(mine)], msg)
    plot = ["plot", "path", str(log), "--robot", str(robot_file), "--force", "-o"]
    one_error(capsys, [*plot, str(notes)], "unknown figure format")
    fig = tmp_path / "holiday.png"
    fig.write_bytes(b"GIF89a")
    before = snapshot(tmp_path)
    one_error(capsys, [*plot, str(fig)], msg)
    assert snapshot(tmp_path) == before


def test_ros_odometry_force_keeps_an_unrelated_folder(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Cause 1, the example of the issue."""
    pytest.importorskip("rosbags")
    folder = _unrelated("rosbag", tmp_path / "results")
    bag = tmp_path / "in.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    before = snapshot(tmp_path)
    code = main(
        ["ros-odometry", str(bag), "-o", str(folder), "--force", "--robot", str(robot_file)]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("odokit: error: ") and err.count("\n") == 1
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize(
    ("kind", "files"),
    [
        ("report", {"report.md": b"my own report"}),
        ("report", {"umbmark.png": b"GIF89a"}),
        ("reproduce", {"chong_kleeman_1997.md": b"my notes", "chong_kleeman_1997.csv": b""}),
    ],
)
def test_folder_outputs_are_recognised_by_content_not_names(
    tmp_path: Path, kind: str, files: dict[str, bytes]
) -> None:
    """Found by the fuzz: a folder holding only the user's own `report.md` was taken for
    an earlier report and replaced by `demo --force`."""
    d = tmp_path / "mine"
    d.mkdir()
    for name, data in files.items():
        (d / name).write_bytes(data)
    before = snapshot(tmp_path)
    with pytest.raises(OutputError, match="is not an earlier odokit"):
        check_output(d, kind=kind, force=True)
    assert snapshot(tmp_path) == before
    docs = Path(__file__).resolve().parents[2] / "docs" / "reproduce"  # the real thing
    assert is_output_of_kind(docs, "reproduce")


# ------------------------------------------------------------------ atomic writes
@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt(), SystemExit(3)])
def test_atomic_file_leaves_nothing_and_keeps_the_earlier_file(
    tmp_path: Path, exc: BaseException
) -> None:
    p = tmp_path / "a.csv"
    with pytest.raises(type(exc)), atomic_file(p) as fh:
        fh.write("half")
        raise exc
    assert list(tmp_path.iterdir()) == []
    earlier = f"{CSV_HEADER}\n0,1,2,3,4,5,6,7,8,9\n".encode()
    p.write_bytes(earlier)
    with pytest.raises(type(exc)), atomic_file(p, "wb", force=True, kind="trajectory") as fh:
        fh.write(b"half")
        raise exc
    assert snapshot(tmp_path) == {"a.csv": earlier}
    with pytest.raises(OutputError, match="nothing was written"), atomic_file(p) as fh:
        fh.write("new\n")  # without force the rename replaces nothing
    assert snapshot(tmp_path) == {"a.csv": earlier}
    with atomic_file(p, force=True, kind="trajectory") as fh:
        fh.write("new\n")
    assert snapshot(tmp_path) == {"a.csv": b"new\n"}


def test_atomic_file_keeps_permissions_of_the_file_it_replaces(tmp_path: Path) -> None:
    p = tmp_path / "a.csv"
    p.write_text(CSV_HEADER + "\n")
    p.chmod(0o640)
    with atomic_file(p, force=True, kind="trajectory") as fh:
        fh.write("y")
    assert p.stat().st_mode & 0o777 == 0o640 and p.read_text() == "y"


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_atomic_dir_swaps_in_only_when_complete(tmp_path: Path, exc: BaseException) -> None:
    out = _earlier("report", tmp_path / "report")
    before = snapshot(tmp_path)
    with pytest.raises(type(exc)), atomic_dir(out, force=True, kind="report") as d:
        (d / "report.md").write_text("half")
        raise exc
    assert snapshot(tmp_path) == before and sorted(os.listdir(tmp_path)) == ["report"]
    with atomic_dir(out, force=True, kind="report") as d:
        (d / "report.md").write_text("new")
    assert snapshot(tmp_path) == {"report/report.md": b"new"}
    with atomic_dir(tmp_path / "x.bag", create=False) as f:  # a file built by a library
        f.write_bytes(b"#ROSBAG V2.0\n")
    assert (tmp_path / "x.bag").read_bytes() == b"#ROSBAG V2.0\n"
    assert sorted(os.listdir(tmp_path)) == ["report", "x.bag"]


@pytest.mark.parametrize("ext", [".csv", ".npz", ".tum"])
def test_trajectory_writer_is_atomic(tmp_path: Path, ext: str) -> None:
    p = tmp_path / f"traj{ext}"
    chunk = (np.arange(3.0), np.ones((3, 3)), np.zeros((3, 3, 3)))
    with pytest.raises(KeyboardInterrupt), TrajectoryWriter(p) as w:
        w.write(*chunk)
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with TrajectoryWriter(p) as w:
        w.write(*chunk)
    earlier = p.read_bytes()
    with pytest.raises(ValueError), TrajectoryWriter(p, force=True) as w:
        w.write(*chunk)
        raise ValueError("a bad row")
    assert snapshot(tmp_path) == {p.name: earlier}


def test_dead_reckon_failing_midway_leaves_no_partial_output(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Cause 2: a NaN row after 10^4 good ones; then a missing input."""
    log = make_log(tmp_path / "log.csv", n=12_000, bad_row=10_500)
    base = ["dead-reckon", str(log), "--robot", str(robot_file), "--chunk-rows", "1000"]
    before = snapshot(tmp_path)
    for ext in (".csv", ".npz", ".tum"):
        one_error(capsys, [*base, "-o", str(tmp_path / f"t{ext}")], "row 10502")
    assert snapshot(tmp_path) == before
    earlier = tmp_path / "t.csv"
    earlier.write_text(CSV_HEADER + "\n1,2,3,4,5,6,7,8,9,10\n")
    before = snapshot(tmp_path)
    one_error(capsys, [*base, "-o", str(earlier), "--force"], "row 10502")
    missing = ["dead-reckon", str(tmp_path / "none.csv"), "--robot", str(robot_file)]
    one_error(capsys, [*missing, "-o", str(earlier), "--force"], "cannot read")
    one_error(capsys, [*missing, "-o", str(earlier), "--force", "--progress"], "cannot read")
    assert snapshot(tmp_path) == before


def test_csv_and_tum_text_is_savetxts(tmp_path: Path) -> None:
    """The fast formatting writes the very text of ``np.savetxt(fmt="%.17g")``."""
    rng = np.random.default_rng(1)
    table = rng.normal(size=(2500, 10)) * 10.0 ** rng.integers(-300, 300, size=(2500, 10))
    table[0, :4] = [-0.0, 0.0, np.inf, 5e-324]
    for sep in (",", " "):
        ref = io.StringIO()
        np.savetxt(ref, table, fmt="%.17g", delimiter=sep)
        assert format_rows(table, sep) == ref.getvalue()
    t, poses, covs = table[:, 0], table[:, 1:4], rng.normal(size=(2500, 3, 3))
    with TrajectoryWriter(tmp_path / "a.csv") as w:
        w.write(t[:1000], poses[:1000], covs[:1000])
        w.write(t[1000:], poses[1000:], covs[1000:])
    iu = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
    ref = io.StringIO()
    ref.write(CSV_HEADER + "\n")
    np.savetxt(ref, np.column_stack((t, poses, covs[:, iu[0], iu[1]])), fmt="%.17g", delimiter=",")
    assert (tmp_path / "a.csv").read_text() == ref.getvalue()


@given(
    st.lists(st.floats(width=64), min_size=1, max_size=60),
    st.integers(1, 4),
    st.sampled_from([",", " "]),
)
def test_vectorized_g17_is_exactly_percent_g(values: list[float], m: int, sep: str) -> None:
    """Every double, extremes, subnormals, NaN and infinities included: the text of
    ``"%.17g" % x`` (hypothesis favours the awkward floats)."""
    n = len(values) // m or 1
    table = np.resize(np.array(values), (n, m))
    ref = io.StringIO()
    np.savetxt(ref, table, fmt="%.17g", delimiter=sep)
    assert format_rows(table, sep) == ref.getvalue()


def test_vectorized_g17_near_powers_of_ten_and_ties() -> None:
    """The places a decimal exponent or a rounding can go wrong: next to powers of ten,
    17-digit integers, halves."""
    tens = 10.0 ** np.arange(-280, 280)
    near = np.concatenate([np.nextafter(tens, 0), tens, np.nextafter(tens, np.inf)])
    ints = np.array([2.0**53, 2.0**53 + 2, 1e16 - 1, 99999999999999999.0, 12345678901234567.0])
    halves = np.arange(-50, 50) + 0.5
    table = np.concatenate([near, -near, ints, halves, [0.0, -0.0, 5e-324]])
    table = np.resize(table, (table.size // 7 + 1, 7))
    ref = io.StringIO()
    np.savetxt(ref, table, fmt="%.17g", delimiter=",")
    assert format_rows(table, ",") == ref.getvalue()


# ------------------------------------------------------------------ output = input
def test_output_may_not_be_an_input(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Cause 3: `dead-reckon log.csv -o log.csv --force` read its own output forever."""
    log = make_log(tmp_path / "log.csv", n=100)
    os.link(log, tmp_path / "hard.csv")
    (tmp_path / "soft.csv").symlink_to(log)
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n1,0,0,0,1,1,1\n")
    before = snapshot(tmp_path)
    base = ["dead-reckon", str(log), "--robot", str(robot_file), "--force", "-o"]
    for out in (log, tmp_path / "hard.csv", tmp_path / "soft.csv", tmp_path / "." / "log.csv"):
        one_error(capsys, [*base, str(out)], "is the input")
    filt = ["filter", str(log), "--robot", str(robot_file), "--fixes", str(fixes), "--force"]
    one_error(capsys, [*filt, "-o", str(fixes)], "is the input")
    cal = ["calibrate", "umbmark", "--robot", str(robot_file), "--optiodom", "x", "--force"]
    one_error(capsys, [*cal, "--write-robot", str(robot_file)], "is the input")
    assert snapshot(tmp_path) == before


# ------------------------------------------------------------------ bad output paths
def test_bad_output_paths_are_one_line_before_the_work(
    tmp_path: Path,
    robot_file: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Cause 9 (outputs): missing folder, a file as folder, unknown format, refused outputs
    of `--write-robot` and `reproduce` found before their computation."""
    import odokit.cli._calibrate_robot as cal_robot
    import odokit.cli.calibrate as cal
    import odokit.studies.reproduce as rep

    def never(*a: object, **k: object) -> None:
        raise AssertionError("the work ran before the output was checked")

    monkeypatch.setattr(cal, "load_runs", never)
    monkeypatch.setattr(cal_robot, "load_runs", never)
    monkeypatch.setattr(rep, "reproduce_chong_kleeman", never)
    log = make_log(tmp_path / "log.csv", n=20)
    afile = tmp_path / "afile"
    afile.write_text("x")
    mine = tmp_path / "mine.toml"  # a robot file written by hand
    mine.write_text("wheel_base = 0.2\nleft_diameter = 0.084\n")
    before = snapshot(tmp_path)
    dr = ["dead-reckon", str(log), "--robot", str(robot_file), "-o"]
    one_error(capsys, [*dr, str(tmp_path / "no" / "t.csv")], "does not exist")
    one_error(capsys, [*dr, str(afile / "t.csv")], "is not a folder")
    one_error(capsys, [*dr, str(tmp_path / "t.txt")], "unknown output format")
    one_error(capsys, [*dr, ""], "expected a path")
    plot = ["plot", "path", str(log), "--robot", str(robot_file), "-o"]
    one_error(capsys, [*plot, str(tmp_path / "p.txt")], "unknown figure format")
    one_error(capsys, [*plot, str(tmp_path / "no" / "p.png")], "does not exist")
    cal_args = ["calibrate", "umbmark", "--optiodom", "x", "--write-robot"]
    one_error(capsys, [*cal_args, str(afile / "r.toml")], "is not a folder")
    one_error(capsys, [*cal_args, str(log), "--force"], "a robot file is TOML")
    robot_args = ["calibrate", "robot", "--optiodom", "x", "-o"]
    one_error(capsys, [*robot_args, str(afile / "r.toml")], "is not a folder")
    one_error(capsys, [*robot_args, str(mine), "--force"], "is not an earlier odokit robot")
    repro = ["reproduce", "chong-kleeman-1997", "-o"]
    one_error(capsys, [*repro, str(afile), "--force"], "is not an earlier odokit")
    one_error(capsys, [*repro, str(tmp_path / "no" / "r")], "does not exist")
    one_error(capsys, ["demo", "-o", str(afile / "r")], "is not a folder")
    assert snapshot(tmp_path) == before


def test_reproduce_replaces_its_earlier_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rep"
    argv = ["reproduce", "chong-kleeman-1997", "--runs", "50", "--partitions", "5", "-o", str(out)]
    assert main(argv) == 0
    first = snapshot(out)
    assert sorted(first) == ["chong_kleeman_1997.csv", "chong_kleeman_1997.md"]
    one_error(capsys, argv, "exists; pass --force")
    assert main([*argv, "--seed", "3", "--force"]) == 0
    assert sorted(snapshot(out)) == sorted(first) and snapshot(out) != first
    assert sorted(os.listdir(tmp_path)) == ["rep"]  # no staging area left


def test_a_figure_merely_titled_odokit_is_not_odokits(tmp_path: Path) -> None:
    """The mark is the metadata entry odokit writes (PNG Software, PDF Creator), not the word
    anywhere: a user's figure titled "odokit run 3" is theirs."""
    import matplotlib.pyplot as plt

    for fmt in ("png", "pdf", "svg"):
        p = tmp_path / f"mine.{fmt}"
        fig = plt.figure(figsize=(1, 1))
        fig.savefig(p, format=fmt, metadata={"Title": "odokit run 3"})
        plt.close(fig)
        assert not is_output_of_kind(p, "figure"), fmt


def test_save_figure_writes_formats_without_metadata_too(tmp_path: Path) -> None:
    """matplotlib refuses metadata for jpg, tif, webp: save_figure passes it where taken."""
    import matplotlib.pyplot as plt

    from odokit.plot import save_figure

    fig = plt.figure(figsize=(1, 1))
    save_figure(fig, tmp_path / "f.jpg", format="jpg")
    plt.close(fig)
    assert (tmp_path / "f.jpg").read_bytes()[:2] == b"\xff\xd8"


def test_the_nav2_and_robot_localization_exports_are_replaced_with_force(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The second `export nav2-amcl ... --force` said the file "appeared while odokit was
    writing it"; a .json name wrote YAML."""
    from odokit.cli import main

    for target in ("nav2-amcl", "robot-localization"):
        out = tmp_path / f"{target}.yaml"
        argv = ["export", target, "--robot", str(robot_file), "-o", str(out)]
        assert main(argv) == 0 and main([*argv, "--force"]) == 0, capsys.readouterr().err
        one_error(capsys, [*argv[:-1], str(tmp_path / "x.json")], "an export is YAML")
    other = tmp_path / "robot-localization.yaml"
    argv = ["export", "nav2-amcl", "--robot", str(robot_file), "-o", str(other), "--force"]
    one_error(capsys, argv, "is not an earlier `odokit export nav2-amcl`")
