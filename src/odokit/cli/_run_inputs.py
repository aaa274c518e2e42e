"""The runs with ground truth of ``odokit calibrate`` and their nominal robot: read from the
run sources (one group per OptiOdom folder or ``--csv``), the geometry from the flags and
the runs' metadata, bounded as a robot file's is."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._inputs import Progress
from odokit.cli._options import CliError

if TYPE_CHECKING:
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import OptiOdomRun as Run
    from odokit.io.optiodom import RunSources

__all__ = ["GEOMETRY", "load_runs", "nominal_robot"]

GEOMETRY = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")


def nominal_robot(args: argparse.Namespace, sources: RunSources) -> DiffDrive:
    from odokit.core.robot import DiffDrive

    meta = None
    if sources.folders:
        from odokit.io.optiodom import read_set

        meta = read_set(sources.folders[0]).robot()
    given = {k: getattr(args, k) for k in GEOMETRY}
    if meta is None:
        missing = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is None]
        if missing:
            raise CliError(f"plain CSV runs need {', '.join(missing)}")
        return _plausible(DiffDrive(*(float(v) for v in given.values())), given)
    return _plausible(
        DiffDrive(*(v if v is not None else getattr(meta, k) for k, v in given.items())), given
    )


def load_runs(
    args: argparse.Namespace, sources: RunSources, bar: Progress
) -> tuple[list[list[Run]], list[tuple[str, str]], DiffDrive, float | None]:
    """The runs (one group per OptiOdom folder or --csv: a recording set, or the repeats of
    one path for the noise fit), each group's (kind, set id), the nominal robot and the
    UMBmark side (flag, else metadata)."""
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import read_run_groups

    bar.update(0, "reading the runs")
    read = []
    for g in read_run_groups(sources):
        read.append(g)
        bar.update(1)
    sets = [g for g in read if g.robot is not None]
    groups = [list(g.runs) for g in read]
    labels = [(g.kind, g.name) for g in read]
    side = next((x for x in [args.side, *(g.side for g in sets)] if x is not None), None)
    given = {k: getattr(args, k) for k in GEOMETRY}
    if not sets:
        missing = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is None]
        if missing:
            raise CliError(f"plain CSV runs need {', '.join(missing)}")
        return (
            groups,
            labels,
            _plausible(DiffDrive(*(float(v) for v in given.values())), given),
            side,
        )
    meta = sets[0].robot
    robot = _plausible(
        DiffDrive(*(v if v is not None else getattr(meta, k) for k, v in given.items())), given
    )
    return groups, labels, robot, side


def _plausible(robot: DiffDrive, given: dict[str, object]) -> DiffDrive:
    """The nominal robot of the geometry flags ``given`` (None: not given) and the runs'
    metadata, bounded as a robot file's is (mm written for m)."""
    from odokit.core.plausibility import MAX_WHEEL_BASE, MAX_WHEEL_DIAMETER, check_geometry
    from odokit.errors import ImplausibleInputError

    try:
        return check_geometry(robot)
    except ImplausibleInputError as exc:
        bound = MAX_WHEEL_BASE if exc.quantity == "wheel_base" else MAX_WHEEL_DIAMETER
        flag = f"--{exc.quantity.replace('_', '-')}"
        where = (
            flag if given.get(exc.quantity) is not None else f"the runs' metadata {exc.quantity}"
        )
        raise CliError(
            f"{where} {exc.value:g} m is more than {bound:g} m: given in mm? give metres "
            f"({exc.value / 1000:g}{'' if where == flag else f', or {flag}'})"
        ) from None
