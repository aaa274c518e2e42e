"""Reader of OptiOdom runs (Sousa et al. 2022): encoder ticks with OptiTrack ground truth.

A *set* is a folder ``<id>/`` with ``<id>_metadata.csv`` and ``<id>_run-NN.csv`` files
(optionally gzip-compressed, ``.csv.gz``). Metadata rows: ``type`` (``diff``), ``ngear``,
``encRes`` (ticks per wheel revolution = ngear x encRes), ``Li`` (wheel base, m), ``Di``
(wheel diameters, m, RIGHT first, then left), ``N`` (runs), ``L`` (square side, m).
Run rows, one per cycle, no header: ``t, x_gt, y_gt, theta_gt, ticks_right,
ticks_left``; ticks are increments over the cycle ending at ``t``; the ground truth is
relative to the start pose, its heading unwrapped.

A plain CSV for data in another format (:func:`read_run_csv`): a header line with the
columns ``t, x, y, theta, ticks_left, ticks_right`` (any order, more columns ignored),
one row per sample, ticks as increments, ground truth relative to the start.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from odokit.core.checks import FloatArray, quoted
from odokit.core.plausibility import check_truth
from odokit.core.robot import DiffDrive
from odokit.errors import DataFormatError, ImplausibleInputError, OdokitInputError
from odokit.io._csv import BOM, CsvFile, decode, read_bytes

__all__ = [
    "OptiOdomRun",
    "OptiOdomSet",
    "RunGroup",
    "RunSources",
    "bundled_set_dirs",
    "read_run_csv",
    "read_run_groups",
    "read_set",
    "run_sources",
]


@dataclass(frozen=True)
class OptiOdomRun:
    """One run: ground truth and encoder tick increments at the same instants.

    Attributes
    ----------
    name : str
    t : ndarray, shape (N + 1,)
    gt : ndarray, shape (N + 1, 3)
        Ground-truth pose ``[x, y, theta]`` relative to the start.
    ticks_left, ticks_right : ndarray, shape (N,)
        Tick increments of each sample (the cycle ending at ``t[1:]``).
    path : str
        The file it was read from ("" if none): what refusals name.
    """

    name: str
    t: FloatArray
    gt: FloatArray
    ticks_left: FloatArray
    ticks_right: FloatArray
    path: str = ""

    def wheel_distances(self, robot: DiffDrive) -> tuple[FloatArray, FloatArray]:
        return robot.wheel_distances(self.ticks_left, self.ticks_right)

    @property
    def sense(self) -> str:
        """ "cw" or "ccw" from the sign of the ground truth's total turn (its heading
        unwrapped: one kept in (-pi, pi] turns as far)."""
        return "ccw" if np.unwrap(self.gt[:, 2])[-1] > 0 else "cw"


@dataclass(frozen=True)
class OptiOdomSet:
    """A set of runs and the robot parameters its metadata gives."""

    path: Path
    set_id: str
    kind: str
    ticks_per_rev: float
    wheel_base: float
    right_diameter: float
    left_diameter: float
    side: float | None
    runs: tuple[OptiOdomRun, ...]

    def robot(self) -> DiffDrive:
        return DiffDrive(
            self.wheel_base, self.left_diameter, self.right_diameter, self.ticks_per_rev
        )


def _open_text(path: Path) -> str:
    """The text of a file, gzip or not (:mod:`odokit.io._csv`), without a byte-order mark."""
    return decode(path, read_bytes(path)).lstrip(BOM)


def _find(directory: Path, stem: str) -> Path | None:
    for suffix in (".csv", ".csv.gz"):
        p = directory / f"{stem}{suffix}"
        if p.exists():
            return p
    return None


def _metadata(path: Path) -> dict[str, list[str]]:
    rows = list(csv.reader(io.StringIO(_open_text(path))))
    meta: dict[str, list[str]] = {}
    for row in rows:
        cells = [c.strip() for c in row]
        if cells and cells[0]:
            meta[cells[0]] = [c for c in cells[1:] if c]
    return meta


def _number(meta: dict[str, list[str]], key: str, path: Path, index: int = 0) -> float:
    vals = meta.get(key)
    if not vals or len(vals) <= index:
        what = {
            "encRes": "the encoder resolution (encRes, ticks per motor revolution)",
            "ngear": "the gear ratio (ngear)",
            "Li": "the wheel base (Li)",
            "Di": "the wheel diameters (Di, right then left)",
        }.get(key, key)
        raise DataFormatError(f"{path}: metadata lacks {what}")
    try:
        v = float(vals[index])
    except ValueError:
        raise DataFormatError(
            f"{path}: metadata {key} is not a number: {quoted(vals[index])}"
        ) from None
    if not (math.isfinite(v) and v > 0):
        raise DataFormatError(f"{path}: metadata {key} must be a positive number, got {v}")
    return v


def _plain_table(text: str, ncol: int) -> tuple[FloatArray, list[int]] | None:
    """numpy's parser on a plain file (no quotes, lines ending in ``\\n``, every non-blank
    line ``ncol`` finite numbers): the same rows as :func:`_table` reads, 5-10 times
    faster; None for anything else, which :func:`_table` reads cell by cell and judges."""
    if '"' in text or "\r" in text:
        return None
    lines = text.split("\n")
    keep = [i for i, line in enumerate(lines) if line.strip()]
    if not keep:
        return None
    try:
        out = np.loadtxt([lines[i] for i in keep], delimiter=",", comments=None, ndmin=2)
    except ValueError:
        return None
    if out.shape != (len(keep), ncol) or not np.all(np.isfinite(out)):
        return None
    return out, [i + 1 for i in keep]


def _table(path: Path, ncol: int) -> tuple[FloatArray, list[int]]:
    """The rows of numbers of a file without a header, and their row numbers."""
    text = _open_text(path)
    plain = _plain_table(text, ncol)
    if plain is not None:
        return plain
    rows = [
        (i, r) for i, r in enumerate(csv.reader(io.StringIO(text))) if any(c.strip() for c in r)
    ]
    if not rows:
        raise DataFormatError(f"{path}: empty file (expected rows of {ncol} numbers)")
    out = np.empty((len(rows), ncol))
    for n, (i, r) in enumerate(rows):
        cells = list(r)
        while cells and not cells[-1].strip():  # trailing empty cells, as spreadsheets add
            cells.pop()
        if len(cells) != ncol or not all(c.strip() for c in cells):
            raise DataFormatError(
                f"{path}: row {i + 1} has {len(cells)} fields "
                f"({sum(1 for c in cells if not c.strip())} empty), expected {ncol} numbers"
            )
        try:
            out[n] = [float(c) for c in cells]
        except ValueError:
            raise DataFormatError(f"{path}: row {i + 1} is not numeric: {quoted(r)}") from None
    bad = np.argwhere(~np.isfinite(out))
    if bad.size:
        n, j = bad[0]
        row = rows[n][0] + 1
        raise DataFormatError(f"{path}: row {row}, column {j + 1} is {out[n, j]} (not finite)")
    return out, [i + 1 for i, _ in rows]


def _run(
    path: Path, table: tuple[FloatArray, list[int]], name: str, ticks_lr: tuple[int, int]
) -> OptiOdomRun:
    data, rows = table
    if data.shape[0] < 2:
        raise DataFormatError(f"{path}: needs at least 2 rows, got {data.shape[0]}")
    t = data[:, 0]
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise DataFormatError(f"{path}: time does not increase at row {rows[k + 1]}")
    try:
        check_truth(t, data[:, 1:4])
    except ImplausibleInputError as exc:
        k = exc.index or 0
        msg = str(exc).replace(f"sample {k}", f"row {rows[k]}", 1)
        raise ImplausibleInputError(
            f"{path}: {msg}", k, exc.quantity, exc.detail, exc.value
        ) from None
    left, right = data[1:, ticks_lr[0]].copy(), data[1:, ticks_lr[1]].copy()
    return OptiOdomRun(name, t, data[:, 1:4].copy(), left, right, str(path))


def read_set(directory: str | Path) -> OptiOdomSet:
    """Read one OptiOdom set folder (metadata plus its runs)."""
    d = Path(directory)
    if not d.is_dir():
        raise DataFormatError(f"{d}: not a folder (expected an OptiOdom set folder)")
    set_id = d.name
    meta_path = _find(d, f"{set_id}_metadata")
    if meta_path is None:
        raise DataFormatError(f"{d}: no {set_id}_metadata.csv")
    meta = _metadata(meta_path)
    kind = (meta.get("type") or [""])[0]
    if kind != "diff":
        raise DataFormatError(f"{meta_path}: type is {quoted(kind)}; only 'diff' is supported")
    ticks = _number(meta, "ngear", meta_path) * _number(meta, "encRes", meta_path)
    base = _number(meta, "Li", meta_path)
    d_right = _number(meta, "Di", meta_path, 0)
    d_left = _number(meta, "Di", meta_path, 1)
    side = _number(meta, "L", meta_path) if meta.get("L") else None
    files = sorted(
        p for p in d.iterdir() if re.fullmatch(rf"{re.escape(set_id)}_run-\d+\.csv(\.gz)?", p.name)
    )
    if not files:
        raise DataFormatError(f"{d}: no {set_id}_run-NN.csv files")
    runs = []
    for p in files:
        name = p.name.split(".")[0]
        runs.append(_run(p, _table(p, 6), name, (5, 4)))  # columns: ..., right, left
    parent = d.parent.name if d.parent.name in ("square", "circular", "ivanjko") else ""
    return OptiOdomSet(d, set_id, parent, ticks, base, d_right, d_left, side, tuple(runs))


def read_run_csv(path: str | Path) -> OptiOdomRun:
    """Read one run from a plain CSV with a header (module docstring)."""
    need = ["t", "x", "y", "theta", "ticks_left", "ticks_right"]
    with CsvFile(path) as f:
        f.column_index(need, what=f"expected {', '.join(need)}")
        chunks = list(f.chunks())
        parts = [f.numbers(chunk, need) for chunk in chunks]
    if not parts:
        raise DataFormatError(f"{f.path}: no data rows")
    rows = [r for chunk in chunks for r in chunk.rows]
    return _run(f.path, (np.concatenate(parts), rows), f.path.stem, (4, 5))


# recording day -> the bundled folder holding its sets
BUNDLED_DAYS = {"2020-12": "data/optiodom", "2020-06": "data/optiodom_2020_06"}


def bundled_set_dirs(kind: str | None = None, day: str = "2020-12") -> list[Path]:
    """The OptiOdom sets shipped with odokit.

    ``kind``: square, circular or ivanjko (None: all three). ``day``: the recording day,
    ``"2020-12"`` (the December 2020 sets: 1.7 m squares, the calibration data of the demo)
    or ``"2020-06"`` (the June 2020 sets of the same robot: 0.75 m squares, circles, lines and
    turns; held out for validation).
    """
    if day not in BUNDLED_DAYS:
        raise DataFormatError(f"Expected `day` to be one of {', '.join(BUNDLED_DAYS)}, got {day!r}")
    if kind is not None and kind not in ("square", "circular", "ivanjko"):
        raise DataFormatError(f"Expected `kind` to be square, circular or ivanjko, got {kind!r}")
    root = Path(str(resources.files("odokit").joinpath(BUNDLED_DAYS[day])))
    kinds = [kind] if kind else ["square", "circular", "ivanjko"]
    out: list[Path] = []
    for k in kinds:
        out += sorted(p for p in (root / k).iterdir() if p.is_dir())
    return out


class RunSources(NamedTuple):
    """Where runs with ground truth come from: OptiOdom set ``folders`` or plain CSV run
    ``files`` (one of the two), as :func:`run_sources` finds them; ``file_sets``, the files
    by recording set (each file its own set when empty)."""

    folders: tuple[Path, ...] = ()
    files: tuple[Path, ...] = ()
    file_sets: tuple[tuple[Path, ...], ...] = ()

    def csv_sets(self) -> tuple[tuple[Path, ...], ...]:
        """The CSV files by recording set: :attr:`file_sets`, or each file alone."""
        return self.file_sets or tuple((f,) for f in self.files)


class RunGroup(NamedTuple):
    """Runs read together: an OptiOdom set (its ``kind``, id as ``name``, the nominal
    ``robot`` of its metadata and its square ``side``), or the runs of one set of plain CSV
    files (kind ``"run"``, no robot, no side)."""

    kind: str
    name: str
    runs: tuple[OptiOdomRun, ...]
    robot: DiffDrive | None = None
    side: float | None = None


def run_sources(
    *,
    optiodom: Sequence[str | Path] | None = None,
    csv: Sequence[str | Path | Sequence[str | Path]] | None = None,
    bundled: str | None = None,
    day: str = "2020-12",
) -> RunSources:
    """The runs of exactly one of: OptiOdom set folders ``optiodom``, plain CSV runs
    ``csv``, or the sets shipped with odokit of kind ``bundled`` (``"square"``,
    ``"circular"``, ``"ivanjko"`` or ``"all"``) recorded on ``day`` (:func:`bundled_set_dirs`):
    the sources of ``odokit calibrate`` and ``odokit validate``. Each item of ``csv`` is a
    recording set: a path alone (a set of one run) or a sequence of paths (one ``--csv FILE
    ...`` of the command line)."""
    given = [k for k, v in (("optiodom", optiodom), ("csv", csv), ("bundled", bundled)) if v]
    if len(given) != 1:
        raise OdokitInputError(
            f"Expected one of `optiodom`, `csv`, `bundled`, got {', '.join(given) or 'none'}"
        )
    if bundled:
        return RunSources(tuple(bundled_set_dirs(None if bundled == "all" else bundled, day)))
    if optiodom:
        return RunSources(
            _once(tuple(_path(d, "optiodom") for d in _items(optiodom, "optiodom")), "optiodom")
        )
    groups = tuple(
        (_path(g, "csv"),)
        if isinstance(g, str | Path)
        else tuple(_path(f, "csv") for f in _items(g, "csv"))
        for g in _items(csv, "csv")
    )
    empty = [i for i, g in enumerate(groups) if not g]
    if empty:
        raise OdokitInputError(f"Expected `csv[{empty[0]}]` to name at least one file, got none")
    files = _once(tuple(f for g in groups for f in g), "csv")
    return RunSources(files=files, file_sets=groups)


def _items(value: object, name: str) -> Sequence[object]:
    """A sequence of paths (or of sets of paths), a path alone as a sequence of one."""
    if isinstance(value, str | Path):
        return [value]
    if not isinstance(value, Sequence):
        raise OdokitInputError(f"Expected `{name}` to hold paths, got {type(value).__name__}")
    return value


def _path(value: object, name: str) -> Path:
    if not isinstance(value, str | Path) or not str(value):
        raise OdokitInputError(f"Expected `{name}` to hold paths, got {value!r}")
    return Path(value)


def _once(paths: tuple[Path, ...], name: str) -> tuple[Path, ...]:
    """``paths``, refused if one is given twice (the same runs would count as two sets and
    fake a between-set term of zero, or be weighted twice)."""
    seen: dict[Path, Path] = {}
    for p in paths:
        key = p.resolve()
        if key in seen:
            raise OdokitInputError(
                f"Expected each path in `{name}` once, got {seen[key]} and {p} (the same runs "
                "twice would count as two sets, or weigh twice)"
            )
        seen[key] = p
    return paths


def read_run_groups(sources: RunSources) -> Iterator[RunGroup]:
    """The :class:`RunGroup` of each folder (:func:`read_set`) or set of CSV files
    (:func:`read_run_csv`; named by its first file as given, and how many more) of
    ``sources``, in order, read one at a time."""
    for d in sources.folders:
        st = read_set(d)
        yield RunGroup(st.kind or "run", st.set_id, tuple(st.runs), st.robot(), st.side)
    for files in sources.csv_sets():
        runs = tuple(read_run_csv(f) for f in files)
        name = str(files[0]) + (f" (+{len(runs) - 1} more)" if len(runs) > 1 else "")
        yield RunGroup("run", name, runs)
