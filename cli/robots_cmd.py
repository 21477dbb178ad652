"""``imitate robots``: list the robot models, show their joint tables, check, add and remove robot folders."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from cli import CliError
from cli.common import check_robot, rich_console
from db.text import literal, printable

if TYPE_CHECKING:
    from rich.console import Console

    from robots.conventions import Finding
    from robots.spec import RobotSpec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the robot models, show one robot's joint table, check, add or "
                                      "remove a robot folder")
    p.add_argument("action", nargs="?", choices=["show", "check", "add", "remove"],
                   help="'show NAME' prints the joint table; 'check DIR|NAME' reports the conventions a "
                        "Menagerie-style folder (or a robot found) keeps or breaks; 'add DIR' derives what "
                        "it can and stores the robot; 'remove NAME' deletes an added robot")
    p.add_argument("name", nargs="?", help="robot name (with 'show', 'remove'; 'check' takes either) or "
                                           "folder (with 'check', 'add')")
    p.add_argument("--name", dest="robot_name", default=None,
                   help="with 'add': the robot's name (default: the folder's name)")
    p.add_argument("--home-key", default=None,
                   help="with 'check'/'add': the standing keyframe to use as 'home' (e.g. G1's 'stand')")
    p.add_argument("--names", action="store_true",
                   help="only the names of the robots found (their folders are listed, no model is loaded)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.names and args.action is None:  # light: what the TUI's submit form offers
        from robots.discovery import robot_dirs

        names = list(robot_dirs())
        print(json.dumps(names) if args.json else "\n".join(map(printable, names)))
        return 0
    console = rich_console()
    if args.action in ("check", "add"):
        return _check_or_add(args, console)
    if args.action == "remove":
        return _remove(args, console)
    from robots.discovery import robot_dirs

    found = robot_dirs()
    if args.action == "show":
        return _show(args, found, console)
    return _list(args, found, console)


def _show(args: argparse.Namespace, found: dict[str, Path], console: Console) -> int:
    """``imitate robots show NAME``: the robot's joint table (or its JSON)."""
    import numpy as np
    from rich.table import Table

    if not args.name:
        raise CliError(f"'imitate robots show' needs a robot name: {', '.join(found)}")
    check_robot(args.name, "robots show")
    spec, problem = load_or_problem(args.name)
    if spec is None:
        raise CliError(problem)
    if args.json:
        print(json.dumps({"name": spec.name, "dof": spec.dof, "mass_kg": spec.mass_kg,
                          "joints": spec.joint_table()}, indent=2))
        return 0
    t = Table(title=literal(f"{spec.name}: {spec.dof} joints, {spec.mass_kg:.3f} kg, servo limits "
                            f"{spec.torque_limit_nm.max():g} N·m, {spec.max_velocity_rad_s:g} rad/s"))
    for col in ("#", "joint", "min (deg)", "max (deg)", "home (deg)"):
        t.add_column(col, justify="right" if col != "joint" else "left")
    for i, row in enumerate(spec.joint_table()):
        t.add_row(str(i), literal(row["name"]),
                  f"{np.degrees(float(row['lower_rad'])):.1f}",  # type: ignore[arg-type]
                  f"{np.degrees(float(row['upper_rad'])):.1f}",  # type: ignore[arg-type]
                  f"{np.degrees(float(row['home_rad'])):.1f}")  # type: ignore[arg-type]
    console.print(t)
    return 0


def _list(args: argparse.Namespace, found: dict[str, Path], console: Console) -> int:
    """``imitate robots``: every robot found, a broken added folder with what is wrong with it."""
    from rich.table import Table

    loaded = {n: load_or_problem(n) for n in found}
    if args.json:
        print(json.dumps([{"name": s.name, "dof": s.dof, "joints": list(s.joint_names)} if s is not None else
                          {"name": n, "scene": str(found[n] / "scene.xml"), "error": problem}
                          for n, (s, problem) in loaded.items()], indent=2))
        return 0
    t = Table(title="robots")
    for col in ("name", "dof", "mass (kg)", "scene"):
        t.add_column(col)
    for n, (s, problem) in loaded.items():
        if s is not None:
            t.add_row(literal(s.name), str(s.dof), f"{s.mass_kg:.3f}", literal(s.scene_path))
        else:  # a broken added folder: its row says what is wrong, the others are still listed
            t.add_row(literal(n), "—", "—", literal(f"broken: {problem}", style="red"))
    console.print(t)
    return 0


def load_or_problem(name: str) -> tuple[RobotSpec | None, str]:
    """The robot's spec and ``""``, or None and one line saying what is wrong with its folder (the file
    named): an added folder whose scene does not compile or breaks imitate's conventions."""
    import robots

    try:
        return robots.load(name), ""
    except (ValueError, OSError) as e:  # mujoco's XML errors are ValueErrors over several lines
        text = " ".join(str(e).split())
        scene = str(robots.scene_path(name))
        return None, text if scene in text else f"{scene}: {text}"


_STYLE = {"ok": "green", "derived": "cyan", "warning": "yellow", "refused": "bold red", "fails": "bold red"}


def _folder_of(arg: str | None, action: str) -> Path:
    """The robot folder ``arg`` names: a folder, or (with ``check``) the name of a robot found."""
    from robots.discovery import robot_dirs

    if not arg:
        raise ValueError(f"'imitate robots {action}' needs a robot folder (one holding scene.xml)"
                         + (" or a robot's name" if action == "check" else ""))
    folder = Path(arg)
    if folder.is_dir():
        return folder
    if action == "check" and arg in robot_dirs():
        return robot_dirs()[arg]
    what = "not a folder or a robot's name" if action == "check" else "not a folder"
    raise ValueError(f"{printable(arg)}: {what} (expected a robot folder holding scene.xml)")


def _print_findings(findings: list[Finding], folder: Path, console: Console) -> int:
    """Print the findings and the verdict; returns the exit status (1 when refused or failing)."""
    from rich.text import Text

    for f in findings:
        line = Text(f"{f.status:>8}  ", style=_STYLE[f.status])
        line.append(printable(f"{f.convention}: {f.message}"))  # model text shown literally, never as markup
        console.print(line)
    refused = [f for f in findings if f.status == "refused"]
    fails = [f for f in findings if f.status == "fails"]
    if refused:
        console.print(literal(f"{folder}: refused ({len(refused)} conventions cannot be derived)",
                              style="bold red"))
    elif fails:
        console.print(literal(f"{folder}: fails ({', '.join(f.convention for f in fails)}): no motion can be "
                              "played on this robot without falling", style="bold red"))
    return 1 if refused or fails else 0


def _check_or_add(args: argparse.Namespace, console: Console) -> int:
    import robots
    from robots.conform import RobotRefusedError, check_folder, conform
    from robots.discovery import robot_dirs, user_robots_dir
    from robots.folder import check_robot_name

    folder = _folder_of(args.name, args.action)
    if args.action == "check":
        findings = check_folder(folder, args.home_key)
        if args.json:
            print(json.dumps([f.__dict__ for f in findings], indent=2))
            return 1 if any(f.status in ("refused", "fails") for f in findings) else 0
        return _print_findings(findings, folder, console)
    name = check_robot_name(args.robot_name or folder.resolve().name)
    if name in robot_dirs():
        raise ValueError(f"a robot named {name!r} exists already ({robot_dirs()[name]}); pick another --name")
    dest = user_robots_dir() / name
    try:
        findings = conform(folder, dest, args.home_key)
    except RobotRefusedError as e:
        raise ValueError(str(e)) from None
    spec = robots.load(name)
    derived = [f.convention for f in findings if f.status in ("derived", "warning")]
    fails = [f for f in findings if f.status == "fails"]
    if args.json:
        print(json.dumps({"name": name, "path": str(dest), "dof": spec.dof,
                          "derived": [f.__dict__ for f in findings if f.status != "ok"]}, indent=2))
    else:
        console.print(literal(f"added {name}: {spec.dof} joints, {spec.mass_kg:.3f} kg, at {dest}"))
        if derived:
            console.print(literal(f"derived or defaulted: {', '.join(derived)} (see 'imitate robots check')"))
        for f in fails:
            console.print(literal(f"fails {f.convention}: {f.message}", style="bold red"))
    return 0


def _remove(args: argparse.Namespace, console: Console) -> int:
    """Delete an added robot's folder (renamed aside first, so a half-deleted robot is never listed)."""
    import shutil

    from robots.catalog import ROBOT_NAMES
    from robots.discovery import robot_dirs, user_robots_dir

    name = args.name
    if not name:
        raise ValueError("'imitate robots remove' needs the name of a robot added with 'imitate robots add'")
    if name in ROBOT_NAMES:
        raise ValueError(f"{name!r} is a built-in robot and cannot be removed")
    found = robot_dirs()
    if name not in found:
        raise ValueError(f"no robot named {printable(name)!r}; robots: {', '.join(found)}")
    folder = found[name]
    if folder.parent.resolve() != user_robots_dir().resolve():
        raise ValueError(f"{name!r} is at {folder}, on IMITATE_ROBOT_PATH, not added with 'imitate robots "
                         "add': remove that folder yourself")
    aside = folder.with_name(f".{name}.removing")
    folder.rename(aside)
    shutil.rmtree(aside)
    console.print(literal(f"removed {name} ({folder})"))
    return 0
