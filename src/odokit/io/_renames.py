"""The final renames of :mod:`odokit.io.outputs`, which never replace what appeared at
the target while the output was written (another program, a concurrent odokit run).

Import from :mod:`odokit.io.outputs`; :func:`commit_file` and :func:`commit_dir` are what
its ``atomic_file`` and ``atomic_dir`` end with.
"""

from __future__ import annotations

import ctypes
import errno
import os
import sys
from collections.abc import Callable
from pathlib import Path

from odokit.errors import EarlierOutputKept, OutputError
from odokit.io._kinds import described, is_empty_dir, is_output_of_kind

__all__ = ["appeared", "changed", "commit_dir", "commit_file", "rename_noreplace"]


def appeared(p: Path) -> OutputError:
    return OutputError(
        f"{p} appeared while odokit was writing it (another program or odokit run); it "
        "was left as it is and nothing was written: choose another output"
    )


def changed(p: Path, kind: str) -> OutputError:
    return OutputError(
        f"{p} changed while odokit was writing it and is no longer an earlier odokit "
        f"{described(kind)}; it was left as it is and nothing was written"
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
    if os.path.lexists(d) and not is_empty_dir(Path(d)):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), d)
    try:
        os.rename(s, d)
    except OSError as exc:
        if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), d) from exc
        raise


def commit_file(tmp: Path, p: Path, kind: str | None) -> None:
    """``tmp`` onto ``p``: never over anything when ``kind`` is None, else only over an
    earlier odokit output of ``kind``."""
    for _ in range(3):
        if kind is not None and os.path.lexists(p):
            if not is_output_of_kind(p, kind):
                raise changed(p, kind)
            os.replace(tmp, p)  # the remaining window: since the check just above
            return
        try:
            rename_noreplace(tmp, p)
            return
        except FileExistsError:
            if kind is None:
                raise appeared(p) from None
    raise appeared(p)


def commit_dir(staged: Path, target: Path, backup: Path, kind: str | None) -> None:
    """Put ``staged`` in the place of ``target`` (see :func:`atomic_dir`)."""
    for _ in range(3):
        if is_empty_dir(target):  # nothing to lose, and rename(2) fails if it fills up
            try:
                if staged.is_dir():
                    os.rename(staged, target)
                    return
                os.rmdir(target)
            except OSError as exc:
                if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                    raise appeared(target) from None
                raise
        if not os.path.lexists(target):
            try:
                rename_noreplace(staged, target)
                return
            except FileExistsError:
                if kind is None:
                    raise appeared(target) from None
                continue
        if kind is None:
            raise appeared(target)
        if not is_output_of_kind(target, kind):
            raise changed(target, kind)
        if not staged.is_dir() and not target.is_dir():  # a file (a ROS 1 bag)
            os.replace(staged, target)  # the window of atomic_file
            return
        os.rename(target, backup)  # out of the way, and out of others' reach
        if not is_output_of_kind(backup, kind):  # changed in the instant before
            _put_back(backup, target)
            raise changed(target, kind)
        try:
            rename_noreplace(staged, target)
        except BaseException:
            _put_back(backup, target)
            raise
        return
    raise appeared(target)


def _put_back(backup: Path, target: Path) -> None:
    try:
        rename_noreplace(backup, target)
    except OSError:
        raise EarlierOutputKept(
            f"{target}: something appeared there while odokit was replacing it; the earlier "
            f"output is kept in {backup}"
        ) from None
