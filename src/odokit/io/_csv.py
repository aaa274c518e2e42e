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
import zlib
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from odokit.core.checks import FloatArray, quoted
from odokit.errors import DataFormatError
from odokit.io._csv_compiled import parse_compiled

__all__ = ["Chunk", "CsvFile", "decode", "open_regular"]

GZIP_MAGIC = b"\x1f\x8b"
# the longest line read (bytes): longer is no CSV log's line (a 600 MB header, say)
MAX_LINE = 1 << 20
TEXT_PROBE = 4096  # bytes a file is looked at for NUL (binary) before it is read as text
# the longest number read (characters): 17 significant digits and an exponent need 25
MAX_NUMBER = 100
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


def read_bytes(path: Path, limit: int = 1 << 28) -> bytes:
    """The whole content of ``path``, decompressed if it is gzip: at most ``limit`` bytes
    (256 MiB), each line at most :data:`MAX_LINE` (else refused)."""
    with open_binary(path) as fh:
        try:
            raw = fh.read(limit + 1)
        except GZIP_ERRORS as exc:
            raise DataFormatError(f"{path}: corrupt or truncated gzip data ({exc})") from None
    if len(raw) > limit:
        raise DataFormatError(f"{path}: larger than {limit >> 20} MiB: is this the right file?")
    ends = np.flatnonzero(np.frombuffer(raw, dtype=np.uint8) == ord("\n"))
    long = np.flatnonzero(np.diff(ends, prepend=-1, append=len(raw)) > MAX_LINE + 1)
    if long.size:
        raise _too_long(path, int(long[0]) + 1)
    return raw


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


def _utf16_like(head: bytes) -> bool:
    """ASCII text in UTF-16 without a byte order mark: NUL at every other byte (odd places:
    little-endian, even: big-endian) and printable ASCII between (a program's zeros are not)."""
    pairs = len(head) // 2
    if pairs < 2:
        return False
    even, odd = head[0 : 2 * pairs : 2], head[1 : 2 * pairs : 2]
    zeros, chars = (odd, even) if odd.count(0) >= even.count(0) else (even, odd)
    text = sum(c in b"\t\n\r" or 32 <= c < 127 for c in chars)
    return zeros.count(0) >= 0.9 * pairs and text >= 0.9 * pairs


@dataclass(frozen=True)
class Chunk:
    """Consecutive data rows: their text (rows joined by newlines) and their numbers in
    the file."""

    text: str
    rows: Sequence[int]
    # the longest field of each column, in bytes (empty: not measured)
    widest: Sequence[int] = ()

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
        head = self._read(TEXT_PROBE, 1)
        self._fh.seek(0)
        if head[:2] in (b"\xff\xfe", b"\xfe\xff") or _utf16_like(head):
            raise DataFormatError(  # Excel's "Unicode text", Windows' PowerShell redirection
                f"{self.path}: row 1 is not UTF-8 text but UTF-16 (a byte order mark or NUL "
                "bytes between its characters); save the file as UTF-8"
            )
        if b"\0" in head:  # no text holds NUL: an image, an archive, a bag, a program
            raise DataFormatError(
                f"{self.path}: not a text file (NUL bytes in its first {len(head)} bytes): "
                "give a CSV file (a header line, then comma-separated numbers; or a gzip of one)"
            )
        raw = self._readline(1)
        text = decode(self.path, raw).lstrip(BOM).strip()  # not text: refused here
        if b"\r" in raw.rstrip(b"\r\n"):
            raise DataFormatError(
                f"{self.path}: lines end in a carriage return (CR) alone, an old Mac's line "
                "ending; save the file with LF (or CRLF) line endings"
            )
        if not text:
            raise DataFormatError(f"{self.path}: empty file (expected a header line)")
        header = [h.strip() for h in text.split(",")]
        if all(_is_number(h) for h in header):
            raise DataFormatError(
                f"{self.path}: no header line: row 1 holds numbers only ({short(text)}); "
                "the first line must name the columns (say t,ticks_left,ticks_right)"
            )
        # one count of each name (header.count per name was quadratic: 5 s for 20,000)
        dup = sorted(h for h, n in Counter(header).items() if h and n > 1)
        if dup:
            raise DataFormatError(
                f"{self.path}: header names column(s) {short(', '.join(dup))} twice"
            )
        return header

    def __enter__(self) -> CsvFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self._fh.close()

    def _readline(self, row: int) -> bytes:
        """Line ``row`` (the next), at most :data:`MAX_LINE` bytes (else refused)."""
        try:
            line = self._fh.readline(MAX_LINE + 1)
        except GZIP_ERRORS as exc:
            raise DataFormatError(
                f"{self.path}: corrupt or truncated gzip data after row {row - 1} ({exc})"
            ) from None
        if len(line) > MAX_LINE:
            if b"\r" in line.rstrip(b"\r\n"):  # lines ended by CR alone
                return line
            raise _too_long(self.path, row)
        return line

    def column_index(self, names: Sequence[str], what: str = "") -> list[int]:
        """The positions of the columns ``names``; an error naming the missing ones."""
        missing = [c for c in names if c not in self.header]
        sep = next(
            (s for s in (";", "\t", "|") if len(self.header) == 1 and s in self.header[0]), ""
        )
        if missing and sep:  # one field holding the names: another separator
            shown = {";": "semicolons", "\t": "tabs", "|": "bars"}[sep]
            raise DataFormatError(
                f"{self.path}: the header is one field separated by {shown} "
                f"({short(self.header[0])}): odokit reads comma-separated files; save it with "
                "commas (a spreadsheet's 'CSV (comma delimited)')"
            )
        if missing:
            raise DataFormatError(
                f"{self.path}: header lacks column(s) {short(', '.join(missing))} "
                f"({what + ', ' if what else ''}has {short(','.join(self.header)) or 'nothing'})"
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
                    if len(buf) - buf.rfind(b"\n") - 1 > MAX_LINE:  # an endless last line
                        raise _too_long(self.path, self._row + buf.count(b"\n"))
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
        long = np.flatnonzero(np.diff(ends, prepend=-1) > MAX_LINE + 1)
        if long.size:
            raise _too_long(self.path, first + int(long[0]))
        self._row += ends.size
        # n commas per row: row i's are commas[n i : n i + n], after row i - 1's newline
        # and before row i's
        if commas.size == n * ends.size and (
            n == 0 or (np.all(commas[n - 1 :: n] < ends) and np.all(commas[n::n] > ends[:-1]))
        ):
            return Chunk(text, range(first, first + ends.size), _widest(ends, commas, n))
        lines = text.split("\n")
        keep = [i for i, ln in enumerate(lines) if ln.strip()]
        for i in keep:
            got = lines[i].count(",") + 1
            if got != n + 1:
                more = "more" if got > n + 1 else "fewer"
                raise DataFormatError(
                    f"{self.path}: row {first + i} has {got} fields, {more} than the header's "
                    f"{n + 1} ({short(','.join(self.header))})"
                )
        cells = [lines[i].split(",") for i in keep]
        widest = [max((len(c[k]) for c in cells), default=0) for k in range(n + 1)]
        return Chunk("\n".join(lines[i] for i in keep), [first + i for i in keep], widest)

    def numbers(self, chunk: Chunk, columns: Sequence[str]) -> FloatArray:
        """The columns ``columns`` of a chunk as finite floats, shape (rows, columns)."""
        idx = self.column_index(columns)
        if chunk.widest and max(chunk.widest[k] for k in idx) > MAX_NUMBER:
            self._refuse_long(chunk, idx)
        data = parse_compiled(chunk.text, len(chunk.rows), len(self.header), idx)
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
            cell = chunk.lines[i].split(",")[idx[j]].strip()
            what = (
                f"{data[i, j]}"
                if cell.lower().lstrip("+-") in ("inf", "infinity", "nan")
                else f"{quoted(cell, 24)}, beyond float64's range (|x| < 1.8e308)"
            )
            raise DataFormatError(
                f"{self.path}: row {chunk.rows[i]}, column {columns[j]} is {what} "
                "(expected a finite number)"
            )
        return data

    def _refuse_long(self, chunk: Chunk, idx: list[int]) -> None:
        """Refuse the first cell of the columns ``idx`` longer than :data:`MAX_NUMBER`."""
        for i, ln in enumerate(chunk.lines):
            cells = ln.split(",")
            for k in idx:
                if len(cells[k].strip()) > MAX_NUMBER:
                    raise DataFormatError(
                        f"{self.path}: row {chunk.rows[i]}, column {self.header[k]} is a "
                        f"number of {len(cells[k].strip())} characters "
                        f"({quoted(cells[k].strip(), 24)}); at most {MAX_NUMBER} are read"
                    )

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


def short(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters (a message quotes a few dozen characters of a
    file, never a whole line)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _widest(ends: NDArray[np.intp], commas: NDArray[np.intp], n: int) -> list[int]:
    """The longest field of each of the ``n + 1`` columns of rows ending at ``ends`` with
    ``n`` commas each (``commas``), in bytes."""
    starts = np.concatenate(([-1], ends[:-1]))
    bounds = np.column_stack([starts, commas.reshape(-1, n), ends]) if n else None
    if bounds is None:
        bounds = np.column_stack([starts, ends])
    widths = np.diff(bounds, axis=1) - 1
    return [int(w) for w in widths.max(axis=0)] if widths.size else [0] * (n + 1)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _too_long(path: Path, row: int) -> DataFormatError:
    return DataFormatError(
        f"{path}: row {row} is longer than {MAX_LINE} bytes (1 MiB), no line of a CSV "
        "log; is this the right file?"
    )


def number(path: Path, row: int, column: str, text: str) -> float:
    """The cell ``text`` as a float; an error naming the file, row and column."""
    s = text.strip()
    if len(s) > MAX_NUMBER:
        raise DataFormatError(
            f"{path}: row {row}, column {column} is a number of {len(s)} characters "
            f"({quoted(s, 24)}); at most {MAX_NUMBER} are read"
        )
    try:
        return float(s)
    except ValueError:
        what = "empty" if not s else f"not a number: {quoted(s)}"
        raise DataFormatError(f"{path}: row {row}, column {column} is {what}") from None
