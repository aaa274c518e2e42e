"""The checks every CSV reader of odokit makes, in one place.

Files are read as bytes, gzip-compressed or not (told by the gzip magic number, so the
name does not matter), decoded as UTF-8 with a byte-order mark ignored. Rows are
numbered as in the file, the header being row 1; blank rows are skipped (and counted).
Every error is a :class:`DataFormatError` that names the file and, for a row, its
number: a file that cannot be opened, corrupt or truncated gzip data, bytes that are not
UTF-8, a row with more or fewer fields than the header, a cell that is not a number or
not finite. Only regular files are read (:func:`open_regular`): a FIFO, a device such as
``/dev/zero`` or a folder is refused before a byte is read.
"""

from __future__ import annotations

import gzip
import io
import os
import re
import stat
import sys
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from odokit.core.checks import FloatArray
from odokit.errors import DataFormatError

__all__ = ["Chunk", "CsvFile", "decode", "open_regular"]

GZIP_MAGIC = b"\x1f\x8b"
BOM = "\ufeff"
# a cell that is a plain integer (cumulative counts are read exactly from such cells)
_INTEGER = re.compile(r"[+-]?[0-9]{1,40}")
# what a damaged gzip stream raises while it is read
GZIP_ERRORS = (EOFError, zlib.error, gzip.BadGzipFile)


def decode(path: Path, raw: bytes, first_row: int = 1) -> str:
    """``raw`` (lines of ``path`` from row ``first_row``) as text; the row of a byte that
    is not UTF-8 is named."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        row = first_row + raw.count(b"\n", 0, exc.start)
        raise DataFormatError(
            f"{path}: row {row} is not UTF-8 text (byte {raw[exc.start]:#04x}); "
            "save the file as UTF-8"
        ) from None


def read_bytes(path: Path) -> bytes:
    """The whole content of ``path``, decompressed if it is gzip."""
    with open_binary(path) as fh:
        try:
            return fh.read()
        except GZIP_ERRORS as exc:
            raise DataFormatError(f"{path}: corrupt or truncated gzip data ({exc})") from None


def open_regular(path: Path, what: str = "file") -> BinaryIO:
    """``path`` opened for reading bytes if it is a regular file (a link to one too);
    else a :class:`DataFormatError`: a FIFO would block and a device such as
    ``/dev/zero`` never ends. Checked on the opened descriptor (opened without blocking),
    so the file read is the file checked."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a FIFO, a device)"
            raise DataFormatError(f"{path}: cannot read: {kind}; give a {what}")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def open_binary(path: Path) -> BinaryIO:
    """``path`` opened for reading bytes, through gzip if it starts with gzip's magic;
    a regular file only (:func:`open_regular`)."""
    fh = open_regular(path)
    try:
        magic = fh.read(2)
        fh.seek(0)
    except OSError as exc:
        fh.close()
        raise DataFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if magic == GZIP_MAGIC:
        fh.close()
        return gzip.open(path, "rb")  # type: ignore[return-value]
    if path.suffix.lower() == ".gz":
        fh.close()
        raise DataFormatError(f"{path}: not a gzip file (it does not start with gzip's magic)")
    return fh


@dataclass(frozen=True)
class Chunk:
    """Consecutive data rows: their text (rows joined by newlines) and their numbers in
    the file."""

    text: str
    rows: Sequence[int]

    @property
    def lines(self) -> list[str]:
        return self.text.split("\n")


class CsvFile:
    """A comma-separated file with a header line, read chunk by chunk (use ``with``)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fh = open_binary(self.path)
        try:
            self.header = self._read_header()
        except BaseException:
            self._fh.close()
            raise
        self._row = 2  # the next row's number

    def _read_header(self) -> list[str]:
        first = self._readlines(None, 1)
        text = decode(self.path, first[0] if first else b"").lstrip(BOM).strip()
        if not text:
            raise DataFormatError(f"{self.path}: empty file (expected a header line)")
        header = [h.strip() for h in text.split(",")]
        dup = sorted({h for h in header if h and header.count(h) > 1})
        if dup:
            raise DataFormatError(f"{self.path}: header names column(s) {', '.join(dup)} twice")
        return header

    def __enter__(self) -> CsvFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self._fh.close()

    def _readlines(self, hint: int | None, row: int) -> list[bytes]:
        try:
            return [self._fh.readline()] if hint is None else self._fh.readlines(hint)
        except GZIP_ERRORS as exc:
            raise DataFormatError(
                f"{self.path}: corrupt or truncated gzip data after row {row - 1} ({exc})"
            ) from None

    def column_index(self, names: Sequence[str], what: str = "") -> list[int]:
        """The positions of the columns ``names``; an error naming the missing ones."""
        missing = [c for c in names if c not in self.header]
        if missing:
            raise DataFormatError(
                f"{self.path}: header lacks column(s) {', '.join(missing)} "
                f"({what + ', ' if what else ''}has {','.join(self.header) or 'nothing'})"
            )
        return [self.header.index(c) for c in names]

    def _read(self, size: int, row: int) -> bytes:
        try:
            return self._fh.read(size)
        except GZIP_ERRORS as exc:
            raise DataFormatError(
                f"{self.path}: corrupt or truncated gzip data after row {row - 1} ({exc})"
            ) from None

    def chunks(self, size_hint: int = 1 << 22) -> Iterator[Chunk]:
        """The data rows, about ``size_hint`` bytes at a time (whole lines), each row with
        as many fields as the header (blank rows skipped)."""
        buf = b""
        while True:
            # the lines ``readlines(size_hint)`` gives: up to the first to take the total
            # over size_hint bytes (the chunks, hence the results, as they always were)
            cut = buf.find(b"\n", size_hint) + 1
            if cut == 0:
                more = self._read(size_hint, self._row)
                if more:
                    buf += more
                    continue
                if not buf:
                    return
                cut = len(buf)
            raw, buf = buf[:cut], buf[cut:]
            text = decode(self.path, raw, self._row).removesuffix("\n")
            chunk = self._check_fields(raw, text)
            if chunk.rows:
                yield chunk

    def _check_fields(self, raw: bytes, text: str) -> Chunk:
        """The chunk of ``text``, read from ``raw``, after counting each row's fields."""
        buf = np.frombuffer(raw, dtype=np.uint8)
        ends = np.flatnonzero(buf == ord("\n"))
        if not raw.endswith(b"\n"):
            ends = np.append(ends, buf.size)
        commas = np.flatnonzero(buf == ord(","))
        first, n = self._row, len(self.header) - 1
        self._row += ends.size
        # n commas per row: row i's are commas[n i : n i + n], after row i - 1's newline
        # and before row i's
        if commas.size == n * ends.size and (
            n == 0 or (np.all(commas[n - 1 :: n] < ends) and np.all(commas[n::n] > ends[:-1]))
        ):
            return Chunk(text, range(first, first + ends.size))
        lines = text.split("\n")
        keep = [i for i, ln in enumerate(lines) if ln.strip()]
        for i in keep:
            got = lines[i].count(",") + 1
            if got != n + 1:
                more = "more" if got > n + 1 else "fewer"
                raise DataFormatError(
                    f"{self.path}: row {first + i} has {got} fields, {more} than the header's "
                    f"{n + 1} ({','.join(self.header)})"
                )
        return Chunk("\n".join(lines[i] for i in keep), [first + i for i in keep])

    def numbers(self, chunk: Chunk, columns: Sequence[str]) -> FloatArray:
        """The columns ``columns`` of a chunk as finite floats, shape (rows, columns)."""
        idx = self.column_index(columns)
        data = _parse_compiled(chunk, len(self.header), idx)
        try:
            if data is None:
                data = np.loadtxt(
                    io.StringIO(chunk.text),
                    delimiter=",",
                    usecols=idx,
                    ndmin=2,
                    comments=None,
                    dtype=np.float64,
                )
        except ValueError:
            data = self._numbers_slowly(chunk, idx)
        bad = np.argwhere(~np.isfinite(data))
        if bad.size:
            i, j = bad[0]
            raise DataFormatError(
                f"{self.path}: row {chunk.rows[i]}, column {columns[j]} is {data[i, j]} "
                "(expected a finite number)"
            )
        return data

    def integers(self, chunk: Chunk, columns: Sequence[str]) -> NDArray[Any] | None:
        """The columns ``columns`` of a chunk as exact integers, shape (rows, columns):
        int64, or Python ints beyond it; None if a cell is not a plain integer
        (``[+-]digits``, at most 40 digits), the caller reading floats then."""
        idx = self.column_index(columns)
        try:
            out: NDArray[Any] = np.loadtxt(
                io.StringIO(chunk.text),
                delimiter=",",
                usecols=idx,
                ndmin=2,
                comments=None,
                dtype=np.int64,
            )
            return out
        except ValueError:
            pass
        cells = [[ln.split(",")[k].strip() for k in idx] for ln in chunk.lines]
        if not all(_INTEGER.fullmatch(c) for row in cells for c in row):
            return None
        return np.array([[int(c) for c in row] for row in cells], dtype=object)

    def _numbers_slowly(self, chunk: Chunk, idx: list[int]) -> FloatArray:
        out = np.empty((len(chunk.lines), len(idx)))
        for i, ln in enumerate(chunk.lines):
            cells = ln.split(",")
            for j, k in enumerate(idx):
                out[i, j] = number(self.path, chunk.rows[i], self.header[k], cells[k])
        return out


def number(path: Path, row: int, column: str, text: str) -> float:
    """The cell ``text`` as a float; an error naming the file, row and column."""
    s = text.strip()
    try:
        return float(s)
    except ValueError:
        what = "empty" if not s else f"not a number: {s[:40]!r}"
        raise DataFormatError(f"{path}: row {row}, column {column} is {what}") from None


# ------------------------------------------------------- compiled (numba) number parsing
# With numba loaded already (``odokit[fast]``, e.g. by ``odokit dead-reckon`` on a long
# log), the cells of a chunk in the plainest form, ``[+-]digits[.digits][e[+-]digits]``
# with at most 2**53 as the digits' integer and a power of ten within 1e-22..1e22, are
# parsed by one compiled pass: that integer times or divided by the power of ten, both
# exact, is one correctly rounded operation (Clinger 1990), the very double ``float`` and
# ``np.loadtxt`` give. A chunk with any other cell is parsed by ``np.loadtxt`` as before.
_COMPILED: list[Callable[..., Any]] = []
_POW10 = np.array([10.0**i for i in range(23)])


def _parse_compiled(chunk: Chunk, fields: int, idx: list[int]) -> FloatArray | None:
    """The columns ``idx`` of a chunk of rows of ``fields`` fields, or None when numba is
    not loaded or a cell is not in the plain form (the caller parses it then)."""
    if not _COMPILED:
        if "numba" not in sys.modules or len(chunk.text) < 1 << 17:  # numba loaded, long
            return None
        from numba import njit

        _COMPILED.append(njit(cache=True)(_nb_parse))
    where = np.full(fields, -1, dtype=np.int64)
    where[idx] = np.arange(len(idx))
    out = np.empty((len(chunk.rows), len(idx)))
    buf = np.frombuffer(chunk.text.encode("utf-8"), dtype=np.uint8)
    ok: bool = _COMPILED[0](buf, where, _POW10, out)
    return out if ok else None


def _nb_parse(buf, where, pow10, out):  # type: ignore[no-untyped-def]
    """Parse ``buf`` (rows joined by newlines, fields by commas) into ``out``: field ``f``
    into column ``where[f]`` (skipped if negative); False at a cell outside the plain form."""
    row, col, pos, n = 0, 0, 0, buf.size
    while pos <= n:
        if row >= out.shape[0] or col >= where.size:
            return False
        j = where[col]
        if j < 0:
            while pos < n and buf[pos] != 44 and buf[pos] != 10:
                pos += 1
        else:
            neg = pos < n and buf[pos] == 45
            if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                pos += 1
            m, e, digits = 0, 0, 0
            dot = False
            while pos < n:
                c = buf[pos]
                if 48 <= c <= 57:
                    m = m * 10 + (c - 48)
                    digits += 1
                    e -= 1 if dot else 0
                    if m > 9007199254740992:  # 2**53
                        return False
                elif c == 46 and not dot:
                    dot = True
                else:
                    break
                pos += 1
            if digits == 0:
                return False
            if pos < n and (buf[pos] == 101 or buf[pos] == 69):  # e, E
                pos += 1
                sign = -1 if pos < n and buf[pos] == 45 else 1
                if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                    pos += 1
                x, xd = 0, 0
                while pos < n and 48 <= buf[pos] <= 57 and xd < 6:
                    x, xd = x * 10 + (buf[pos] - 48), xd + 1
                    pos += 1
                if xd == 0:
                    return False
                e += sign * x
            if m != 0 and (e > 22 or e < -22):
                return False
            v = 0.0 if m == 0 else float(m) * pow10[e] if e >= 0 else float(m) / pow10[-e]
            out[row, j] = -v if neg else v
        if pos < n and buf[pos] == 44:
            col += 1
        elif pos >= n or buf[pos] == 10:
            if col != where.size - 1:
                return False
            row, col = row + 1, 0
        else:
            return False
        pos += 1
    return row == out.shape[0]
