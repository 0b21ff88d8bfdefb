"""`gaitopt` command line: model, walk, optimize, verify, report, video, view.

Every bad input ends with exit status 2 and one line on stderr naming the field, the value and
what is allowed; nothing is written to a run database before the input is validated. Every path
a command writes (an option added with common.add_output_argument) is checked before the command
runs (common.check_output_path), so a path it cannot write is refused before anything is walked.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..errors import InputError
from ..robot.parameters import FOOT_NAMES
from .common import (add_gait_arguments, add_output_argument, check_outputs, foot_line, foot_summary, load_gait,
                     print_json)


class HelpFormatter(argparse.HelpFormatter):
    """argparse's help with an option's value named once, after all its names (`-o, --out DIR`): Python 3.13
    prints it so and 3.11 as `-o DIR, --out DIR`; one layout keeps `--help` and docs/cli.md alike on both."""

    def _format_action_invocation(self, action: argparse.Action) -> str:  # argparse's hook for this line
        if not action.option_strings or action.nargs == 0:
            return super()._format_action_invocation(action)
        return ", ".join(action.option_strings) + " " + self._format_args(
            action, self._get_default_metavar_for_optional(action))


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line, exit status 2, and formats its help with HelpFormatter."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_model(args) -> int:
    from ..robot import load_model, model_facts, write_mjcf

    model = load_model(args.foot)
    facts = model_facts(model, args.foot)
    if args.write_mjcf:
        paths = write_mjcf(args.write_mjcf, args.foot)
        if not args.json:
            print("wrote " + ", ".join(str(p) for p in paths))
    if args.write_urdf:
        from ..robot.urdf import write_urdf

        path = write_urdf(args.write_urdf, args.foot)
        if not args.json:
            print(f"wrote {path}")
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


def _cmd_walk(args) -> int:
    from ..simulation import walk_metrics

    x, problem, source = load_gait(args)
    metrics = walk_metrics(problem.simulator().walk(x))
    foot = foot_summary(problem, x)
    if args.json:
        print_json({**metrics, "settings": problem.describe(), **({"foot_params": foot} if foot else {})})
        return 0
    m = metrics
    print(f"walk of {m['samples'] * problem.settings.sample_s:.2f} s: {source} "
          f"({'completed' if m['completed'] else m['failure']})")
    print(f"  physics: {problem.describe()}")
    if foot:
        print(f"  {foot_line(foot)}")
    print(f"  forward   Z_f {m['forward_mm']:8.1f} mm")
    print(f"  lateral   X_f {m['lateral_mm']:8.1f} mm")
    print(f"  yaw       R_f {m['yaw_deg']:8.2f} deg")
    print(f"  CoM height Y_f {m['com_height_mm']:7.1f} mm (standing {m['start_com_height_mm']:.1f} mm)")
    print(f"  samples   N   {m['samples']:8d} / {problem.settings.n_samples}")
    print(f"  foot slip     {m['slip_mm']:8.1f} mm, twist {m['twist_deg']:.1f} deg, steps {m['steps']}")
    print(f"  servo torque  peak demand {m['torque_ratio']:.2f} x limit, saturated {m['saturated_s']:.2f} s")
    print(f"  toes          load share mean {m['toe_load_share_mean'] * 100:.1f} %, "
          f"p95 {m['toe_load_share_p95'] * 100:.1f} %, deflection up to {m['toe_deflection_max_deg']:.1f} deg")
    print(f"  energy        servo work {m['work_j']:.2f} J, electrical {m['electrical_j']:.2f} J, "
          f"cost of transport {m['cost_of_transport']:.1f} (mechanical {m['mechanical_cost_of_transport']:.2f})")
    print(f"  toe springs   stored {m['toe_spring_stored_j'] * 1e3:.2f} mJ, returned {m['toe_spring_returned_j'] * 1e3:.2f} mJ")
    print(f"  roll-over     {m['rollover_share'] * 100:.0f} % of the foot, heel strike {m['heel_strike_share'] * 100:.0f} %, "
          f"toe-off {m['toe_off_share'] * 100:.0f} % of {m['rollover_stances']} stances")
    print(f"  CoM height    sinusoid at the step frequency R^2 {m['com_vertical_sine_r2']:.2f}, "
          f"amplitude {m['com_vertical_amplitude_mm']:.1f} mm")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the `gaitopt` command."""
    parser = _Parser(prog="gaitopt", description="Walking gaits for the KHR-3HV by approximated optimization.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("model", help="print the robot model's facts")
    p.add_argument("--foot", choices=FOOT_NAMES, default="toed")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_output_argument(p, "--write-mjcf", kind="dir", metavar="DIR",
                        help="also write the robot and scene MJCF files into DIR")
    add_output_argument(p, "--write-urdf", kind="dir", metavar="DIR",
                        help="also write the robot's URDF (trunk and sole frames) into DIR")
    p.set_defaults(func=_cmd_model)

    p = sub.add_parser("walk", help="simulate one 4.8 s walk and print its metrics")
    add_gait_arguments(p)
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
    from . import hardware_commands

    hardware_commands.register(sub)
    from . import zmp_commands  # the ZMP walk (issue 22); placo is checked when the command runs

    zmp_commands.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `gaitopt` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        check_outputs(args)  # every path the command writes, before it simulates or renders anything
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # here, not at exit, so that a reader gone away is caught below
        return rc
    except BrokenPipeError:  # whoever read stdout went away (`gaitopt model | head`): stop without a word
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the exit's own flush has nowhere to fail
        return 141  # 128 + SIGPIPE, as a shell reports a command that a closed pipe stopped
    except InputError as exc:
        print(f"gaitopt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
