"""``odokit export nav2-amcl`` and ``odokit export robot-localization``."""

from __future__ import annotations

import argparse
import json


def run_nav(args: argparse.Namespace) -> int:
    from odokit.io.nav2 import amcl_yaml, fit_alphas, write_export_yaml
    from odokit.io.robot_file import read_robot
    from odokit.io.robot_localization import ekf_yaml

    source = str(args.robot)
    res: dict[str, object] = {}
    if args.target == "nav2-amcl":
        rf = read_robot(args.robot)
        if rf.noise is None:
            from odokit.cli._options import CliError

            raise CliError(f"odokit export nav2-amcl: {args.robot} has no [noise] table")
        fit = fit_alphas(rf.robot, rf.noise)
        text = amcl_yaml(fit, node=args.node_name or "amcl", source=source)
        res = {"alphas": list(fit.alphas), "rms": fit.rms, "ratios": fit.ratios.tolist()}
        report = fit.report()
    else:
        read_robot(args.robot)  # a robot file, checked, though the block needs none of it
        imu = args.imu_topic or None
        text = ekf_yaml(
            node=args.node_name or "ekf_filter_node",
            odom_topic=args.odom_topic,
            imu_topic=imu,
            source=source,
        )
        report = ""
    out = write_export_yaml(args.output, text, force=args.force, inputs=(args.robot,))
    if args.json:
        print(json.dumps({"output": str(out), **res}, allow_nan=False, default=str))
    else:
        if report:
            print(report)
        print(f"wrote {args.target} parameters to {out}")
    return 0
