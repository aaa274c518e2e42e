"""Where odokit writes: the one place output paths are checked and files are written.

Every output goes through :func:`check_output` before the work starts, then through
:func:`atomic_file` (one file) or :func:`atomic_dir` (a folder, or a file that a library
must create itself, such as a bag) while it is written:

* the output's folder must exist and be a folder;
* an output never is, contains or lies inside one of the inputs (real paths compared,
  symbolic links resolved, hard links by ``os.path.samefile``; a ROS 2 bag given by its
  ``.db3``/``.mcap`` file stands for its folder too), nor is it the current folder;
* an existing output is replaced only with ``force``, and even then only when it is
  recognisably an earlier odokit output of the same kind (see :data:`KINDS`), never a
  symbolic link: ``--force`` never replaces an unrelated file or folder;
* the output is built beside its target (a hidden temporary name in the same folder) and
  renamed into place only when complete; on any failure, including ``KeyboardInterrupt``
  and ``SystemExit``, the temporary is removed and an earlier file is left as it was;
* the final rename never replaces what appeared at the target meanwhile (another program,
  or a concurrent odokit run): without ``force`` it is a rename that fails if the target
  exists (:func:`rename_noreplace`); with ``force`` the target is checked again right
  before the rename (see :func:`atomic_file` for the window that remains);
* a write that fails (disk full, read-only file system) is an :class:`OutputError`
  naming the file.

Errors are :class:`OutputError`, an :class:`odokit.errors.OdokitInputError`.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import os
import secrets
import shutil
import sys
import tomllib
import zipfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from odokit.errors import OdokitInputError

__all__ = [
    "CSV_HEADER",
    "FIGURE_FORMATS",
    "KINDS",
    "OutputError",
    "atomic_dir",
    "atomic_file",
    "check_output",
    "is_output_of_kind",
    "rename_noreplace",
    "write_manifest",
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
# the first line of ``odokit export ros2-control``'s YAML
ROS2_CONTROL_HEADER = "# odokit export ros2-control"
KINDS = (
    "trajectory",
    "robot",
    "figure",
    "report",
    "reproduce",
    "rosbag",
    "validation",
    "ros2-control",
    "example-data",
)
FOLDER_KINDS = ("report", "reproduce", "rosbag", "example-data")
TMP_PREFIX = ".odokit-tmp-"
# the manifest of a folder output recognised by it (``example-data``): the kind and the
# SHA-256 of every file odokit wrote there
MANIFEST = "odokit-manifest.json"
# a ROS 2 bag read from one of its storage files is read from its folder too
BAG_STORAGE_SUFFIXES = (".db3", ".mcap")
# what a write that fails for want of room or permission raises: reported naming the file
WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO, errno.EACCES, errno.EPERM}
)


class OutputError(OdokitInputError):
    """An output that odokit refuses to write (the message names the path and why)."""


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
    odokit.io.outputs.OutputError: --output ...: folder ... does not exist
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
        if inp is not None:
            _check_not_input(p, Path(os.fspath(inp)), name)
    real = Path(os.path.realpath(p))
    cwd = Path(os.path.realpath(os.getcwd()))
    if real == cwd or real in cwd.parents:
        raise OutputError(f"{name} {p} is the current folder or holds it; choose another output")
    if p.is_symlink():
        raise OutputError(
            f"{p} is a symbolic link; odokit never replaces one (not even with --force): "
            "remove it yourself or choose another output"
        )
    if kind in FOLDER_KINDS and _is_empty_dir(p):
        return p  # an empty folder holds nothing to lose
    if os.path.lexists(p):
        if not is_output_of_kind(p, kind):
            raise OutputError(
                f"{p} exists and is not an earlier odokit {_described(kind)}; odokit replaces "
                "only those (with --force): remove it yourself or choose another output"
            )
        if not force:
            raise OutputError(f"{p} exists; pass --force to overwrite it")
    return p


def _described(kind: str) -> str:
    if kind == "ros2-control":
        return "export (ros2-control YAML)"
    return f"{kind} folder" if kind in ("report", "reproduce", "example-data") else f"{kind} output"


def _is_empty_dir(p: Path) -> bool:
    """A real folder (not a link to one) with nothing in it."""
    try:
        return not p.is_symlink() and p.is_dir() and not any(p.iterdir())
    except OSError:
        return False


def _input_paths(inp: Path) -> list[Path]:
    """The real paths an input occupies: itself and, for a ROS 2 bag's storage file, the
    bag's folder (a reader of ``bag/x.db3`` reads ``bag/metadata.yaml`` too)."""
    real = Path(os.path.realpath(inp))
    if real.suffix.lower() in BAG_STORAGE_SUFFIXES:
        return [real, real.parent]
    return [real]


def _check_not_input(p: Path, inp: Path, name: str) -> None:
    """Refuse an output that is, contains or lies inside the input ``inp``."""
    out = Path(os.path.realpath(p))
    shown = os.fspath(inp)
    for i in _input_paths(inp):
        if out == i or _same(out, i):
            raise OutputError(f"{name} {p} is the input {shown}; choose another output")
        if out in i.parents:
            raise OutputError(f"{name} {p} contains the input {shown}; choose another output")
        if i in out.parents:
            raise OutputError(f"{name} {p} lies inside the input {shown}; choose another output")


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
    """The same file by device and inode (a hard link is the input)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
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
    ROS 1 ``.bag`` file; a ``ros2-control`` YAML by its first line; an ``example-data``
    folder by its manifest (:func:`write_manifest`: every file in it listed, with its
    SHA-256). A symbolic link is never an earlier output.
    """
    p = Path(os.fspath(path))
    if p.is_symlink():
        return False
    if kind == "example-data":
        return _matches_manifest(p, kind)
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
    if kind == "ros2-control":
        return _head(p, len(ROS2_CONTROL_HEADER)) == ROS2_CONTROL_HEADER.encode()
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


def _sha256(p: Path) -> str:
    h = hashlib.sha256()
    with p.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _tree(folder: Path) -> dict[str, Path] | None:
    """Every file under ``folder`` by its relative POSIX path; None if anything in it is
    neither a real folder nor a regular file (a link, a FIFO, ...)."""
    files: dict[str, Path] = {}
    for root, dirs, names in os.walk(folder):
        for d in dirs:
            if os.path.islink(os.path.join(root, d)):
                return None
        for n in names:
            c = Path(root, n)
            if c.is_symlink() or not c.is_file():
                return None
            files[c.relative_to(folder).as_posix()] = c
    return files


def write_manifest(folder: str | os.PathLike[str], kind: str) -> Path:
    """Write ``folder/odokit-manifest.json``: the ``kind`` and the SHA-256 of every file in
    ``folder``, by which :func:`is_output_of_kind` recognises the folder later. Written
    last, into a folder being built (``atomic_dir``)."""
    d = Path(os.fspath(folder))
    tree = _tree(d)
    if tree is None:
        raise OutputError(f"{d}: a folder output may hold only folders and regular files")
    files = {k: _sha256(v) for k, v in sorted(tree.items()) if k != MANIFEST}
    doc = {"odokit": kind, "files": files}
    (d / MANIFEST).write_text(json.dumps(doc, indent=1) + "\n")
    return d / MANIFEST


def _matches_manifest(p: Path, kind: str) -> bool:
    """A real folder whose manifest says ``kind`` and lists exactly its files, unchanged."""
    if p.is_symlink() or not p.is_dir():
        return False
    m = p / MANIFEST
    try:
        if m.is_symlink() or not m.is_file() or m.stat().st_size > 1 << 16:
            return False
        doc = json.loads(m.read_text())
        tree = _tree(p)
        if not isinstance(doc, dict) or doc.get("odokit") != kind or tree is None:
            return False
        files = doc.get("files")
        if not isinstance(files, dict) or set(files) != set(tree) - {MANIFEST}:
            return False
        return all(_sha256(tree[k]) == v for k, v in files.items())
    except (OSError, UnicodeDecodeError, ValueError):
        return False


def _oserror(p: Path, exc: OSError) -> OutputError:
    return OutputError(f"{p}: cannot write: {exc.strerror or exc}")


def _appeared(p: Path) -> OutputError:
    return OutputError(
        f"{p} appeared while odokit was writing it (another program or odokit run); it "
        "was left as it is and nothing was written: choose another output"
    )


def _changed(p: Path, kind: str) -> OutputError:
    return OutputError(
        f"{p} changed while odokit was writing it and is no longer an earlier odokit "
        f"{_described(kind)}; it was left as it is and nothing was written"
    )


# ---------------------------------------------------------------- renames that never clobber
AT_FDCWD = -100
RENAME_NOREPLACE = 1
_UNSUPPORTED = frozenset({errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP})
_NO_LINKS = frozenset(
    {errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.ENOSYS, errno.EMLINK, errno.EXDEV}
)
_renameat2_fn: list[Callable[..., int] | None] = []


def _renameat2() -> Callable[..., int] | None:
    """glibc's ``renameat2`` (Linux >= 3.15), or None."""
    if not _renameat2_fn:
        fn = None
        if sys.platform.startswith("linux"):
            try:
                fn = ctypes.CDLL(None, use_errno=True).renameat2
                fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
                fn.argtypes += [ctypes.c_uint]
                fn.restype = ctypes.c_int
            except (OSError, AttributeError):
                fn = None
        _renameat2_fn.append(fn)
    return _renameat2_fn[0]


def rename_noreplace(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
    """Rename ``src`` (a file or a folder) to ``dst``, failing with ``FileExistsError`` if
    ``dst`` exists (a file, a folder, a link, even a dangling one): never replaces it.

    In order: ``renameat2(RENAME_NOREPLACE)`` (Linux; atomic); for a file, ``os.link``
    then ``os.unlink`` of ``src`` (``link`` fails if ``dst`` exists; atomic on POSIX file
    systems with hard links); for a folder, ``rename``, which fails if ``dst`` is a file,
    a link or a folder that is not empty (POSIX), so that at worst an *empty* folder that
    appeared meanwhile is replaced. Only where none of these is available (a file system
    without hard links nor ``renameat2``) does a check of ``dst`` precede a plain rename.
    """
    s, d = os.fspath(src), os.fspath(dst)
    fn = _renameat2()
    if fn is not None:
        if fn(AT_FDCWD, os.fsencode(s), AT_FDCWD, os.fsencode(d), RENAME_NOREPLACE) == 0:
            return
        err = ctypes.get_errno()
        if err == errno.EEXIST:
            raise FileExistsError(err, os.strerror(err), d)
        if err not in _UNSUPPORTED:
            raise OSError(err, os.strerror(err), d)
    if not os.path.isdir(s):
        try:
            os.link(s, d, follow_symlinks=False)
        except FileExistsError:
            raise
        except OSError as exc:
            if exc.errno not in _NO_LINKS:
                raise
        else:
            os.unlink(s)
            return
        if os.path.lexists(d):  # no atomic way on this file system: check, then rename
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), d)
        os.rename(s, d)
        return
    if os.path.lexists(d) and not _is_empty_dir(Path(d)):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), d)
    try:
        os.rename(s, d)
    except OSError as exc:
        if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), d) from exc
        raise


def _mode_for(p: Path) -> int:
    """The permission bits of the output: those of the file it replaces, else 0o666 less
    the umask (what ``open`` would give)."""
    try:
        return os.stat(p).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _temp_name(p: Path) -> Path:
    """A hidden name beside ``p`` that nothing has (random; creation is exclusive)."""
    return p.parent / f"{TMP_PREFIX}{p.name}.{secrets.token_hex(6)}"


def _create(tmp: Path) -> int:
    """Create the file ``tmp``, which must not exist, for writing (owner only until the
    output's permissions are set)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    return os.open(tmp, flags | getattr(os, "O_BINARY", 0), 0o600)


def _create_dir(area: Path) -> None:
    """Create the folder ``area``, which must not exist (owner only)."""
    os.mkdir(area, 0o700)


def _check_force(force: bool, kind: str | None) -> None:
    if force and kind not in KINDS:
        raise OutputError(f"force needs the kind of output it may replace, got {kind!r}")


@contextlib.contextmanager
def atomic_file(
    path: str | os.PathLike[str],
    mode: str = "w",
    *,
    force: bool = False,
    kind: str | None = None,
    **kwargs: Any,
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success it is flushed, synced
    and renamed onto ``path``; on any exception, ``KeyboardInterrupt`` and ``SystemExit``
    included, it is removed and ``path`` is left as it was.

    ``mode`` is ``"w"`` (text; ``kwargs`` go to :func:`open`, e.g. ``newline=""``) or
    ``"wb"``. The temporary is created inside the ``try`` that removes it (its name is
    chosen first), so that not even a signal arriving as it is created leaves it behind.

    The final rename never replaces a file that appeared at ``path`` meanwhile: without
    ``force`` it is :func:`rename_noreplace` (an existing ``path`` is an
    :class:`OutputError`, and nothing is written); with ``force``, what is at ``path`` is
    checked again right before ``os.replace`` to be an earlier odokit output of ``kind``.
    A window remains between that check and the rename (a few system calls, no work of
    odokit's): a file put there by another program in that instant would be replaced.
    A write that fails (disk full, ...) is an :class:`OutputError` naming ``path``.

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
    _check_force(force, kind)
    p = Path(os.fspath(path))
    tmp: Path | None = None
    in_body = False
    try:
        fd = -1
        for _ in range(100):
            tmp = _temp_name(p)
            try:
                fd = _create(tmp)
                break
            except FileExistsError:  # not ours: never removed
                tmp = None
        if tmp is None:
            raise OutputError(f"{p}: cannot create a temporary file beside it")
        fh = os.fdopen(fd, mode, **kwargs)
        in_body = True
        try:
            yield fh
        except BaseException:
            # the body's error is the one reported, not the close's flush of its buffer
            # (which fails again when the disk is full); the descriptor is closed anyway
            with contextlib.suppress(OSError, ValueError):
                fh.close()
            raise
        in_body = False
        with fh:
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(p))
        _commit_file(tmp, p, kind if force else None)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and (not in_body or exc.errno in WRITE_ERRNOS):
            raise _oserror(p, exc) from exc
        raise
    _sync_dir(p.parent)


def _commit_file(tmp: Path, p: Path, kind: str | None) -> None:
    """``tmp`` onto ``p``: never over anything when ``kind`` is None, else only over an
    earlier odokit output of ``kind``."""
    for _ in range(3):
        if kind is not None and os.path.lexists(p):
            if not is_output_of_kind(p, kind):
                raise _changed(p, kind)
            os.replace(tmp, p)  # the remaining window: since the check just above
            return
        try:
            rename_noreplace(tmp, p)
            return
        except FileExistsError:
            if kind is None:
                raise _appeared(p) from None
    raise _appeared(p)


class _KeptEarlier(OutputError):
    """The earlier output could not be put back: it is kept in the staging area."""


@contextlib.contextmanager
def atomic_dir(
    path: str | os.PathLike[str],
    *,
    create: bool = True,
    force: bool = False,
    kind: str | None = None,
) -> Iterator[Path]:
    """A staging path beside ``path`` to build a folder output in (created when ``create``;
    with ``create=False`` it does not exist yet, for writers that insist on creating it,
    such as a bag writer, or for a file). On success the staged folder or file takes the
    place of ``path``; on any exception the staging area is removed and ``path`` is left
    as it was.

    Only nothing or an empty folder at ``path`` is replaced, unless ``force``: then an
    earlier odokit output of ``kind`` too. The rename onto ``path`` never replaces what
    appeared meanwhile (:func:`rename_noreplace`; for a folder, POSIX ``rename`` itself
    fails over a file, a link or a folder that is not empty). With ``force`` the earlier
    output is first renamed into the staging area and checked there again, where no other
    program looks for it, and moved back if it is no longer odokit's: the window of
    :func:`atomic_file` is closed for folders (a program that has the folder open, or
    is inside it, can still write into it; its file then goes with the folder).

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "report"
    >>> with atomic_dir(out) as d:
    ...     _ = (d / "report.md").write_text("# hi\\n")
    >>> sorted(c.name for c in out.iterdir())
    ['report.md']
    """
    _check_force(force, kind)
    p = Path(os.fspath(path))
    area: Path | None = None
    keep = False
    in_body = False
    try:
        for _ in range(100):
            area = _temp_name(p)
            try:
                _create_dir(area)
                break
            except FileExistsError:  # not ours: never removed
                area = None
        if area is None:
            raise OutputError(f"{p}: cannot create a temporary folder beside it")
        staged = area / p.name
        if create:
            staged.mkdir()
        in_body = True
        yield staged
        in_body = False
        if not os.path.lexists(staged):
            raise OutputError(f"{p}: nothing was written")
        _commit_dir(staged, p, area / f".previous-{p.name}", kind if force else None)
    except BaseException as exc:
        keep = isinstance(exc, _KeptEarlier)
        if isinstance(exc, OSError) and (not in_body or exc.errno in WRITE_ERRNOS):
            raise _oserror(p, exc) from exc
        raise
    finally:
        if area is not None and not keep:
            shutil.rmtree(area, ignore_errors=True)
    _sync_dir(p.parent)


def _commit_dir(staged: Path, target: Path, backup: Path, kind: str | None) -> None:
    """Put ``staged`` in the place of ``target`` (see :func:`atomic_dir`)."""
    for _ in range(3):
        if _is_empty_dir(target):  # nothing to lose, and rename(2) fails if it fills up
            try:
                if staged.is_dir():
                    os.rename(staged, target)
                    return
                os.rmdir(target)
            except OSError as exc:
                if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                    raise _appeared(target) from None
                raise
        if not os.path.lexists(target):
            try:
                rename_noreplace(staged, target)
                return
            except FileExistsError:
                if kind is None:
                    raise _appeared(target) from None
                continue
        if kind is None:
            raise _appeared(target)
        if not is_output_of_kind(target, kind):
            raise _changed(target, kind)
        if not staged.is_dir() and not target.is_dir():  # a file (a ROS 1 bag)
            os.replace(staged, target)  # the window of atomic_file
            return
        os.rename(target, backup)  # out of the way, and out of others' reach
        if not is_output_of_kind(backup, kind):  # changed in the instant before
            _put_back(backup, target)
            raise _changed(target, kind)
        try:
            rename_noreplace(staged, target)
        except BaseException:
            _put_back(backup, target)
            raise
        return
    raise _appeared(target)


def _put_back(backup: Path, target: Path) -> None:
    try:
        rename_noreplace(backup, target)
    except OSError:
        raise _KeptEarlier(
            f"{target}: something appeared there while odokit was replacing it; the earlier "
            f"output is kept in {backup}"
        ) from None


def _sync_dir(folder: Path) -> None:
    """fsync a folder so that a rename in it survives a crash (where the OS allows it)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
