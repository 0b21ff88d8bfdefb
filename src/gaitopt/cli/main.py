"""`gaitopt` command line: model, walk, optimize, verify, report, video, view.

Every bad input ends with exit status 2 and one line on stderr naming the field, the value and
what is allowed; nothing is written to a run database before the input is validated.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from ..errors import InputError

FEET = ("toed", "flat")


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line, exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _json_default(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)


def print_json(obj: dict) -> None:
    """One JSON object on one line (NaN becomes null)."""
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in obj.items()}
    print(json.dumps(clean, default=_json_default))


def _positive_int(name: str, low: int = 1, high: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: '{text}' is not a whole number") from None
        if value < low or (high is not None and value > high):
            allowed = f">= {low}" if high is None else f"{low}..{high}"
            raise argparse.ArgumentTypeError(f"{name}: {value} is outside the allowed range {allowed}")
        return value

    return parse


def _cmd_model(args) -> int:
    from ..robot import load_model, model_facts, write_mjcf

    model = load_model(args.foot)
    facts = model_facts(model, args.foot)
    if args.write_mjcf:
        paths = write_mjcf(args.write_mjcf, args.foot)
        if not args.json:
            print("wrote " + ", ".join(str(p) for p in paths))
    if args.json:
        print_json(facts.as_dict())
        return 0
    print(f"KHR-3HV, {args.foot} foot")
    print(f"  total mass              {facts.total_mass_kg:.3f} kg")
    print(f"  standing height         {facts.height_mm:.1f} mm")
    print(f"  standing CoM height     {facts.standing_com_height_mm:.1f} mm")
    print(f"  toe joints per foot     {facts.toe_joints_per_foot}")
    stiff = facts.toe_stiffness_nmm_per_deg
    print(f"  toe springs             big {stiff['big']} N*mm/deg, lesser {stiff['lesser']} N*mm/deg")
    print(f"  servo joints ({len(facts.servo_joints)})       " + ", ".join(facts.servo_joints))
    return 0


def _load_design(path):
    from ..gait.params_io import load_params
    from ..problem.defaults import DEFAULT_GAIT

    if path is None:
        return DEFAULT_GAIT.copy(), {}
    return load_params(path)


def _cmd_walk(args) -> int:
    from ..simulation import WalkSimulator

    x, data = _load_design(args.params)
    foot = args.foot or data.get("foot", "toed")
    if foot not in FEET:
        raise InputError(f"foot: '{foot}' is not one of toed, flat")
    result = WalkSimulator(foot).walk(x)
    metrics = result.metrics()
    if args.json:
        print_json(metrics)
        return 0
    print(f"walk of {result.samples * 0.02:.2f} s, {foot} foot ({'completed' if result.completed else result.failure})")
    print(f"  forward   Z_f {result.forward_mm:8.1f} mm")
    print(f"  lateral   X_f {result.lateral_mm:8.1f} mm")
    print(f"  yaw       R_f {result.yaw_deg:8.2f} deg")
    print(f"  CoM height Y_f {result.com_height_mm:7.1f} mm")
    print(f"  samples   N   {result.samples:8d} / 240")
    print(f"  foot slip     {result.slip_mm:8.1f} mm, steps {result.steps}, peak torque {result.peak_torque_nm:.2f} N*m")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the `gaitopt` command."""
    parser = _Parser(prog="gaitopt", description="Walking gaits for the KHR-3HV by approximated optimization.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("model", help="print the robot model's facts")
    p.add_argument("--foot", choices=FEET, default="toed")
    p.add_argument("--json", action="store_true", help="one JSON object")
    p.add_argument("--write-mjcf", metavar="DIR", help="also write the robot and scene MJCF files into DIR")
    p.set_defaults(func=_cmd_model)

    p = sub.add_parser("walk", help="simulate one 4.8 s walk and print its metrics")
    p.add_argument("--foot", choices=FEET, default=None, help="default: the params file's foot, else toed")
    p.add_argument("--params", metavar="FILE", help="JSON or TOML file with key x (16 numbers, deg)")
    p.add_argument("--json", action="store_true", help="one JSON object")
    p.set_defaults(func=_cmd_walk)

    from . import commands

    commands.register(sub)
    try:
        from . import report_commands
    except ImportError:  # the report part is optional at import time (matplotlib, imageio)
        report_commands = None
    if report_commands is not None:
        report_commands.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `gaitopt` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"gaitopt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
