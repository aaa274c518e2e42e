"""The CLI error contract as a checker, and the hypothesis strategies of the fuzz
(``tests/cli/test_fuzz_cli.py``): malformed logs, fixes, runs, robot files and argument values.
``ODOKIT_FUZZ=long`` selects the long profile.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from odokit.cli import main

LONG = os.environ.get("ODOKIT_FUZZ") == "long"
SCALE = int(os.environ.get("ODOKIT_FUZZ_SCALE", 40 if LONG else 1))
settings.register_profile(
    "fuzz",
    parent=settings.get_profile("odokit"),
    max_examples=15,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "fuzz-long",
    parent=settings.get_profile("fuzz"),
    derandomize=False,
)
FUZZ = settings.get_profile("fuzz-long" if LONG else "fuzz")


def fuzz(n: int = 15) -> settings:
    """The fuzz settings with ``n`` examples by default (``ODOKIT_FUZZ=long``: 40 n, or
    ``ODOKIT_FUZZ_SCALE`` n)."""
    return settings(FUZZ, max_examples=SCALE * n)


# ------------------------------------------------------------------ the contract
def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _reject_constant(name: str) -> float:
    raise AssertionError(f"non-finite {name} in the JSON output")


def _finite_json(value: object) -> None:
    if isinstance(value, float):
        assert math.isfinite(value), value
    elif isinstance(value, dict):
        for v in value.values():
            _finite_json(v)
    elif isinstance(value, list):
        for v in value:
            _finite_json(v)


NON_FINITE = re.compile(r"(?<![A-Za-z])(nan|inf|infinity)(?![A-Za-z])", re.IGNORECASE)


def check(
    capsys: pytest.CaptureFixture[str],
    folder: Path,
    argv: Sequence[str],
    *,
    outputs: Sequence[Path] = (),
    statuses: tuple[int, ...] = (0, 2),
) -> int:
    """Run ``odokit argv`` in-process; assert the contract; return the exit status."""
    capsys.readouterr()
    before = snapshot(folder)
    try:
        code = main(list(argv))
    except BaseException as exc:  # a traceback for the user
        raise AssertionError(f"odokit {list(argv)} raised {type(exc).__name__}: {exc}") from exc
    out, err = capsys.readouterr()
    if "--progress" in argv:  # the bar asked for is drawn on stderr, then wiped with \r
        err = err.rpartition("\r")[2]
    assert code in statuses, (code, argv, err)
    after = snapshot(folder)
    if code == 0:
        assert err == "" or "Traceback" not in err, err
        if "--json" in argv:
            _finite_json(json.loads(out, parse_constant=_reject_constant))
        else:
            assert not NON_FINITE.search(out), (argv, out)
        allowed = {str(p.relative_to(folder)) for p in outputs}
        for name, data in before.items():  # only the outputs may be replaced (--force)
            assert name.split(os.sep)[0] in allowed or after.get(name) == data, f"{name} changed"
        new = set(after) - set(before)
        assert all(n.split(os.sep)[0] in allowed for n in new), (new, allowed)
    else:
        assert err.startswith("odokit: error: ") and err.count("\n") == 1, (argv, err)
        assert after == before, f"files changed on failure: {argv}"
    return code


def workdir(root: Path) -> Path:
    """A fresh folder per example (hypothesis reuses the function-scoped tmp_path)."""
    return Path(tempfile.mkdtemp(dir=root))


# ------------------------------------------------------------------ strategies
GOOD_NUMBER = st.one_of(
    st.floats(-1e3, 1e3, allow_nan=False).map(repr),
    st.integers(-1000, 1000).map(str),
)
BAD_NUMBER = st.sampled_from(
    ["", " ", "nan", "NaN", "inf", "-inf", "1e309", "-1e309", "0x10", "1_0", "abc", "--1",
     "1,2", "1e-320", "\u0661", "+", ".", "1e", "true", "1 2", "\t"]
)  # fmt: skip
# in files: any float, the extremes included
NUMBER = st.one_of(GOOD_NUMBER, GOOD_NUMBER, BAD_NUMBER, st.floats().map(repr))
POSITIVE = st.one_of(st.floats(1e-3, 10.0).map(repr), NUMBER)
# in the flags of predict, systematic, requirement, simulate, plot montecarlo: moderate
# magnitudes only, since extreme ones hit the known causes pinned at the end (KNOWN)
ARG_NUMBER = st.one_of(
    GOOD_NUMBER,
    BAD_NUMBER.filter(lambda v: v != "1e-320"),
    st.floats(-1e6, 1e6).filter(lambda v: v == 0 or abs(v) > 1e-100).map(repr),
)
ARG_POSITIVE = st.one_of(st.floats(1e-3, 10.0).map(repr), ARG_NUMBER)


@st.composite
def csv_text(draw: st.DrawFn, columns: Sequence[str], max_rows: int = 30) -> str:
    """A CSV with (mostly) the header ``columns`` and rows of good and bad cells."""
    header = list(columns)
    mutate = draw(st.sampled_from(["none", "none", "none", "drop", "extra", "dup", "empty"]))
    if mutate == "drop" and header:
        header.pop(draw(st.integers(0, len(header) - 1)))
    elif mutate == "extra":
        header.append(draw(st.sampled_from(["other", " ", "t"])))
    elif mutate == "dup" and header:
        header.append(header[0])
    elif mutate == "empty":
        header = []
    lines = [",".join(header)] if header or draw(st.booleans()) else []
    cell = st.one_of(GOOD_NUMBER, GOOD_NUMBER, GOOD_NUMBER, BAD_NUMBER)
    n_rows = draw(st.integers(0, max_rows))
    for _ in range(n_rows):
        width = len(columns) + draw(st.sampled_from([0, 0, 0, 0, -1, 1]))
        lines.append(",".join(draw(cell) for _ in range(max(width, 0))))
    text = "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n", "\r\n"]))
    if draw(st.integers(0, 9)) == 0:
        text = "\ufeff" + text
    return text


@st.composite
def increasing_log(draw: st.DrawFn) -> str:
    """A well-formed log with numeric ticks (the success path gets exercised too)."""
    n = draw(st.integers(1, 40))
    ticks = st.integers(-50, 50)
    rows = [f"{0.05 * (i + 1):.2f},{draw(ticks)},{draw(ticks)}" for i in range(n)]
    return "t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n"


LOG = st.one_of(increasing_log(), csv_text(("t", "ticks_left", "ticks_right")))
FIXES = csv_text(("t", "x", "y", "theta", "var_x", "var_y", "var_theta"), max_rows=8)
RUN_CSV = csv_text(("t", "x", "y", "theta", "ticks_left", "ticks_right"), max_rows=40)

TOML_VALUE = st.one_of(
    st.floats(1e-3, 10.0).map(repr),
    st.sampled_from(["0", "-1", "0.0", "nan", "inf", "-inf", "true", '"0.2"', "[0.2]", "1e400",
                     "{}", "0x10", "1_000"]),
)  # fmt: skip
ROBOT_KEYS = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")
GOOD_ROBOT = (
    "wheel_base = 0.3\nleft_diameter = 0.1\nright_diameter = 0.102\nticks_per_rev = 1000\n"
    "[noise]\nk_left = 0.002\nk_right = 0.003\n"
)


@st.composite
def robot_toml(draw: st.DrawFn) -> str:
    """A robot file: good, with odd values, with keys missing, or not TOML at all."""
    kind = draw(st.sampled_from(["good", "good", "values", "values", "garbage"]))
    if kind == "good":
        return GOOD_ROBOT
    if kind == "garbage":
        return draw(st.sampled_from(["", "wheel_base = ", "[[[", "wheel_base = 0.3\n" * 2,
                                     "\x00\xff", "noise = 3\n" + GOOD_ROBOT[:60]]))  # fmt: skip
    lines = [f"{k} = {draw(TOML_VALUE)}" for k in ROBOT_KEYS if draw(st.integers(0, 5))]
    noise = draw(st.sampled_from(["none", "table", "value"]))
    if noise == "table":
        lines += ["[noise]", f"k_left = {draw(TOML_VALUE)}", f"k_right = {draw(TOML_VALUE)}"]
    elif noise == "value":
        lines.insert(0, f"noise = {draw(TOML_VALUE)}")
    return "\n".join(lines) + "\n"


MOVE = st.one_of(
    st.tuples(GOOD_NUMBER, GOOD_NUMBER).map(",".join),
    st.tuples(ARG_NUMBER, ARG_NUMBER).map(",".join),
    st.sampled_from(["1", "1,2,3", "", ",", "-0.5,0.5", "0,0", "1,-1", "nan,1"]),
)
POSE = st.one_of(
    st.tuples(GOOD_NUMBER, GOOD_NUMBER, GOOD_NUMBER).map(",".join),
    st.tuples(NUMBER, NUMBER, NUMBER).map(",".join),
    st.sampled_from(["0,0", "0,0,0,0", ""]),
)
SMALL_COUNT = st.one_of(st.integers(1, 6).map(str), st.sampled_from(["0", "-1", "2.5", "x", ""]))


def option(name: str, value: st.SearchStrategy[str]) -> st.SearchStrategy[list[str]]:
    """``[name, value]`` or nothing."""
    return st.one_of(st.just([]), value.map(lambda v: [name, v]))


def flat(parts: Sequence[Sequence[str]]) -> list[str]:
    return [a for p in parts for a in p]


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    return p


OUT_NAME = st.sampled_from(["out.csv", "out.npz", "out.tum", "out.txt", "out", "sub/out.csv"])
