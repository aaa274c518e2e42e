"""Where odokit writes: the one place output paths are checked and files are written.

Every output goes through :func:`check_output` before the work starts, then through
:func:`atomic_file` (one file) or :func:`atomic_dir` (a folder, or a file that a library
must create itself, such as a bag) while it is written:

* the output's folder must exist and be a folder;
* an output is never the same file as one of the inputs (``os.path.samefile``);
* an existing output is replaced only with ``force``, and even then only when it is
  recognisably an earlier odokit output of the same kind (see :data:`KINDS`): ``--force``
  never replaces an unrelated file or folder;
* the output is built beside its target (a hidden temporary name in the same folder) and
  renamed into place only when complete; on any failure, including ``KeyboardInterrupt``
  and ``SystemExit``, the temporary is removed and an earlier file is left as it was.

Errors are :class:`OutputError`, an :class:`odokit.errors.OdokitInputError`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import tomllib
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from odokit.errors import OutputError

__all__ = [
    "CSV_HEADER",
    "FIGURE_FORMATS",
    "KINDS",
    "atomic_dir",
    "atomic_file",
    "check_output",
    "is_output_of_kind",
]

CSV_HEADER = "t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt"
TRAJECTORY_FORMATS = (".csv", ".npz", ".tum")
# figure formats odokit writes and can recognise again by their first bytes
FIGURE_FORMATS = {
    ".png": b"\x89PNG\r\n\x1a\n",
    ".pdf": b"%PDF-",
    ".svg": b"<?xml",
    ".eps": b"%!PS",
    ".ps": b"%!PS",
}
PNG = FIGURE_FORMATS[".png"]
# the files odokit writes in its folder outputs, each with the bytes it starts with
REPORT_FILES = {
    "report.md": b"# odokit demo report",
    "dead_reckoning.png": PNG,
    "umbmark.png": PNG,
    "trajectories.png": PNG,
    "noise_fit.png": PNG,
    "held_out_day.png": PNG,
    "montecarlo.png": PNG,
}
REPRODUCE_FILES = {
    "chong_kleeman_1997.md": b"# Chong & Kleeman 1997, Tables 1-7, reproduced by odokit",
    "chong_kleeman_1997.csv": b"table,column,quantity,",
}
ROBOT_KEYS = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")
# the per-run table of ``odokit validate -o FILE.csv``
VALIDATION_HEADER = (
    "run,group,kind,nees,inside_95,position_error_m,heading_error_rad,"
    "clock_offset_s,clock_offset_se_s,clock_rate,ekf_nees_mean,ekf_inside_95,ekf_samples"
)
KINDS = ("trajectory", "robot", "figure", "report", "reproduce", "rosbag", "validation")
TMP_PREFIX = ".odokit-tmp-"


def check_output(
    path: str | os.PathLike[str],
    *,
    kind: str,
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    name: str = "--output",
) -> Path:
    """Check an output path before any work; returns it as a :class:`~pathlib.Path`.

    Parameters
    ----------
    path : path-like
        The output (a file, or a folder for the kinds ``report``, ``reproduce`` and
        ``rosbag`` not ending in ``.bag``).
    kind : str
        One of :data:`KINDS`; says which existing outputs ``force`` may replace.
    force : bool
        Replace an existing output, if it is an earlier odokit output of this ``kind``.
    inputs : iterable of path-like
        The command's inputs (``None`` entries are skipped); the output may be none of them.
    name : str
        The option that gave ``path``, for the messages.

    Raises
    ------
    OutputError
        If the folder is missing or is not a folder, the output is one of the inputs, the
        format is unknown, or an output exists and may not be replaced.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> check_output(d / "traj.csv", kind="trajectory").name
    'traj.csv'
    >>> check_output(d / "missing" / "traj.csv", kind="trajectory")
    Traceback (most recent call last):
    ...
    odokit.errors.OutputError: --output ...: folder ... does not exist
    """
    if kind not in KINDS:
        raise OutputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    text = os.fspath(path)
    if not text.strip():
        raise OutputError(f"{name}: expected a path, got {text!r}")
    p = Path(text)
    _check_format(p, kind, name)
    parent = p.parent
    if not parent.exists():
        raise OutputError(f"{name} {p}: folder {parent} does not exist")
    if not parent.is_dir():
        raise OutputError(f"{name} {p}: {parent} is not a folder")
    for inp in inputs:
        if inp is not None and _same(p, Path(os.fspath(inp))):
            raise OutputError(f"{name} {p} is the input {os.fspath(inp)}; choose another output")
    if p.is_dir() and kind in ("report", "reproduce", "rosbag") and not any(p.iterdir()):
        return p  # an empty folder holds nothing to lose
    if os.path.lexists(p):
        if not is_output_of_kind(p, kind):
            raise OutputError(
                f"{p} exists and is not an earlier odokit {kind} output; odokit replaces "
                "only those (with --force): remove it yourself or choose another output"
            )
        if not force:
            raise OutputError(f"{p} exists; pass --force to overwrite it")
    return p


def _check_format(p: Path, kind: str, name: str) -> None:
    suffix = p.suffix.lower()
    if kind == "trajectory" and suffix not in TRAJECTORY_FORMATS:
        raise OutputError(
            f"{name} {p}: unknown output format {suffix!r} (expected .csv, .npz, .tum)"
        )
    if kind == "figure" and suffix not in FIGURE_FORMATS:
        raise OutputError(
            f"{name} {p}: unknown figure format {suffix!r} (expected {', '.join(FIGURE_FORMATS)})"
        )


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def _head(p: Path, n: int = 4096) -> bytes:
    try:
        with p.open("rb") as fh:
            return fh.read(n)
    except OSError:
        return b""


def is_output_of_kind(path: str | os.PathLike[str], kind: str) -> bool:
    """Whether ``path`` is recognisably an output odokit writes as ``kind``.

    A trajectory by its content (the CSV header, the arrays ``t``, ``poses``, ``covs`` of
    an ``.npz``, eight numbers per line of TUM); a figure by its first bytes; a robot TOML
    by its keys; a report or reproduction folder holding only the files odokit writes
    there; a ROS 2 bag folder (``metadata.yaml`` and ``.db3``/``.mcap`` files only) or a
    ROS 1 ``.bag`` file.
    """
    p = Path(os.fspath(path))
    if p.is_symlink():
        return False
    if kind in ("report", "reproduce"):
        files = REPORT_FILES if kind == "report" else REPRODUCE_FILES
        return p.is_dir() and all(_is_file_of(c, files) for c in p.iterdir())
    if kind == "rosbag":
        return _is_rosbag(p)
    if not p.is_file():
        return False
    suffix = p.suffix.lower()
    if kind == "figure":
        head = _head(p)
        magic = FIGURE_FORMATS.get(suffix)
        return (
            magic is not None and head.startswith(magic) and (suffix != ".svg" or b"<svg" in head)
        )
    if kind == "robot":
        return _is_robot(p)
    if kind == "validation":
        first = _head(p).decode("utf-8", errors="replace").split("\n", 1)[0].strip()
        return suffix == ".csv" and first == VALIDATION_HEADER
    return _is_trajectory(p, suffix)


def _is_file_of(c: Path, files: dict[str, bytes]) -> bool:
    """A plain file of the folder output, by its name and its first bytes."""
    start = files.get(c.name)
    return start is not None and c.is_file() and not c.is_symlink() and _head(c).startswith(start)


def _is_trajectory(p: Path, suffix: str) -> bool:
    if suffix == ".npz":
        try:
            with zipfile.ZipFile(p) as z:
                return set(z.namelist()) == {"t.npy", "poses.npy", "covs.npy"}
        except (OSError, zipfile.BadZipFile):
            return False
    head = _head(p).decode("utf-8", errors="replace")
    first = head.split("\n", 1)[0].strip()
    if suffix == ".csv":
        return first == CSV_HEADER
    if not head:  # a TUM file of no poses
        return True
    fields = first.split()
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return len(fields) == 8


def _is_robot(p: Path) -> bool:
    if p.stat().st_size > 1 << 16:
        return False
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return all(k in data for k in ROBOT_KEYS)


def _is_rosbag(p: Path) -> bool:
    if p.suffix == ".bag":
        return p.is_file() and _head(p, 13) == b"#ROSBAG V2.0\n"
    if not p.is_dir():
        return False
    names = [c for c in p.iterdir()]
    if not any(c.name == "metadata.yaml" for c in names):
        return False
    return all(
        c.is_file() and (c.name == "metadata.yaml" or c.suffix in (".db3", ".mcap")) for c in names
    )


def _oserror(p: Path, exc: OSError) -> OutputError:
    return OutputError(f"{p}: cannot write: {exc.strerror or exc}")


def _mode_for(p: Path) -> int:
    """The permission bits of the output: those of the file it replaces, else 0o666 less
    the umask (what ``open`` would give)."""
    try:
        return os.stat(p).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success it is flushed, synced
    and renamed onto ``path`` (``os.replace``); on any exception, ``KeyboardInterrupt``
    and ``SystemExit`` included, it is removed and ``path`` is left as it was.

    ``mode`` is ``"w"`` (text; ``kwargs`` go to :func:`open`, e.g. ``newline=""``) or
    ``"wb"``.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_file(p) as fh:
    ...     _ = fh.write("done\\n")
    >>> p.read_text()
    'done\\n'
    """
    if mode not in ("w", "wb"):
        raise OutputError(f"mode must be 'w' or 'wb', got {mode!r}")
    p = Path(os.fspath(path))
    try:
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f"{TMP_PREFIX}{p.name}.")
    except OSError as exc:
        raise _oserror(p, exc) from exc
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(p))
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _sync_dir(p.parent)


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike[str], *, create: bool = True) -> Iterator[Path]:
    """A staging path beside ``path`` to build a folder output in (created when ``create``;
    with ``create=False`` it does not exist yet, for writers that insist on creating it,
    such as a bag writer, or for a file). On success the staged folder or file takes the
    place of ``path`` (an earlier one is removed only then); on any exception the staging
    area is removed and ``path`` is left as it was.

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "report"
    >>> with atomic_dir(out) as d:
    ...     _ = (d / "report.md").write_text("# hi\\n")
    >>> sorted(c.name for c in out.iterdir())
    ['report.md']
    """
    p = Path(os.fspath(path))
    try:
        area = Path(tempfile.mkdtemp(dir=p.parent, prefix=f"{TMP_PREFIX}{p.name}."))
    except OSError as exc:
        raise _oserror(p, exc) from exc
    staged = area / p.name
    try:
        if create:
            staged.mkdir()
        yield staged
        if not os.path.lexists(staged):
            raise OutputError(f"{p}: nothing was written")
        _swap(staged, p, area / ".previous")
    finally:
        shutil.rmtree(area, ignore_errors=True)
    _sync_dir(p.parent)


def _swap(staged: Path, target: Path, backup: Path) -> None:
    """Put ``staged`` in the place of ``target``; an earlier ``target`` is moved to
    ``backup`` first and moved back if the second rename fails."""
    if not os.path.lexists(target) or (staged.is_file() and not target.is_dir()):
        os.replace(staged, target)
        return
    os.replace(target, backup)
    try:
        os.replace(staged, target)
    except BaseException:
        os.replace(backup, target)
        raise


def _sync_dir(folder: Path) -> None:
    """fsync a folder so that a rename in it survives a crash (where the OS allows it)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
