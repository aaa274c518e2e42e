"""What odokit recognises as its own earlier outputs, by kind (:data:`KINDS`), by their
content: the part of :mod:`odokit.io.outputs` that says what ``--force`` may replace.

Import from :mod:`odokit.io.outputs`, which re-exports these names.
"""

from __future__ import annotations

import hashlib
import json
import os
import tomllib
import zipfile
from pathlib import Path

from odokit.errors import OutputError

__all__ = [
    "CSV_HEADER",
    "FIGURE_FORMATS",
    "FIGURE_MARK",
    "FOLDER_KINDS",
    "KINDS",
    "MANIFEST",
    "ROBOT_HEADER",
    "ROS2_CONTROL_HEADER",
    "TRAJECTORY_FORMATS",
    "TUM_HEADER",
    "VALIDATION_HEADER",
    "described",
    "is_empty_dir",
    "is_output_of_kind",
    "write_manifest",
]

CSV_HEADER = "t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt"
# the first line of odokit's TUM trajectories (a comment, which evo's reader skips)
TUM_HEADER = "# odokit trajectory: timestamp tx ty tz qx qy qz qw"
# the first line of every robot file odokit writes (then ": how")
ROBOT_HEADER = "# odokit robot description"
# what odokit writes into its figures' metadata (PNG Software, PDF/SVG/PS Creator), and the
# bytes by which each format carries it (a user's figure titled "odokit run 3" is not odokit's)
FIGURE_MARK = "odokit"
FIGURE_MARKS = {
    ".png": b"tEXtSoftware\x00" + FIGURE_MARK.encode(),
    ".pdf": b"/Creator (" + FIGURE_MARK.encode() + b")",
    ".svg": b"<dc:creator>\n     <cc:Agent>\n      <dc:title>"
    + FIGURE_MARK.encode()
    + b"</dc:title>",
    ".eps": b"%%Creator: " + FIGURE_MARK.encode() + b"\n",
    ".ps": b"%%Creator: " + FIGURE_MARK.encode() + b"\n",
}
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
# the first lines of ``odokit export nav2-amcl`` and ``robot-localization`` (kind export-yaml)
EXPORT_HEADERS = ("# odokit export nav2-amcl", "# odokit export robot-localization")
KINDS = (
    "trajectory",
    "robot",
    "figure",
    "report",
    "reproduce",
    "rosbag",
    "validation",
    "ros2-control",
    "export-yaml",
    "example-data",
)
FOLDER_KINDS = ("report", "reproduce", "rosbag", "example-data")
# the manifest of a folder output recognised by it (``example-data``): the kind and the
# SHA-256 of every file odokit wrote there
MANIFEST = "odokit-manifest.json"


def described(kind: str) -> str:
    if kind == "ros2-control":
        return "export (ros2-control YAML)"
    if kind == "export-yaml":
        return "export (nav2-amcl or robot-localization YAML)"
    return f"{kind} folder" if kind in ("report", "reproduce", "example-data") else f"{kind} output"


def is_empty_dir(p: Path) -> bool:
    """A real folder (not a link to one) with nothing in it."""
    try:
        return not p.is_symlink() and p.is_dir() and not any(p.iterdir())
    except OSError:
        return False


def _tail(p: Path, n: int = 1 << 16) -> bytes:
    """The last ``n`` bytes (a PDF's document information sits at its end)."""
    try:
        with p.open("rb") as fh:
            fh.seek(max(p.stat().st_size - n, 0))
            return fh.read(n)
    except OSError:
        return b""


def _head(p: Path, n: int = 4096) -> bytes:
    try:
        with p.open("rb") as fh:
            return fh.read(n)
    except OSError:
        return b""


def is_output_of_kind(path: str | os.PathLike[str], kind: str) -> bool:
    """Whether ``path`` is recognisably an output odokit writes as ``kind``.

    A trajectory by its content (the CSV header, the arrays ``t``, ``poses``, ``covs`` of
    an ``.npz``, the TUM file's first line :data:`TUM_HEADER`); a figure by its first bytes
    and odokit's mark in its metadata (:data:`FIGURE_MARK`); a robot TOML by its first line
    (:data:`ROBOT_HEADER`) and its keys (or its ``[drive]`` table's ``type``); a report or
    reproduction folder holding only the files odokit writes there; a ROS 2 bag folder
    (``metadata.yaml`` and ``.db3``/``.mcap`` files only) or a ROS 1 ``.bag`` file; a
    ``ros2-control`` YAML by its first line; an ``example-data`` folder by its manifest
    (:func:`write_manifest`: every file in it listed, with its SHA-256). A symbolic link is
    never an earlier output.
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
        if (
            magic is None
            or not head.startswith(magic)
            or (suffix == ".svg" and b"<svg" not in head)
        ):
            return False
        return FIGURE_MARKS[suffix] in head + _tail(p)  # its metadata: not any figure
    if kind == "robot":
        return _is_robot(p)
    if kind == "validation":
        first = _head(p).decode("utf-8", errors="replace").split("\n", 1)[0].strip()
        return suffix == ".csv" and first == VALIDATION_HEADER
    if kind == "ros2-control":
        return _head(p, len(ROS2_CONTROL_HEADER)) == ROS2_CONTROL_HEADER.encode()
    if kind == "export-yaml":
        return any(_head(p).startswith(h.encode()) for h in EXPORT_HEADERS)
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
    return first == TUM_HEADER


def _is_robot(p: Path) -> bool:
    if p.stat().st_size > 1 << 16:
        return False
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    if not _head(p, len(ROBOT_HEADER)) == ROBOT_HEADER.encode():
        return False  # a robot file of the user's own, written by hand
    drive = data.get("drive")  # a drive's robot file (odokit.io.drive_file)
    return all(k in data for k in ROBOT_KEYS) or (
        isinstance(drive, dict) and isinstance(drive.get("type"), str)
    )


def _is_rosbag(p: Path) -> bool:
    if p.suffix == ".bag":
        return p.is_file() and _head(p, 13) == b"#ROSBAG V2.0\n"
    if not p.is_dir():
        return False
    names = [c for c in p.iterdir()]
    if not any(c.name == "metadata.yaml" for c in names):
        return False
    return all(
        not c.is_symlink()
        and c.is_file()
        and (c.name == "metadata.yaml" or c.suffix in (".db3", ".mcap"))
        for c in names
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
