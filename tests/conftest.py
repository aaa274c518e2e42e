"""Shared test settings: hypothesis runs derandomized so CI is reproducible.

A few long computations serve several tests (:data:`EARLY`: the README's commands, whose
folder also serves the figures of docs/calibration.md and docs/validation.md, and the
provenance test of ``calibrate robot``): the ``early`` fixture computes each once, on its
first use, in a fresh folder of its own, and each test asserts on the outcome as it did
when it computed it itself. ``make test`` runs the suite on pytest-xdist's workers
(``-n auto --dist loadgroup --no-loadscope-reorder``):
:func:`pytest_collection_modifyitems` puts the tests of one job, and those of one file,
on one worker, the jobs first and the long studies next.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Callable
from concurrent.futures import Future
from functools import partial
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "odokit",
    derandomize=True,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("odokit")


def strictly(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)`` with every warning an error and its printout dropped."""
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("error")
        with contextlib.redirect_stderr(io.StringIO()):
            return fn(*args, **kwargs)


def _consistency(folder: Path) -> object:
    from odokit.studies.consistency import measure

    return strictly(measure, fix_every=5.0)


def _document(doc: str, folder: Path) -> list[str]:
    import sys

    # the background process imports the test module by name: its folder on the path
    sys.path.insert(0, str(Path(__file__).parent / "contract"))
    from test_readme_commands import commands_env, run_commands

    return strictly(run_commands, doc, folder, commands_env())


def _readme_and_figures(folder: Path) -> dict[str, object]:
    """The README's commands (:func:`_document`), then, in the same folder, the figures
    docs/calibration.md and docs/validation.md quote: a command they quote that the README
    ran (``calibrate robot --bundled all -o robot.toml``, the longest of them) is not run
    again. The outcomes by name: ``"README.md"`` its failures, ``"figures"`` the figures'
    failures and the robot files the commands wrote."""
    import sys

    # the background process imports the test module by name: its folder on the path
    sys.path.insert(0, str(Path(__file__).parent / "contract"))
    from test_readme_commands import commands_env, run_commands

    printed: dict[str, str] = {}  # one folder: a command two documents quote runs once
    readme = strictly(run_commands, "README.md", folder, commands_env(), printed=printed)
    failures: list[str] = []
    for doc in FIGURE_DOCS:
        failures += strictly(
            run_commands, doc, folder, commands_env(), commands=False, printed=printed
        )
    files = {p.name: p.read_text() for p in sorted(folder.glob("*.toml"))}
    return {"README.md": readme, "figures": (failures, files)}


# the documents whose quoted figures only are checked (their commands are the README's)
FIGURE_DOCS = ("docs/calibration.md", "docs/validation.md")


def _cli_and_demo(folder: Path) -> dict[str, object]:
    """docs/cli.md's commands (:func:`_document`), among them ``odokit demo -o
    odokit-report``, whose report the demo's test reads: the demo runs once. The outcomes by
    name: ``"docs/cli.md"`` its failures, ``"demo"`` the report's folder and the demo's exit
    status (1 when its command is among the failures)."""
    failures = _document("docs/cli.md", folder)
    status = int(any(": odokit demo " in f.splitlines()[0] + " " for f in failures))
    return {"docs/cli.md": failures, "demo": (folder / "odokit-report", status)}


# name -> (the test or tests that use it, the job, given a fresh empty folder of its own),
# longest first (pytest-xdist hands their groups out in this order)
EARLY: dict[str, tuple[str | tuple[str, ...], Callable[[Path], object]]] = {
    "README.md": (
        (
            "contract/test_readme_commands.py::test_commands_run_as_written[README.md]",
            "calibration/test_calibrate_robot.py::"
            "test_every_december_run_writes_a_file_with_provenance",
            "contract/test_docs.py::test_quoted_figures_are_what_the_commands_print",
        ),
        _readme_and_figures,
    ),
    "consistency": ("core/test_online.py::test_consistency_on_the_real_robot", _consistency),
    "docs/cli.md": (
        (
            "contract/test_readme_commands.py::test_commands_run_as_written[docs/cli.md]",
            "studies/test_ecosystem.py::test_demo_report",
        ),
        _cli_and_demo,
    ),
    "docs/ros2_node.md": (
        "contract/test_readme_commands.py::test_commands_run_as_written[docs/ros2_node.md]",
        partial(_document, "docs/ros2_node.md"),
    ),
}

# the jobs that run a document's commands end to end (their tests are marked `documents`)
DOCUMENT_JOBS = ("README.md", "docs/cli.md", "docs/ros2_node.md")

# job -> the names its outcome (a dict) is shared out to
SHARED = {"README.md": ("README.md", "figures"), "docs/cli.md": ("docs/cli.md", "demo")}


class _Lazy(Future[Any]):
    """A job's outcome, computed in this process on the first :meth:`result` (an
    exception, raised then, is the outcome too): under pytest-xdist the workers are the
    parallelism, and the tests sharing a job run on one worker (:func:`_group`)."""

    def __init__(self, job: Callable[[], Any]) -> None:
        super().__init__()
        self._job = job

    def result(self, timeout: float | None = None) -> Any:
        if not self.done():
            try:
                self.set_result(self._job())
            except Exception as error:  # the outcome, as a future of a process holds it
                self.set_exception(error)
        return super().result(timeout)


def _part(job: Future[Any], name: str) -> Future[Any]:
    """A future of ``job``'s outcome ``[name]`` (:data:`SHARED`)."""
    return _Lazy(lambda: job.result()[name])


def _early_tests() -> dict[str, str]:
    """Each test waiting on a job of :data:`EARLY` -> the job's name."""
    out = {}
    for name, (ts, _) in EARLY.items():
        for t in (ts,) if isinstance(ts, str) else ts:
            out[t] = name
    return out


# files whose tests pytest-xdist may spread over its workers one by one (they share no
# module fixture and are long enough to balance the load); every other file's tests run on
# one worker (its group, the file), so that a module fixture is computed once
SPREAD = ("calibration/test_drive_fit.py", "core/test_exact.py", "core/test_moments.py")


def _group(item: pytest.Item, jobs: dict[str, str]) -> str | None:
    """The xdist group of a test: its job's (:data:`EARLY`), its file's, or none
    (:data:`SPREAD`)."""
    nodeid = item.nodeid.removeprefix("tests/")
    if nodeid in jobs:
        return "job-" + jobs[nodeid]
    path = nodeid.split("::")[0]
    return None if path in SPREAD else path


@pytest.hookimpl(tryfirst=True)  # before xdist's own, which reads the groups
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``--dist loadgroup``, as ``make test`` runs), the tests that
    share a job of :data:`EARLY` or a file's module fixture go to one worker, and the
    jobs' tests come first, longest job first, then the long studies (``slow``): the
    workers take groups in this order, and a long group taken last is the run's tail.
    Without xdist the order is pytest's. The tests of :data:`DOCUMENT_JOBS` are marked
    ``documents`` either way."""
    jobs = _early_tests()
    for item in items:  # `make check` leaves the documents' commands out (-m)
        if jobs.get(item.nodeid.removeprefix("tests/")) in DOCUMENT_JOBS:
            item.add_marker(pytest.mark.documents)
    if not hasattr(config, "workerinput") and config.getoption("dist", "no") == "no":
        return
    for item in items:
        group = _group(item, jobs)
        if group is not None and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(group))
    order = {"job-" + name: k for k, name in enumerate(EARLY)}
    first = sorted(
        (i for i in items if _group(i, jobs) in order), key=lambda i: order[_group(i, jobs)]
    )
    slow = [i for i in items if i not in first and i.get_closest_marker("slow")]
    taken = set(first) | set(slow)
    items[:] = first + slow + [i for i in items if i not in taken]


@pytest.fixture(scope="session")
def early(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Future[Any]]:
    """The jobs of :data:`EARLY` (their outcomes by name, a shared job's parts by theirs,
    :data:`SHARED`), each computed on its first use, in a fresh empty folder of its own."""

    def job(name: str) -> Callable[[], Any]:
        return lambda: EARLY[name][1](tmp_path_factory.mktemp(name.replace("/", "_")))

    jobs = {name: _Lazy(job(name)) for name in EARLY}
    return {
        part: _part(fut, part) if name in SHARED else fut
        for name, fut in jobs.items()
        for part in SHARED.get(name, (name,))
    }
