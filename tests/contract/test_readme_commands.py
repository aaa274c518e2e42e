"""The shell commands of README.md, docs/cli.md and docs/ros2_node.md run as written, in order.

Every line of a fenced ```sh, ```bash, ```console or plain ``` block that starts with
``odokit `` or ``$ odokit `` is a command (continued over lines ending in ``\\``). The
commands of one document run one after the other in a fresh empty folder, through bash,
with this virtual environment's ``odokit`` first on the PATH; each must exit with status
0. In a ```console block the lines after a command, up to the next, are its expected
output and must match. A command with a trailing ``# not run`` comment is skipped; the
skipped ones are listed in :data:`NOT_RUN` with the reason, so none is skipped silently.
No command may hide outside a fenced block (an indented block would escape this test).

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


def run_commands(doc: str, folder: Path, env: dict[str, str]) -> list[str]:
    """Run the commands of ``doc`` one after the other in ``folder``; their failures."""
    failures = []
    for c in extract((ROOT / doc).read_text()):
        if c.not_run:
            continue
        r = subprocess.run(
            c.text,
            shell=True,
            executable="/bin/bash",
            cwd=folder,
            env=env,
            capture_output=True,
            text=True,
            timeout=HANG_GUARD_S,
        )
        if r.returncode != 0:
            failures.append(f"{doc}:{c.line}: {c.text}\n  exit {r.returncode}: {r.stderr[-500:]}")
        elif c.expected is not None:
            got = [ln.rstrip() for ln in r.stdout.rstrip("\n").splitlines()]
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
