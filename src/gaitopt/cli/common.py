"""What the `gaitopt` commands share: number flags, JSON output, and where a gait comes from.

A gait is named by a run directory (its best.json and the run's physics), by `--params FILE`,
by `--frames FILE` (joint frames in walk time, gait.frames: a ZMP walk from `gaitopt zmp -o`),
or by none of them (the documented default gait); `--config FILE` sets the physics from its
`[simulation]` table, so any gait can be re-simulated under any setting.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from ..errors import InputError, check_choice, check_number, read_user_toml
from ..jsonable import dumps
from ..robot.parameters import FOOT_NAMES


def print_json(obj: dict) -> None:
    """One JSON object on one line (NaN becomes null)."""
    print(dumps(obj))


def write_json(path: Path, obj: dict) -> None:
    """A JSON file, indented (NaN becomes null)."""
    Path(path).write_text(dumps(obj, indent=2) + "\n")


def add_progress_argument(p) -> None:
    """--progress: the progress bar on stderr even when stderr is not a terminal."""
    p.add_argument("--progress", action="store_true",
                   help="show the progress bar on stderr even when it is not a terminal (never with --json)")


def shows_progress(args) -> bool:
    """Whether a command shows its progress bar: never with --json (stdout is then one JSON object, and
    the bar would be noise beside it); else when stderr is a terminal or --progress asks for it."""
    if getattr(args, "json", False):
        return False
    return bool(getattr(args, "progress", False)) or sys.stderr.isatty()


def progress_bar(label: str, unit: str = "walk", show: bool = True):
    """A tqdm bar on stderr counted in `unit` (walk, frame), as a progress callback(done, total); None when
    not shown. The bar starts at the first call and closes when done reaches total."""
    if not show:
        return None
    from tqdm import tqdm

    bar = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, unit=unit, desc=label, file=sys.stderr, dynamic_ncols=True)
        bar.n = done
        bar.refresh()
        if done >= total:
            bar.close()

    return update


def parse_number(name: str, text: str | None, kind=int, low: float | None = None, high: float | None = None,
                 unit: str = ""):
    """A flag's text as int or float (None stays None); one-line InputError naming the flag and range."""
    if text is None:
        return None
    try:
        value = kind(text)
    except (TypeError, ValueError):
        raise InputError(f"{name}: '{text}' is not a {'whole number' if kind is int else 'number'}") from None
    low = -math.inf if low is None else low
    high = math.inf if high is None else high
    return check_number(name, value, low, high, integer=kind is int, unit=unit.strip())


def add_gait_arguments(p, run_dir_optional: bool = True) -> None:
    """RUN_DIR, --params, --foot and --config: where a gait and its physics come from."""
    p.add_argument("run_dir", nargs="?" if run_dir_optional else None, metavar="RUN_DIR",
                   help="the best design of this run (directory)")
    p.add_argument("--params", metavar="FILE",
                   help="JSON or TOML params file: key x, the design in its space (key space; none: Eq. 1, 16 numbers, deg)")
    add_frames_argument(p)
    p.add_argument("--foot", choices=FOOT_NAMES, default=None,
                   help="default: the run's, params or frames file's foot, else toed")
    p.add_argument("--config", metavar="FILE.toml", default=None,
                   help="simulate under this file's [simulation] settings (and draw its [perturbations], if it has "
                        "that table)")
    p.add_argument("--servo", metavar="SERVO.toml", default=None, help="servo model from `gaitopt sysid`")
    add_space_argument(p, "the design space of the default gait, when no RUN_DIR, --params or --frames names one: "
                          "zmp (default) walks the ZMP walk engine's default walk, paper Eq. 1's default gait "
                          "(a params file or run says its own space)")


def add_space_argument(p, help_text: str) -> None:
    """--space paper|zmp: the design space (gait.space.FAMILIES; zmp.space)."""
    from ..gait.space import FAMILIES

    p.add_argument("--space", choices=FAMILIES, default=None, help=help_text)


def add_frames_argument(p) -> None:
    """--frames FILE: a joint-frames gait (gait.frames) as the gait source."""
    p.add_argument("--frames", metavar="FILE",
                   help="JSON joint frames in walk time (joint_names, frame_s, joints_deg; `gaitopt zmp -o DIR` "
                        "writes DIR/zmp_walk.json): walked as a gait with no design variables")


def config_changes(args) -> dict:
    """What `--config FILE` changes in a gait's problem: the physics (`[simulation]`) and, only when the
    file has a `[perturbations]` table, the error drawn (else the run's own stays); {} without --config."""
    from ..config import load_config

    if not getattr(args, "config", None):
        return {}
    given = load_config(args.config)
    changes = {"settings": given.simulation}
    if "perturbations" in read_user_toml(Path(args.config), "config"):
        changes["perturbation_ranges"] = given.perturbations
    return changes


def load_frames(args):
    """(x, problem, source) of the joint-frames gait `--frames FILE` names (gait.frames.FrameGait).

    x is empty (frames have no design variables) and the problem is the default one with the
    frames as its gait source: the same foot, physics, servo model and constraints as a params
    file gets (--foot, else the file's foot, else toed; --config; --servo).
    """
    from dataclasses import replace

    import numpy as np

    from ..config import RunConfig
    from ..gait.frames import load_frames as read_frames

    path = args.frames
    if getattr(args, "run_dir", None) or getattr(args, "params", None):
        raise InputError("source: give one of RUN_DIR, --params FILE or --frames FILE")
    gait = read_frames(path)
    foot = check_choice("foot", getattr(args, "foot", None) or gait.foot or "toed", FOOT_NAMES)
    changes = {"foot": foot, "space": gait, "lower": (), "upper": ()}
    changes.update(config_changes(args))
    servo = load_servo(args)
    if servo is not None:
        changes["servo"] = servo
    return np.zeros(0), replace(RunConfig().problem(), **changes), f"joint frames in {path}, {foot} foot"


def frames_verify_path(frames) -> Path:
    """Where `gaitopt verify --frames FILE` writes its report: FILE.verify.json beside FILE."""
    path = Path(frames)
    return path.with_name(f"{path.stem}.verify.json")


def load_gait(args, allow_default: bool = True):
    """(x, problem, source) of the gait that RUN_DIR, --params, --frames (`load_frames`) or none names.

    The problem is the run's own (its stored config: foot, physics, servo model, constraints) or,
    for a params file, the default problem; --config replaces its physics (and, when the file has a
    `[perturbations]` table, the error drawn), --foot its foot and --servo its servo model. Its
    design space is the design's own (params key `space`).
    """
    from dataclasses import replace

    from ..config import RunConfig, stored_config
    from ..params_io import gait_space_of, load_params
    from ..problem.defaults import DEFAULT_BOUNDS, DEFAULT_GAIT
    from ..storage.rundb import RunDatabase

    if getattr(args, "frames", None):
        return load_frames(args)
    run_dir, params = getattr(args, "run_dir", None), getattr(args, "params", None)
    if run_dir and params:
        raise InputError("source: give either RUN_DIR or --params FILE, not both")
    config = RunConfig()
    if run_dir:
        d = Path(run_dir)
        if not (d / "best.json").exists():
            raise InputError(f"run_dir: '{d}' holds no best.json (not a finished gaitopt run)")
        x, data = load_params(d / "best.json")
        if (d / "run.db").exists():
            with RunDatabase.in_directory(d, readonly=True) as db:
                stored = db.info().get("config")
            if stored:
                config = stored_config(stored)
        source = f"best design of {d}"
    elif params:
        x, data = load_params(params)
        source = f"design in {params}"
    elif allow_default and (getattr(args, "space", None) or config.gait.family) == "zmp":
        from ..zmp.space import ZmpSpace

        x, data, source = ZmpSpace().default_design(), {"space": ZmpSpace().as_dict()}, "ZMP walk engine's default walk"
    elif allow_default:
        x, data, source = DEFAULT_GAIT.copy(), {}, "Eq. 1's default gait"
    else:
        raise InputError("source: give RUN_DIR, --params FILE or --frames FILE")
    changes = config_changes(args)
    foot = check_choice("foot", getattr(args, "foot", None) or data.get("foot") or config.foot, FOOT_NAMES)
    changes["foot"] = foot
    servo = load_servo(args)
    if servo is not None:
        changes["servo"] = servo
    problem = config.problem()
    # The design's own space decides how its numbers are read, whatever the config says.
    space = gait_space_of(data)
    asked = getattr(args, "space", None)
    if asked is not None and asked != space.family:
        raise InputError(f"space: {source} is a design of the {space.family} space, not of {asked}")
    if space != problem.space:
        changes.update(space=space, lower=tuple(DEFAULT_BOUNDS[:, 0]), upper=tuple(DEFAULT_BOUNDS[:, 1]))
    if space.codesign == "foot":
        if foot != "toed":
            raise InputError(f"foot: the design co-designs the toed foot (space.codesign = foot); '{foot}' does not apply")
        return x, replace(problem, **changes), f"{source}, its co-designed toed foot"
    return x, replace(problem, **changes), f"{source}, {foot} foot"


def foot_summary(problem, x) -> dict | None:
    """A co-designed gait's foot in mm, N*mm/deg and g (robot.foot_design.describe_foot); None otherwise."""
    from ..robot.foot_design import describe_foot

    foot = problem.space.foot_params(x)
    return None if foot is None else describe_foot(foot)


def foot_line(summary: dict) -> str:
    """One line naming a co-designed foot's numbers."""
    widths = "/".join(f"{w:.1f}" for w in summary["toe_widths_mm"])
    return (f"co-designed foot: {summary['length_mm']:.1f} x {summary['width_mm']:.0f} mm, heel "
            f"{summary['heel_length_mm']:.1f} mm, toes {summary['toe_length_mm']:.1f} mm long ({widths} mm wide), "
            f"ankle {summary['ankle_from_heel_back_mm']:.1f} mm from the heel's back, springs "
            f"{summary['big_toe_stiffness_nmm_per_deg']:.3g}/{summary['lesser_toe_stiffness_nmm_per_deg']:.3g} N*mm/deg")


def servo_from_file(path):
    """The servo model of a servo.toml written by `gaitopt sysid` (its delay folded in)."""
    from dataclasses import replace

    from ..hardware.sysid import load_servo_override

    servo, delay_s = load_servo_override(path)
    return replace(servo, delay_s=delay_s)


def servo_overrides(path: str | None) -> dict:
    """Config overrides (servo.*) from a servo.toml; empty without one."""
    if path is None:
        return {}
    from dataclasses import asdict

    return {f"servo.{k}": v for k, v in asdict(servo_from_file(path)).items()}


def with_prior_from(config, path: str):
    """The run config with its prior centre read from a params file (a paper design is widened into the
    run's gait space); says on stderr which values lie outside the bounds and are clipped."""
    import dataclasses

    from ..params_io import gait_space_of, load_params

    if not config.prior:
        raise InputError("prior-from: gives the prior designs' centre; it cannot be used with --no-prior")
    x, mapping = load_params(path, "prior-from")
    space = gait_space_of(mapping, "prior-from")
    if space != config.gait:
        if not space.is_paper:
            raise InputError(f"prior-from: '{path}' is a design of {space.describe()}; the run's gait space is "
                             f"{config.gait.describe()}")
        x = config.gait.widen(x)
    try:
        config = dataclasses.replace(config, prior_centre=tuple(float(v) for v in x))
    except ValueError as exc:
        raise InputError(f"prior-from: {exc}") from None
    b = config.bounds_array()
    outside = [f"{n} {v:.1f} -> {min(max(v, lo), hi):.1f}" for n, v, (lo, hi) in zip(config.gait.names, x, b)
               if not lo <= v <= hi]
    if outside:
        print(f"gaitopt optimize: prior-from: {len(outside)} of {len(x)} values lie outside the bounds and are "
              f"clipped: {', '.join(outside)}", file=sys.stderr)
    return config


def load_servo(args):
    """The servo model of `--servo FILE`, or None (the datasheet defaults)."""
    path = getattr(args, "servo", None)
    return None if path is None else servo_from_file(path)


def check_out_dir(out: Path) -> None:
    """Create DIR if needed and check that it is a writable directory; InputError naming `out` otherwise."""
    if out.exists() and not out.is_dir():
        raise InputError(f"out: '{out}' exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"out: cannot create '{out}': {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise InputError(f"out: '{out}' is not writable")
    probe = out / ".write-test"
    try:
        probe.write_bytes(b"0" * 4096)
        probe.unlink()
    except OSError as exc:
        raise InputError(f"out: cannot write in '{out}': {exc.strerror}") from None


#: Namespace attribute listing a sub-command's output options: (dest, kind, field) for each.
OUTPUTS = "_output_paths"


def add_output_argument(p, *flags, kind: str = "file", **kwargs):
    """An option naming a path the command writes: a "file" (its folder must exist) or a "dir" (created
    with its parents). `main` checks every one given (check_output_path) before the command runs, so a
    path that cannot be written is one line and exit 2 before anything is simulated or rendered."""
    if kind not in ("file", "dir"):
        raise ValueError(f"kind: {kind!r} is not file or dir")
    action = p.add_argument(*flags, **kwargs)
    field = next((f for f in flags if f.startswith("--")), flags[0]).lstrip("-")
    p.set_defaults(**{OUTPUTS: [*(p.get_default(OUTPUTS) or ()), (action.dest, kind, field)]})
    return action


def check_outputs(args) -> None:
    """check_output_path for every output option of the command that `args` holds (add_output_argument)."""
    for dest, kind, field in getattr(args, OUTPUTS, None) or ():
        value = getattr(args, dest, None)
        if value is not None:
            check_output_path(value, field, kind)


def _exists(path: Path, field: str) -> bool:
    try:
        return path.exists()
    except (OSError, ValueError) as exc:
        raise InputError(f"{field}: cannot use the path '{path}' ({getattr(exc, 'strerror', None) or exc})") from None


def check_output_path(path, field: str, kind: str = "file") -> Path:
    """`path` as a Path when the command can write it, else an InputError of one line naming `field`.

    A "file": not a directory, in an existing folder. A "dir": not a file; the directories still missing
    are created later, so the nearest one that exists must be a directory. Either way that folder must
    take a new file (a probe file is made and removed: a read-only filesystem, /proc or /sys, a full or
    foreign-owned folder all fail here, root or not). Nothing else is created.
    """
    text = str(path)
    if not text or "\0" in text:
        raise InputError(f"{field}: {text!r} is not a path (give a {'folder' if kind == 'dir' else 'file'} to write)")
    path = Path(text)
    if kind == "dir":
        if _exists(path, field) and not path.is_dir():
            raise InputError(f"{field}: '{path}' exists and is not a directory (give a folder to write into)")
        folder = path
    else:
        if _exists(path, field) and path.is_dir():
            raise InputError(f"{field}: '{path}' is a directory (give a file name to write)")
        folder = path.parent
    nearest = folder
    while not _exists(nearest, field) and nearest != nearest.parent:
        nearest = nearest.parent
    if _exists(nearest, field) and not nearest.is_dir():
        raise InputError(f"{field}: cannot write '{path}': '{nearest}' is a file, not a folder")
    if kind == "file" and nearest != folder:
        raise InputError(f"{field}: folder '{folder}' does not exist (create it, or give a path in an existing folder)")
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".gaitopt-write-test-", dir=nearest)
    except OSError as exc:
        verb = "create" if kind == "dir" and nearest != path else "write"
        raise InputError(f"{field}: cannot {verb} '{path}': folder '{nearest}' takes no new files "
                         f"({exc.strerror or exc.__class__.__name__}); give a path in a writable folder") from None
    os.close(fd)
    os.unlink(probe)
    return path
