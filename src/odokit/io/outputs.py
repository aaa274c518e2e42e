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

Errors are :class:`OutputError`, an :class:`odokit.errors.OdokitInputError`. What is
recognised as an earlier output lives in :mod:`odokit.io._kinds`, the renames that never
clobber in :mod:`odokit.io._renames`; both are re-exported here.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from odokit.errors import EarlierOutputKept, OutputError
from odokit.io._kinds import (
    CSV_HEADER,
    FIGURE_FORMATS,
    FIGURE_MARK,
    FOLDER_KINDS,
    KINDS,
    MANIFEST,
    REPORT_FILES,
    REPRODUCE_FILES,
    ROBOT_HEADER,
    ROBOT_KEYS,
    ROS2_CONTROL_HEADER,
    TRAJECTORY_FORMATS,
    TUM_HEADER,
    VALIDATION_HEADER,
    described,
    is_empty_dir,
    is_output_of_kind,
    write_manifest,
)
from odokit.io._renames import commit_dir, commit_file, rename_noreplace

__all__ = [
    "CSV_HEADER",
    "FIGURE_FORMATS",
    "FIGURE_MARK",
    "FOLDER_KINDS",
    "KINDS",
    "MANIFEST",
    "REPORT_FILES",
    "REPRODUCE_FILES",
    "ROBOT_HEADER",
    "ROBOT_KEYS",
    "ROS2_CONTROL_HEADER",
    "TRAJECTORY_FORMATS",
    "TUM_HEADER",
    "VALIDATION_HEADER",
    "atomic_dir",
    "atomic_file",
    "check_output",
    "is_output_of_kind",
    "rename_noreplace",
    "write_manifest",
]

TMP_PREFIX = ".odokit-tmp-"
# a ROS 2 bag read from one of its storage files is read from its folder too
BAG_STORAGE_SUFFIXES = (".db3", ".mcap")
# what a write that fails for want of room or permission raises: reported naming the file
WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO, errno.EACCES, errno.EPERM}
)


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
    if kind in FOLDER_KINDS and is_empty_dir(p):
        return p  # an empty folder holds nothing to lose
    if os.path.lexists(p):
        if not is_output_of_kind(p, kind):
            raise OutputError(
                f"{p} exists and is not an earlier odokit {described(kind)}; odokit replaces "
                "only those (with --force): remove it yourself or choose another output"
            )
        if not force:
            raise OutputError(f"{p} exists; pass --force to overwrite it")
    return p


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


# the text outputs' formats, by the name's ending (a robot file written as x.json was TOML)
TEXT_FORMATS = {
    "robot": ("a robot file", "TOML", (".toml",)),
    "validation": ("the per-run table", "CSV", (".csv",)),
    "ros2-control": ("an export", "YAML", (".yaml", ".yml")),
    "export-yaml": ("an export", "YAML", (".yaml", ".yml")),
}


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
    if kind in TEXT_FORMATS:
        noun, fmt, want = TEXT_FORMATS[kind]
        if suffix not in want:
            raise OutputError(
                f"{name} {p}: {noun} is {fmt}: give a name ending {' or '.join(want)} (a "
                f"{suffix + ' name' if suffix else 'name with no ending'} would hide its format)"
            )


def _same(a: Path, b: Path) -> bool:
    """The same file by device and inode (a hard link is the input)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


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
        commit_file(tmp, p, kind if force else None)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and (not in_body or exc.errno in WRITE_ERRNOS):
            raise _oserror(p, exc) from exc
        raise
    _sync_dir(p.parent)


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
        commit_dir(staged, p, area / f".previous-{p.name}", kind if force else None)
    except BaseException as exc:
        keep = isinstance(exc, EarlierOutputKept)
        if isinstance(exc, OSError) and (not in_body or exc.errno in WRITE_ERRNOS):
            raise _oserror(p, exc) from exc
        raise
    finally:
        if area is not None and not keep:
            shutil.rmtree(area, ignore_errors=True)
    _sync_dir(p.parent)


def _sync_dir(folder: Path) -> None:
    """fsync a folder so that a rename in it survives a crash (where the OS allows it)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
