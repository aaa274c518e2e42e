"""Commands about data: calibrate, dead-reckon, ros-odometry, filter, plot, demo."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from odokit.cli._shared import CliError, _num


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from odokit.calibration.noise import fit_noise, group_from_runs
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import read_run_csv, read_set

    if args.write_robot and Path(args.write_robot).exists() and not args.force:
        raise CliError(f"{args.write_robot} exists; pass --force to overwrite it")
    groups: list[list[object]] = []
    side = args.side
    meta_robot = None
    if args.optiodom:
        for d in args.optiodom:
            st = read_set(d)
            meta_robot = meta_robot or st.robot()
            side = side if side is not None else st.side
            groups.append(list(st.runs))
    else:
        groups = [[read_run_csv(f)] for f in args.csv]
    given = {
        "wheel_base": args.wheel_base,
        "left_diameter": args.left_diameter,
        "right_diameter": args.right_diameter,
        "ticks_per_rev": args.ticks_per_rev,
    }
    if meta_robot is None:
        missing = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is None]
        if missing:
            raise CliError(f"plain CSV runs need {', '.join(missing)}")
        robot = DiffDrive(*(float(v) for v in given.values() if v is not None))
    else:
        robot = DiffDrive(
            *(v if v is not None else getattr(meta_robot, k) for k, v in given.items())
        )
    runs = [r for g in groups for r in g]
    if args.method == "umbmark":
        res: dict[str, object] = umbmark(runs, robot, side=side).as_dict()  # type: ignore[arg-type]
    elif args.method == "trajectory":
        res = calibrate_trajectory(runs, robot, window=args.window).as_dict()  # type: ignore[arg-type]
    else:
        ng = []
        for g in groups:
            for sense in ("cw", "ccw"):
                rs = [r for r in g if r.sense == sense]  # type: ignore[attr-defined]
                if rs:
                    ng.append(
                        group_from_runs(
                            endpoint_errors(rs, robot),  # type: ignore[arg-type]
                            [r.wheel_distances(robot) for r in rs],  # type: ignore[attr-defined]
                            robot.wheel_base,
                        )
                    )
        res = fit_noise(ng, gt_sigma=(1e-3, 1e-3, 2e-3)).as_dict()
    if args.write_robot:
        from odokit.core.error_model import WheelNoise
        from odokit.io.robot_file import write_robot

        if args.method == "noise":
            write_robot(
                args.write_robot,
                robot,
                WheelNoise(_num(res["k_left"]), _num(res["k_right"])),
                force=args.force,
                comment="noise constants by odokit calibrate noise",
            )
        else:
            new = robot.with_parameters(
                wheel_base=_num(res["wheel_base"]),
                left_diameter=_num(res["left_diameter"]),
                right_diameter=_num(res["right_diameter"]),
            )
            write_robot(
                args.write_robot,
                new,
                force=args.force,
                comment=f"by odokit calibrate {args.method}",
            )
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k}: {v}")
    return 0


def _cmd_dead_reckon(args: argparse.Namespace) -> int:
    import os

    from odokit.core.dead_reckoning import dead_reckon
    from odokit.io.logs import LogColumns, TrajectoryWriter, iter_log_chunks
    from odokit.io.robot_file import read_robot

    rf = read_robot(args.robot)
    robot, noise = rf.robot, rf.noise
    kind = "d" if args.distances else "ticks"
    cols = LogColumns(
        args.time_column,
        args.left_column or f"{kind}_left",
        args.right_column or f"{kind}_right",
        args.distances,
        args.cumulative,
    )
    writer = TrajectoryWriter(args.output, force=args.force)
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(
            total=os.path.getsize(args.log),
            unit="B",
            unit_scale=True,
            desc="dead-reckon",
            leave=False,
        )
    pose = np.array(args.pose0, dtype=float)
    cov = np.zeros((3, 3))
    n = 0
    try:
        for t, left, right in iter_log_chunks(args.log, cols, args.chunk_rows):
            if args.distances:
                dl, dr = left, right
            else:
                dl, dr = robot.wheel_distances(left, right)
            r = dead_reckon(
                dl, dr, robot.wheel_base, noise.k_left, noise.k_right, pose0=pose, cov0=cov
            )
            writer.write(t, r.poses[1:], r.covs[1:])
            pose, cov = r.pose, r.cov
            n += t.shape[0]
            if bar is not None:
                bar.update(int(t.shape[0] * 24))
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    print(f"wrote {n} poses to {args.output}")
    return 0


def _cmd_ros_odometry(args: argparse.Namespace) -> int:
    from odokit.core.dead_reckoning import dead_reckon
    from odokit.io.robot_file import read_robot
    from odokit.io.rosbag import read_joint_states, write_odometry

    rf = read_robot(args.robot)
    robot, noise = rf.robot, rf.noise
    out = Path(args.output)
    if out.exists() and not args.force:
        raise CliError(f"{out} exists; pass --force to overwrite it")
    log = read_joint_states(args.input, args.left_joint, args.right_joint, args.topic)
    dl = np.diff(log.left) * robot.left_diameter / 2
    dr = np.diff(log.right) * robot.right_diameter / 2
    r = dead_reckon(dl, dr, robot.wheel_base, noise.k_left, noise.k_right)
    dt = np.diff(log.t)
    if np.any(dt <= 0):
        raise CliError(f"{args.input}: JointState stamps must increase strictly")
    from odokit.core.online import twist

    twists = np.full((log.t.size, 2), np.nan)
    tc = np.zeros((log.t.size, 2, 2))
    twists[1:], tc[1:] = twist(
        dl, dr, dt, robot.wheel_base, noise.k_left**2 * np.abs(dl), noise.k_right**2 * np.abs(dr)
    )
    write_odometry(
        out,
        log.t,
        r.poses,
        r.covs,
        topic=args.odom_topic,
        force=args.force,
        twists=twists,
        twist_covs=tc,
    )
    print(f"wrote {log.t.shape[0]} nav_msgs/Odometry messages to {out}")
    return 0


def _read_fixes(path: str) -> list[object]:
    import csv

    from odokit.core.ekf import Fix

    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise CliError(f"{p}: cannot read: {exc.strerror}") from exc
    need = {"t", "x", "y", "var_x", "var_y"}
    if not rows or not need <= set(rows[0]):
        raise CliError(f"{p}: expected a header with t,x,y,theta,var_x,var_y,var_theta")
    fixes: list[object] = []
    for i, r in enumerate(rows):
        try:
            full = bool(r.get("theta")) and bool(r.get("var_theta"))
            z = [float(r["x"]), float(r["y"])] + ([float(r["theta"])] if full else [])
            var = [float(r["var_x"]), float(r["var_y"])] + ([float(r["var_theta"])] if full else [])
            fixes.append(Fix(float(r["t"]), np.array(z), np.diag(var)))
        except ValueError as exc:
            raise CliError(f"{p}: row {i + 2}: {' '.join(str(exc).split())}") from None
    return fixes


def _cmd_filter(args: argparse.Namespace) -> int:
    import csv

    from odokit.core.ekf import PoseEKF
    from odokit.io.logs import TrajectoryWriter
    from odokit.io.robot_file import read_robot
    from odokit.studies.consistency import CHI2_3DOF_95

    rf = read_robot(args.robot)
    fixes = sorted(_read_fixes(args.fixes), key=lambda f: f.t)  # type: ignore[attr-defined]
    writer = TrajectoryWriter(args.output, force=args.force)
    p = Path(args.log)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise CliError(f"{p}: cannot read: {exc.strerror}") from exc
    if not rows or not {"t", "ticks_left", "ticks_right"} <= set(rows[0]):
        raise CliError(f"{p}: expected a header with t,ticks_left,ticks_right")
    has_gt = {"gt_x", "gt_y", "gt_theta"} <= set(rows[0])
    ekf = PoseEKF(rf.robot, rf.noise)
    cl = cr = 0
    ts, poses, covs, nees = [], [], [], []
    k = 0
    for i, r in enumerate(rows):
        try:
            t = float(r["t"])
            cl += round(float(r["ticks_left"]))
            cr += round(float(r["ticks_right"]))
        except ValueError:
            raise CliError(f"{p}: row {i + 2} is not numeric") from None
        ekf.update(t, cl, cr)
        if has_gt and i > 0:
            e = np.array([float(r["gt_x"]), float(r["gt_y"]), float(r["gt_theta"])]) - ekf.pose
            e[2] = math.remainder(e[2], 2 * math.pi)
            nees.append(float(e @ np.linalg.solve(ekf.cov + 1e-12 * np.eye(3), e)))
        while k < len(fixes) and fixes[k].t <= t:  # type: ignore[attr-defined]
            ekf.correct(fixes[k])  # type: ignore[arg-type]
            k += 1
        ts.append(t)
        poses.append(ekf.pose)
        covs.append(ekf.cov)
    writer.write(np.array(ts), np.array(poses), np.array(covs))
    writer.close()
    if args.json:
        out: dict[str, object] = {"samples": len(rows), "fixes_applied": k}
        if nees:
            v = np.array(nees)
            out |= {"nees_mean": float(v.mean()), "inside_95": float(np.mean(v <= CHI2_3DOF_95))}
        print(json.dumps(out))
    else:
        print(f"wrote {len(rows)} filtered poses to {args.output} ({k} fixes applied)")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from odokit import plot as P

    out = Path(args.output)
    if out.exists() and not args.force:
        raise CliError(f"{out} exists; pass --force to overwrite it")
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    if args.kind in ("path", "covariance"):
        from odokit.core.dead_reckoning import dead_reckon
        from odokit.io.logs import iter_log_chunks
        from odokit.io.robot_file import read_robot

        if args.log is None or args.robot is None:
            raise CliError(f"plot {args.kind} needs a LOG and --robot FILE")
        rf = read_robot(args.robot)
        chunks = list(iter_log_chunks(args.log))
        t = np.concatenate([c[0] for c in chunks])
        dl, dr = rf.robot.wheel_distances(
            np.concatenate([c[1] for c in chunks]), np.concatenate([c[2] for c in chunks])
        )
        r = dead_reckon(dl, dr, rf.robot.wheel_base, rf.noise.k_left, rf.noise.k_right)
        if args.kind == "path":
            P.plot_path_ellipses(ax, r.poses, r.covs, every=max(1, t.size // 12))
        else:
            P.plot_covariance_elements(ax, np.concatenate((t[:1], t)), r.covs)
    elif args.kind in ("umbmark", "trajectories"):
        from odokit.calibration.trajectory import calibrate_trajectory
        from odokit.calibration.umbmark import endpoint_errors, umbmark
        from odokit.core.kinematics import integrate
        from odokit.io.optiodom import read_set

        if not args.optiodom:
            raise CliError(f"plot {args.kind} needs --optiodom DIR [DIR ...]")
        sets = [read_set(d) for d in args.optiodom]
        robot = sets[0].robot()
        runs = [x for st in sets for x in st.runs]
        if args.kind == "umbmark":
            res = umbmark(runs, robot, side=sets[0].side)
            by = {sn: [x for x in runs if x.sense == sn] for sn in ("cw", "ccw")}
            P.plot_umbmark(
                ax,
                {k: endpoint_errors(v, robot) for k, v in by.items()},
                {k: endpoint_errors(v, res.robot) for k, v in by.items()},
            )
        else:
            cal = calibrate_trajectory(runs, robot).robot
            paths = {}
            for name, rb in (("nominal", robot), ("calibrated", cal)):
                a, b = runs[0].wheel_distances(rb)
                paths[name] = integrate(a, b, rb.wheel_base)
            P.plot_trajectories(ax, runs[0].gt, paths)
    else:
        from odokit.core.dead_reckoning import dead_reckon
        from odokit.core.montecarlo import simulate

        if not args.move or args.wheel_base is None:
            raise CliError("plot montecarlo needs --wheel-base and --move L,R")
        m = np.array(args.move)
        th = dead_reckon(m[:, 0], m[:, 1], args.wheel_base, args.k_left, args.k_right)
        sim = simulate(
            m[:, 0],
            m[:, 1],
            args.wheel_base,
            args.k_left,
            args.k_right,
            runs=args.runs,
            partitions=args.partitions,
            seed=args.seed,
        )
        P.plot_simulated_endpoints(ax, sim.samples, th.pose, th.cov)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from odokit.studies.report import write_report

    tty = sys.stderr.isatty()

    def note(msg: str) -> None:
        if tty:
            print(f"\r{msg:<50}", end="", file=sys.stderr, flush=True)

    path = write_report(args.out, force=args.force, note=note)
    if tty:
        print(file=sys.stderr)
    print(f"report written to {path}")
    return 0
