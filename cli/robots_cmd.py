"""``imitate robots``: list the robot models and show their joint tables."""

from __future__ import annotations

import argparse
import json

from robots.catalog import ROBOT_NAMES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the robot models, or show one robot's joint table")
    p.add_argument("action", nargs="?", choices=["show"], help="'show NAME' prints the joint table")
    p.add_argument("name", nargs="?", help="robot name (with 'show')")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    import robots

    console = Console()
    if args.action == "show":
        if not args.name:
            raise ValueError(f"'imitate robots show' needs a robot name: {', '.join(ROBOT_NAMES)}")
        spec = robots.load(args.name)
        if args.json:
            print(json.dumps({"name": spec.name, "dof": spec.dof, "mass_kg": spec.mass_kg,
                              "joints": spec.joint_table()}, indent=2))
            return 0
        t = Table(title=f"{spec.name}: {spec.dof} joints, {spec.mass_kg:.3f} kg, "
                        f"servo limits {spec.torque_limit_nm.max():g} N·m, {spec.max_velocity_rad_s:g} rad/s")
        for col in ("#", "joint", "min (deg)", "max (deg)", "home (deg)"):
            t.add_column(col, justify="right" if col != "joint" else "left")
        for i, row in enumerate(spec.joint_table()):
            t.add_row(str(i), str(row["name"]), f"{np.degrees(float(row['lower_rad'])):.1f}",  # type: ignore[arg-type]
                      f"{np.degrees(float(row['upper_rad'])):.1f}",  # type: ignore[arg-type]
                      f"{np.degrees(float(row['home_rad'])):.1f}")  # type: ignore[arg-type]
        console.print(t)
        return 0
    specs = [robots.load(n) for n in ROBOT_NAMES]
    if args.json:
        print(json.dumps([{"name": s.name, "dof": s.dof, "joints": list(s.joint_names)} for s in specs], indent=2))
        return 0
    t = Table(title="robots")
    for col in ("name", "dof", "mass (kg)", "scene"):
        t.add_column(col)
    for s in specs:
        t.add_row(s.name, str(s.dof), f"{s.mass_kg:.3f}", str(s.scene_path))
    console.print(t)
    return 0
