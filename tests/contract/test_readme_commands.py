"""The shell commands of README.md, docs/cli.md and docs/ros2_node.md run as written, in order.

Every line of a fenced ```sh, ```bash, ```console or plain ``` block that starts with
``odokit `` or ``$ odokit `` is a command (continued over lines ending in ``\\``). The
commands of one document run one after the other in a fresh empty folder, through bash,
with this virtual environment's ``odokit`` first on the PATH; each must exit with status
0. In a ```console block the lines after a command, up to the next, are its expected
output and must match. A command with a trailing ``# not run`` comment is skipped; the
skipped ones are listed in :data:`NOT_RUN` with the reason, so none is skipped silently.
A trailing ``# exit N`` says the command must exit with status N instead of 0 (a refusal
shown on purpose); a console block then shows its stderr. No command may hide outside a
fenced block (an indented block would escape this test).

Figures quoted in the prose (:func:`extract_quotes`): an HTML comment ``<!-- figures from:
CMD -->`` names the command that prints them, and every backticked span holding a digit in
the paragraph that follows the comment must appear, as written (whitespace runs count as
one space), in that command's output. ``CMD`` runs at that point of the document in the
same folder, unless the document ran exactly that command before (its output is reused).

Each document's commands start with the session, in the background beside the rest of the
suite (the ``early`` fixture of ``conftest.py``); this test then asserts their outcome.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from hang_guard import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[2]
DOCS = ("README.md", "docs/cli.md", "docs/ros2_node.md")
BIN = Path(sys.executable).parent
FENCE = re.compile(r"^```(\w*)\s*$")
LANGS = {"sh", "bash", "console", "shell", ""}

# document -> commands marked `# not run`, and why
NOT_RUN = {
    "README.md": set(),
    # needs OptiOdom set folders of the user's own; the bundled sets are read by
    # `calibrate --bundled`, which `plot` does not have
    "docs/cli.md": {"odokit plot trajectories --optiodom DIR DIR -o trajectories.png"},
    # spins until Ctrl-C; tests/io/test_ros2_live.py runs the node on real rclpy
    "docs/ros2_node.md": {
        "odokit node --robot example/robot.toml --ros-args -p left_joint:=wheel_left_joint "
        "-p right_joint:=wheel_right_joint"
    },
}


@dataclass
class Command:
    text: str
    line: int
    expected: list[str] | None = None  # console blocks: the output shown
    not_run: bool = False
    output: list[str] = field(default_factory=list)


@dataclass
class Quote:
    """Figures quoted from a command's output (module docstring)."""

    command: str
    line: int
    spans: list[str] = field(default_factory=list)


QUOTE = re.compile(r"<!--\s*figures from:\s*(.+?)\s*-->")
SPAN = re.compile(r"`([^`]*)`")


def extract_quotes(text: str) -> list[Quote]:
    """The quoted figures of a Markdown text: each ``<!-- figures from: CMD -->`` and the
    backticked spans with a digit of the paragraph after it (up to a blank line)."""
    out: list[Quote] = []
    current: Quote | None = None
    for no, line in enumerate(text.splitlines(), 1):
        m = QUOTE.search(line)
        if m:
            current = Quote(m.group(1), no)
            out.append(current)
            line = line[m.end() :]
            if not line.strip():
                continue
        if current is not None:
            if not line.strip():
                current = None if current.spans else current
                continue
            current.spans += [x for x in SPAN.findall(line) if re.search(r"\d", x)]
    return out


def _norm(text: str) -> str:
    return " ".join(text.split())


def _is_command(line: str) -> bool:
    return line.startswith(("odokit ", "$ odokit "))


def extract(text: str) -> list[Command]:
    """The commands of a Markdown text, in order (module docstring)."""
    out: list[Command] = []
    lang: str | None = None
    current: Command | None = None
    for no, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if m:
            lang = None if lang is not None else m.group(1)
            current = None
            continue
        if lang is None or lang not in LANGS:
            continue
        if current is not None and current.text.endswith("\\"):
            current.text = current.text[:-1].rstrip() + " " + line.strip()
        elif _is_command(line):
            current = Command(line.removeprefix("$ ").strip(), no)
            current.expected = [] if lang == "console" else None
            out.append(current)
        elif current is not None and current.expected is not None:
            current.expected.append(line.rstrip())
    for c in out:
        c.not_run = bool(re.search(r"#\s*not run\b", c.text))
    return out


def _strip_comment(cmd: str) -> str:
    return re.sub(r"\s+#.*$", "", cmd).strip()


def test_no_command_outside_a_fenced_block() -> None:
    for doc in DOCS:
        lang: str | None = None
        for no, line in enumerate((ROOT / doc).read_text().splitlines(), 1):
            if FENCE.match(line):
                lang = None if lang is not None else "block"
                continue
            if lang is None:
                assert not _is_command(line.strip()) or not line.startswith("    "), (
                    f"{doc}:{no}: a command in an indented block is not tested: {line!r}"
                )


def test_extract() -> None:
    text = "```sh\nodokit a \\\n    --b 1  # c\n# d\nodokit e\n```\n    odokit x\n"
    text += "```console\n$ odokit f\nout 1\nout 2\n```\n```python\nodokit g\n```\n"
    cmds = extract(text)
    assert [c.text for c in cmds] == ["odokit a --b 1  # c", "odokit e", "odokit f"]
    assert cmds[2].expected == ["out 1", "out 2"]


def commands_env() -> dict[str, str]:
    """The environment of the commands: this virtual environment's ``odokit`` first."""
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    env["MPLBACKEND"] = "Agg"
    return env


def _run(cmd: str, folder: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        cmd,
        shell=True,
        executable="/bin/bash",
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=HANG_GUARD_S,  # calibrate robot on every bundled run, on a loaded machine
    )


def _status(cmd: str) -> int:
    m = re.search(r"#\s*exit\s+(\d+)\s*$", cmd)
    return int(m.group(1)) if m else 0


def run_commands(
    doc: str,
    folder: Path,
    env: dict[str, str],
    *,
    commands: bool = True,
    printed: dict[str, str] | None = None,
) -> list[str]:
    """Run the commands of ``doc`` one after the other in ``folder``, and check the figures
    it quotes (module docstring); their failures. ``commands=False``: the quotes only;
    ``printed``: the outputs of commands already run in ``folder`` (command -> stdout and
    stderr), updated."""
    text = (ROOT / doc).read_text()
    steps: list[Command | Quote] = [*(extract(text) if commands else []), *extract_quotes(text)]
    failures = []
    printed = {} if printed is None else printed
    for c in sorted(steps, key=lambda x: x.line):
        if isinstance(c, Quote):
            out = printed.get(c.command)
            if out is None:
                r = _run(c.command, folder, env)
                out = printed[c.command] = r.stdout + r.stderr
            missing = [x for x in c.spans if _norm(x) not in _norm(out)]
            if missing:
                failures.append(f"{doc}:{c.line}: {c.command}\n  did not print {missing}")
            continue
        if c.not_run:
            continue
        r = _run(c.text, folder, env)
        printed[_strip_comment(c.text)] = r.stdout + r.stderr
        want = _status(c.text)
        if r.returncode != want:
            failures.append(f"{doc}:{c.line}: {c.text}\n  exit {r.returncode}: {r.stderr[-500:]}")
        elif c.expected is not None:
            shown = r.stdout if want == 0 else r.stderr
            got = [ln.rstrip() for ln in shown.rstrip("\n").splitlines()]
            if got != [ln for ln in c.expected if ln] and got != c.expected:
                failures.append(f"{doc}:{c.line}: {c.text}\n  printed {got}, shown {c.expected}")
    return failures


@pytest.mark.parametrize("doc", DOCS)
def test_commands_run_as_written(doc: str, early: dict[str, Future[list[str]]]) -> None:
    cmds = extract((ROOT / doc).read_text())
    assert cmds and cmds[0].text.startswith("odokit example-data example"), (
        f"{doc}: its first command should write the example files the others read"
    )
    assert {_strip_comment(c.text) for c in cmds if c.not_run} == NOT_RUN[doc]
    failures = early[doc].result()  # run_commands(doc, a fresh empty folder, ...)
    assert not failures, "\n".join(failures)
