"""Trajectories with covariance out, chosen by the file's extension.

* ``.csv``: ``t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt`` (world frame, m,
  rad; theta accumulated);
* ``.npz``: arrays ``t`` (N,), ``poses`` (N, 3), ``covs`` (N, 3, 3);
* ``.tum``: the TUM trajectory format that evo reads, ``timestamp tx ty tz qx qy qz qw``.

Numbers are written with ``%.17g`` (every double read back exactly). The file is written
beside its target and renamed into place by :meth:`TrajectoryWriter.close` only (see
:mod:`odokit.io.outputs`): a run that fails or is interrupted leaves no partial file, and
an earlier file is left as it was.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import zipfile
from collections.abc import Iterable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from odokit.core.checks import FloatArray
from odokit.errors import OutputError
from odokit.io._format import expect_numbers, format_g17, uses_compiled, write_g17
from odokit.io.outputs import CSV_HEADER, TUM_HEADER, atomic_file, check_output

__all__ = ["TrajectoryWriter", "format_rows"]

# the .npz members and the trailing shape of each (rows lead)
NPZ_ARRAYS: dict[str, tuple[int, ...]] = {"t": (), "poses": (3,), "covs": (3, 3)}
_IU = [0, 1, 2, 4, 5, 8]  # xx, xy, xt, yy, yt, tt of a flattened 3 x 3 covariance


def format_rows(table: FloatArray, sep: str) -> str:
    """The rows of a 2-D table as text, ``%.17g`` separated by ``sep``, one line each: the
    same text as ``np.savetxt(fh, table, fmt="%.17g", delimiter=sep)``, about twice as
    fast (vectorized, :mod:`odokit.io._format`), ten times compiled with numba.

    Examples
    --------
    >>> format_rows(np.array([[0.1, -0.0], [1e300, 2.0]]), ",")
    '0.10000000000000001,-0\\n1.0000000000000001e+300,2\\n'
    """
    return format_g17(table, sep)


def _write_rows(fh: IO[bytes], table: FloatArray, sep: str) -> None:
    """:func:`format_rows` into a binary file, about 8192 numbers at a time by numpy or
    2**18 compiled: the text in memory stays small (a few MB at most)."""
    block = 1 << 18 if uses_compiled(table.size) else 8192
    rows = max(1, block // max(1, table.shape[1]))
    for i in range(0, table.shape[0], rows):
        write_g17(fh, table[i : i + rows], sep)


@dataclass
class TrajectoryWriter:
    """Writes ``(t, poses, covs)`` chunks to ``.csv``, ``.npz`` or ``.tum``, atomically.

    The output is checked when the writer is made (:func:`odokit.io.outputs.check_output`:
    format, folder, not one of ``inputs``, ``force`` replaces only an earlier trajectory).
    Use it as a context manager: the file appears on a clean exit and not at all on an
    exception; or call :meth:`close` to commit and :meth:`abort` to discard.
    """

    path: Path
    force: bool = False
    inputs: Iterable[str | os.PathLike[str] | None] = ()
    _fh: IO[Any] | None = field(default=None, init=False, repr=False)
    _ctx: AbstractContextManager[IO[Any]] | None = field(default=None, init=False, repr=False)
    # .npz: each array's rows spooled to an unnamed file beside the output, so that memory
    # stays bounded at any length; the archive is assembled from them at close
    _spools: list[IO[bytes]] = field(default_factory=list, init=False, repr=False)
    _rows: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.path = check_output(
            self.path, kind="trajectory", force=self.force, inputs=tuple(self.inputs)
        )
        self.kind = self.path.suffix.lower()

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif exc is not None:
            self._finish_failed(exc)  # a failed write (disk full) is raised naming the file
        else:
            self.abort(exc_type, exc, tb)

    def _open(self) -> IO[Any]:
        if self._fh is None:
            # the text is ASCII, written as bytes
            self._ctx = atomic_file(self.path, "wb", force=self.force, kind="trajectory")
            self._fh = self._ctx.__enter__()
            if self.kind in (".csv", ".tum"):
                header = CSV_HEADER if self.kind == ".csv" else TUM_HEADER
                self._fh.write((header + "\n").encode("ascii"))
        return self._fh

    def expect_rows(self, rows: int) -> None:
        """Announce about ``rows`` rows to come in chunks of any size: a long CSV or TUM
        trajectory is then formatted by the compiled path when numba is installed (loaded
        now, :func:`odokit.io._format.expect_numbers`); the text is the same."""
        if self.kind != ".npz":
            expect_numbers(rows * 10)

    def write(self, t: FloatArray, poses: FloatArray, covs: FloatArray) -> None:
        """Append a chunk: ``t`` shape (N,), ``poses`` (N, 3), ``covs`` (N, 3, 3)."""
        if self.kind == ".npz":
            self._spool(t, poses, covs)
            return
        fh = self._open()
        if self.kind == ".csv":
            table = np.empty((t.shape[0], 10))
            table[:, 0] = t
            table[:, 1:4] = poses
            table[:, 4:] = covs.reshape(-1, 9)[:, _IU]
            _write_rows(fh, table, ",")
        else:  # TUM: quaternion of a yaw rotation
            half = 0.5 * poses[:, 2]
            z = np.zeros_like(half)
            table = np.column_stack(
                (t, poses[:, 0], poses[:, 1], z, z, z, np.sin(half), np.cos(half))
            )
            _write_rows(fh, table, " ")

    def close(self) -> None:
        """Finish the file and rename it into place (if that fails, e.g. the disk is
        full, the temporary is removed and the error raised)."""
        try:
            fh = self._open()
            if self.kind == ".npz":
                self._write_npz(fh)
        except BaseException as exc:
            self._finish_failed(exc)
            raise
        ctx, self._ctx, self._fh = self._ctx, None, None
        if ctx is not None:
            ctx.__exit__(None, None, None)

    def _spool(self, t: FloatArray, poses: FloatArray, covs: FloatArray) -> None:
        try:
            if not self._spools:
                self._spools = [tempfile.TemporaryFile(dir=self.path.parent) for _ in NPZ_ARRAYS]
            for fh, a in zip(self._spools, (t, poses, covs), strict=True):
                fh.write(np.ascontiguousarray(a, dtype="<f8").tobytes())
        except OSError as exc:  # the disk is full: the output named, the spools gone
            self._close_spools()
            raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from exc
        self._rows += t.shape[0]

    def _write_npz(self, fh: IO[Any]) -> None:
        """The archive ``np.savez`` writes (stored, not compressed, zip64 for any size),
        each member an ``.npy`` header and then its spooled rows, copied a block at a time."""
        with zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name, shape in NPZ_ARRAYS.items():
                spool = self._spools[list(NPZ_ARRAYS).index(name)] if self._spools else None
                header = {"descr": "<f8", "fortran_order": False, "shape": (self._rows, *shape)}
                with zf.open(f"{name}.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array_header_2_0(member, header)
                    if spool is not None:
                        spool.seek(0)
                        shutil.copyfileobj(spool, member, 1 << 20)
        self._close_spools()

    def _close_spools(self) -> None:
        for spool in self._spools:
            spool.close()
        self._spools, self._rows = [], 0

    def _finish_failed(self, exc: BaseException) -> None:
        """Hand the failure to the temporary's context, which removes it; its error (the
        file named) replaces ``exc`` when it says more."""
        ctx, self._ctx, self._fh = self._ctx, None, None
        self._close_spools()
        if ctx is not None:
            ctx.__exit__(type(exc), exc, exc.__traceback__)

    def abort(
        self,
        exc_type: type[BaseException] | None = None,
        exc: BaseException | None = None,
        tb: TracebackType | None = None,
    ) -> None:
        """Discard what was written: no file appears, an earlier one stays as it was."""
        ctx, self._ctx, self._fh = self._ctx, None, None
        self._close_spools()
        if ctx is not None:
            err = exc if exc is not None else RuntimeError("aborted")
            with contextlib.suppress(BaseException):
                ctx.__exit__(type(err), err, tb)
