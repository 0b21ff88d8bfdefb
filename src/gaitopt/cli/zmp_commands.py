"""`gaitopt zmp`: the conventional method, a ZMP walk planned by placo, walked in MuJoCo and fitted to Eq. 1.

    gaitopt zmp                                   # plan with the defaults, walk it, fit Eq. 1, walk the fit
    gaitopt zmp --step-length 25 --com-height 220 --json
    gaitopt zmp -o out/zmp                        # out/zmp/zmp_walk.json (frames), out/zmp/zmp_fit.json (params)
    gaitopt walk --params out/zmp/zmp_fit.json    # the fit is a params file like any other gait
    gaitopt walk --frames out/zmp/zmp_walk.json   # the walk itself is a gait source too (gait.frames):
    gaitopt verify --frames out/zmp/zmp_walk.json #   walk, verify, report, video and export take --frames

Needs placo (a dependency); without it the command ends with one line saying so.
"""

from __future__ import annotations

from pathlib import Path

from ..robot.parameters import FOOT_NAMES
from .common import add_output_argument, check_out_dir, parse_number, print_json, write_json

#: Flag -> (ZmpParams field, type, unit for the help).
_FLAGS = {
    "--step-length": ("step_length_mm", float, "mm"),
    "--cycle": ("cycle_s", float, "s"),
    "--com-height": ("com_height_mm", float, "mm"),
    "--foot-lift": ("foot_lift_mm", float, "mm"),
    "--zmp-margin": ("zmp_margin_mm", float, "mm"),
    "--double-support": ("double_support_share", float, "share of each step"),
    "--steps": ("steps", int, "0: as many as fit"),
    "--trunk-pitch": ("trunk_pitch_deg", float, "deg"),
}


def register(sub) -> None:
    """Add the `zmp` sub-command."""
    from ..zmp.plan import ZmpParams

    defaults = ZmpParams()
    p = sub.add_parser("zmp", help="plan a ZMP walk with placo, walk it in MuJoCo, fit it to Eq. 1")
    for flag, (name, _, unit) in _FLAGS.items():
        low, high, _ = ZmpParams.RANGES[name]
        p.add_argument(flag, dest=name, default=None, metavar=unit.split()[0].upper() if unit[0].isalpha() else "N",
                       help=f"{name} ({unit}; {low:g}..{high:g}, default {getattr(defaults, name):g})")
    p.add_argument("--foot", choices=FOOT_NAMES, default="toed")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_output_argument(p, "-o", "--out", kind="dir", metavar="DIR", default=None,
                        help="write DIR/zmp_walk.json (the joint frames) and DIR/zmp_fit.json "
                             "(a params file of the fit)")
    p.set_defaults(func=cmd_zmp)


def zmp_params_from_args(args):
    """ZmpParams from the flags (each checked against its range, one-line error naming it)."""
    from ..zmp.plan import ZmpParams

    values = {}
    for flag, (name, kind, _) in _FLAGS.items():
        low, high, unit = ZmpParams.RANGES[name]
        value = parse_number(flag.lstrip("-"), getattr(args, name), kind, low, high, f" {unit}" if unit else "")
        if value is not None:
            values[name] = value
    return ZmpParams(**values)


def _frames_payload(walk, result: dict) -> dict:
    """The joint trajectory file: every 20 ms frame of the plan in walk time, and what was measured."""
    return {
        "what": "ZMP walk planned by placo: servo joint angles (deg) every frame_s, in walk time (s)",
        "foot": walk.foot,
        "params": walk.params.as_dict(),
        "frame_s": float(walk.times_s[1] - walk.times_s[0]),
        "joint_names": list(walk.joint_names),
        "times_s": [float(walk.start_s + t) for t in walk.times_s],
        "start_s": float(walk.start_s),
        "joints_deg": [[float(v) for v in row] for row in walk.joints_deg],  # full precision: walks as the plan
        "com_planned_mm": [[float(v) * 1e3 for v in row] for row in walk.com_m],
        "zmp_planned_mm": [[float(v) * 1e3 for v in row] for row in walk.zmp_m],
        "zmp_inside_mm": [float(v) for v in walk.zmp_inside_mm],
        "plan": result["plan"],
        "walk": result["walk"],
    }


def _write(out: Path, walk, result: dict) -> list[Path]:
    from ..gait.functions import CYCLE_S
    from ..gait.space import PAPER_SPACE, GaitSpace
    from ..params_io import save_params

    check_out_dir(out)
    frames = out / "zmp_walk.json"
    write_json(frames, _frames_payload(walk, result))
    fit = result["fit"]
    x, space = list(fit["x"]), PAPER_SPACE
    if abs(fit["cycle_s"] - CYCLE_S) > 1e-9:
        x, space = x + [fit["cycle_s"]], GaitSpace(free_cycle=True)
    details = {k: v for k, v in fit.items() if k != "x"}
    params = save_params(out / "zmp_fit.json", x, space, foot=walk.foot,
                         metrics={"source": "least-squares Eq. 1 fit of the placo ZMP walk", **details})
    return [frames, params]


def evaluate(sim, walk) -> dict:
    """The ZMP walk and its Eq. 1 fit, each walked once by `sim` (a WalkSimulator): metrics, feasibility by the
    paper's constraints, and where the CoP was before a fall."""
    from ..gait.functions import CYCLE_S
    from ..problem.problem import paper_feasible
    from ..simulation import walk_metrics
    from ..zmp.evaluate import cop_before_fall, walk_zmp
    from ..zmp.fit import fit_walk

    traj, metrics = walk_zmp(sim, walk)
    fit = fit_walk(walk)
    paper_cycle = abs(fit.cycle_s - CYCLE_S) < 1e-9 and _space_dim(sim) == len(fit.x)
    fit_traj = sim.walk(fit.x) if paper_cycle else None
    out = {
        "plan": walk.summary(),
        "walk": {**metrics, "feasible": paper_feasible(metrics, sim.standing_com_height_mm)},
        "fit": fit.as_dict(),
    }
    if not metrics["completed"]:
        out["walk"]["fall"] = cop_before_fall(traj, walk)
    if fit_traj is None:
        out["fit"]["walk_skipped"] = (f"the fit's cycle is {fit.cycle_s:g} s, not the paper's {CYCLE_S:g} s: walk its "
                                      "params file in the free-cycle space (x has cycle_s after the 16)")
    else:
        fm = walk_metrics(fit_traj)
        out["fit"]["walk"] = {**fm, "feasible": paper_feasible(fm, sim.standing_com_height_mm)}
        if not fm["completed"]:
            out["fit"]["walk"]["fall"] = cop_before_fall(fit_traj)
    return out


def _space_dim(sim) -> int:
    """Design-vector length the simulator walks (16 for the paper's space)."""
    space = getattr(sim, "space", None) or getattr(sim.settings, "gait", None)
    return int(space.dim) if space is not None else 16


def cmd_zmp(args) -> int:
    """Plan, walk, fit, walk the fit; print or write the results."""
    from ..zmp._placo import require_placo

    require_placo()
    zp = zmp_params_from_args(args)
    from ..simulation import WalkSimulator
    from ..zmp.plan import plan_walk

    walk = plan_walk(zp, foot=args.foot)
    sim = WalkSimulator(args.foot)
    result = evaluate(sim, walk)
    result["settings"] = sim.settings.describe()
    written = _write(Path(args.out), walk, result) if args.out else []
    if args.json:
        print_json({**result, "written": [str(p) for p in written]})
        return 0
    plan, m, fit = result["plan"], result["walk"], result["fit"]
    z = zp
    print(f"ZMP walk (placo), {args.foot} foot: step {z.step_length_mm:g} mm, cycle {z.cycle_s:g} s, "
          f"CoM {z.com_height_mm:g} mm, lift {z.foot_lift_mm:g} mm, ZMP margin {z.zmp_margin_mm:g} mm")
    print(f"  plan      {plan['steps']} steps, {plan['start_s']:.2f}-{plan['end_s']:.2f} s, "
          f"planned CoM travel {plan['planned_forward_mm']:.1f} mm, ZMP at least "
          f"{plan['zmp_inside_min_mm']:.1f} mm inside its support, IK foot error {plan['ik_foot_error_mm']:.3f} mm")
    print(f"  physics   {result['settings']}")
    _print_walk("open loop", m)
    print(f"  Eq. 1 fit x = [{' '.join(f'{v:.2f}' for v in fit['x'])}] deg, "
          f"RMS residual roll/hip/knee/ankle {' '.join(f'{v:.1f}' for v in fit['rms_deg'])} deg")
    if "walk" in fit:
        _print_walk("Eq. 1 fit", fit["walk"])
    else:
        print(f"  Eq. 1 fit not walked: {fit['walk_skipped']}")
    for path in written:
        print(f"wrote {path}")
    return 0


def _print_walk(label: str, m: dict) -> None:
    state = "completed" if m["completed"] else m["failure"]
    print(f"  {label:<9} N {m['samples']}/240 ({state}), Z_f {m['forward_mm']:.1f} mm, X_f {m['lateral_mm']:.1f} mm, "
          f"R_f {m['yaw_deg']:.2f} deg, Y_f {m['com_height_mm']:.1f} mm, steps {m['steps']}, slip {m['slip_mm']:.1f} mm, "
          f"{'feasible' if m['feasible'] else 'infeasible'} (paper's constraints)")
    fall = m.get("fall")
    if fall and "cop_margin_min_mm" in fall:
        text = (f"            before the fall the CoP came {fall['cop_margin_min_mm']:.1f} mm inside the support "
                f"polygon (negative: outside) at {fall['at_s']:.2f} s")
        if "zmp_planned_inside_mm" in fall:
            text += f"; the plan had its ZMP {fall['zmp_planned_inside_mm']:.1f} mm inside"
        print(text)
