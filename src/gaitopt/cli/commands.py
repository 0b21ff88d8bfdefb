"""Sub-commands beyond model and walk: optimize (and verify, report, video, view when present)."""

from __future__ import annotations

import math
import shlex
import sqlite3
import sys
import time
from pathlib import Path

from ..errors import InputError
from ..gait.space import CODESIGNS, STABILIZERS
from ..robot.foot_design import FOOT_STARTS
from ..robot.parameters import FOOT_NAMES
from .common import (add_gait_arguments, add_progress_argument, add_space_argument, check_out_dir, foot_line,
                     foot_summary, frames_verify_path, load_gait, parse_number, print_json, progress_bar, servo_overrides,
                     shows_progress, with_prior_from, write_json)
from ..optimizers.minimize import METHODS
from ..problem.problem import PAPER_FORWARD_MM, PAPER_LATERAL_MM, PAPER_YAW_DEG
from ..problem.ranking import total_walks
from ..verify import VERIFY_DRAWS, VERIFY_FACTOR_DRAWS, VERIFY_SEED, breaks_rows, result_rows

#: The paper's optimum (section 4): X_f, Z_f, R_f in mm, mm, deg.
PAPER = {"lateral_mm": PAPER_LATERAL_MM, "forward_mm": PAPER_FORWARD_MM, "yaw_deg": PAPER_YAW_DEG, "com_height_mm": None}


def register(sub) -> None:
    """Add the optimization, verification and report sub-commands."""
    p = sub.add_parser("optimize", help="optimize a gait; resumes when DIR already holds a run")
    p.add_argument("--method", choices=METHODS, default=None)
    p.add_argument("--budget", type=str, default=None, help="simulations to spend (default 1000)")
    p.add_argument("--seed", type=str, default=None)
    p.add_argument("--workers", type=str, default=None, help="N processes, 'serial' or 'threads:N' (default: the cores)")
    p.add_argument("--scheduler", type=str, default=None, help="Dask: local:N or tcp://HOST:PORT")
    p.add_argument("--foot", choices=FOOT_NAMES, default=None)
    p.add_argument("--config", metavar="FILE.toml", default=None)
    p.add_argument("--max-slip", type=str, default=None, metavar="MM", help="slip constraint, mm (0: off)")
    p.add_argument("--objective", choices=("robust", "paper"), default=None,
                   help="robust (default): 20th percentile of Z_f over K walks, walking required, constraints in "
                        "80 %% of them; paper: Eq. 16 on the nominal walk")
    p.add_argument("--stages", type=str, default=None, metavar="1,4,16",
                   help="racing stages of the robust objective, cumulative walks; K = the last (default 1,4,16)")
    p.add_argument("--no-prior", action="store_true", help="start every method blind: no prior designs")
    p.add_argument("--prior-from", metavar="PARAMS.json", default=None,
                   help="draw the prior designs around this gait (a params file, e.g. gaitopt zmp's zmp_fit.json), "
                        "clipped into the bounds")
    add_space_argument(p, "the design space: zmp (default), the ZMP walk engine's 7 parameters (step length, "
                          "cycle, CoM height, foot lift, ZMP margin, double support, trunk pitch), each design "
                          "planned by placo and walked; paper, Eq. 1's 16 coefficients (deg), the default with "
                          "--objective paper, --clearance, --free-cycle or --codesign")
    p.add_argument("--clearance", action="store_true", default=None,
                   help="widen Eq. 1's design (--space paper): knee and ankle sin(2wt) terms e3, e4 (deg)")
    p.add_argument("--free-cycle", action="store_true", default=None,
                   help="widen Eq. 1's design (--space paper): the gait cycle cycle_s as a design variable (s)")
    p.add_argument("--stabilizer", choices=STABILIZERS, default=None,
                   help="gyro: torso pitch/roll rate fed back to hips and ankles, four gains as design variables; "
                        "step: a swing foot that lands early moves the walk on to its touchdown (foot contacts); "
                        "gyro+step: both")
    p.add_argument("--codesign", choices=CODESIGNS, default=None,
                   help="foot: the toed foot's big-toe width ratio, toe length, heel ratio, ankle position and "
                        "toe-spring scale as design variables beside Eq. 1's gait (--space paper; bounds: "
                        "[robot.foot])")
    p.add_argument("--foot-start", choices=tuple(FOOT_STARTS), default=None,
                   help="where a co-design's prior designs start the foot: short (default), the paper's foot with "
                        "heel ratio 0.72, 100 mm long; paper, the paper's 123 mm foot")
    p.add_argument("--servo", metavar="SERVO.toml", default=None, help="servo model from `gaitopt sysid`")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--force", action="store_true", help="resume DIR even if its config differs")
    p.add_argument("--no-report", action="store_true")
    p.add_argument("--no-verify", action="store_true")
    p.add_argument("--json", action="store_true", help="last line: one JSON object")
    add_progress_argument(p)
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("verify", help="re-simulate a gait at dt/2, under the other contact model and perturbations")
    add_gait_arguments(p)
    p.add_argument("--draws", type=str, default=str(VERIFY_DRAWS),
                   help=f"perturbed walks, one per draw (default {VERIFY_DRAWS})")
    p.add_argument("--seed", type=str, default=str(VERIFY_SEED), help="seed of the perturbations")
    p.add_argument("--factor-draws", type=str, default=str(VERIFY_FACTOR_DRAWS),
                   help=f"draws of each one-factor check (at most --draws; default {VERIFY_FACTOR_DRAWS})")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_progress_argument(p)
    p.set_defaults(func=cmd_verify)


def _resume_or_start(store, config, force: bool) -> bool:
    """Record the config in a new run, or check it against the stored one. True when resuming."""
    from ..version import __version__
    from ..config import identity_differences, to_dict

    info = store.info()
    if "config" not in info:
        store.set_info(config=to_dict(config), identity=config.identity(), code_version=__version__,
                       seed=config.seed, method=config.method, created=time.time())
        return False
    stored, identity = info.get("identity", {}), config.identity()
    if stored != identity and not force:
        diff = identity_differences(stored, identity)
        raise InputError(f"out: the run in this directory was made with a different config ({'; '.join(diff)}); "
                         "use a new --out, set the stored values in --config to resume it, or --force to resume it "
                         "under the new one")
    if stored != identity:  # --force: the run goes on under the new config, the old one kept beside it
        store.set_info(identity=identity, forced_from=stored)
    store.set_info(config=to_dict(config), resumed=time.time())
    return True


def _stages(text: str | None):
    """--stages 1,4,16 as a list of whole numbers (checked by the config)."""
    if text is None:
        return None
    try:
        return [int(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        raise InputError(f"stages: '{text}' is not a list of whole numbers like 1,4,16") from None


def _stored(store) -> int:
    """Finished evaluations in the database (0 if it cannot be read)."""
    try:
        return store.count("ok") + store.count("failed")
    except sqlite3.Error:
        return 0


def _command_line() -> str:
    """The command as typed, to resume it."""
    return " ".join(shlex.quote(a) for a in ["gaitopt", *sys.argv[1:]])


def _table(metrics: dict, judged_rows) -> str:
    """The printed result: the nominal walk's metrics beside the paper's, then how it is judged
    (verify.result_rows, the report's words)."""
    rows = [("X_f lateral", "lateral_mm", "mm"), ("Z_f forward", "forward_mm", "mm"), ("R_f yaw", "yaw_deg", "deg"),
            ("Y_f CoM height", "com_height_mm", "mm")]
    lines = [f"{'':16} {'gaitopt':>10} {'paper':>10}", f"{'-' * 16} {'-' * 10} {'-' * 10}"]
    for label, key, unit in rows:
        paper = PAPER.get(key)
        ours = metrics.get(key, math.nan)
        lines.append(f"{label:16} {ours:10.3f} {('%.3f' % paper) if paper is not None else '-':>10}  {unit}")
    lines.append(f"{'foot slip':16} {metrics.get('slip_mm', math.nan):10.1f} {'-':>10}  mm")
    lines.append(f"{'steps':16} {metrics.get('steps', 0):10d} {'-':>10}")
    lines.append(f"{'a foot in air':16} {metrics.get('air_fraction', math.nan) * 100:10.0f} {'-':>10}  % of 0.3-3.3 s")
    lines.append(f"{'swing clearance':16} {metrics.get('clearance_mm', math.nan):10.1f} {'-':>10}  mm")
    width = max(len(what) for what, _, _ in judged_rows)
    lines += ["", f"{'how it is judged':{width}}  {'gaitopt':<34} paper"]
    lines += [f"{what:{width}}  {ours:<34} {paper}" for what, ours, paper in judged_rows]
    return "\n".join(lines)


def breaks_table(breaks: dict) -> list[str]:
    """The lines of verify's "what breaks" table: per failing constraint, the walks it fails and those it alone fails."""
    n = breaks["walks"]
    rows = breaks_rows(breaks)
    if not rows:
        return [f"what breaks: nothing, in {n} walks"]
    width = max(len(label) for _, label, _, _ in rows)
    lines = [f"what breaks, of {n} walks:"]
    lines += [f"  {label:{width}}  fails in {failed:3d}, the only cause in {only:3d}" for _, label, failed, only in rows]
    return lines


def cmd_optimize(args) -> int:
    """`gaitopt optimize`: run (or resume) an optimization into DIR."""
    from ..config import load_config
    from ..executors import make_executor, parse_workers
    from ..optimizers.minimize import minimize
    from ..params_io import save_params
    from ..storage.rundb import RunDatabase

    overrides = {
        "method": args.method,
        "budget": parse_number("budget", args.budget),
        "seed": parse_number("seed", args.seed),
        "foot": args.foot,
        "workers": args.workers,
        "scheduler": args.scheduler,
        "prior": False if args.no_prior else None,
        "max_slip_mm": parse_number("max-slip", args.max_slip, float),
        "objective": args.objective,
        "robust.stages": _stages(args.stages),
        "gait.family": args.space,
        "gait.clearance": args.clearance,
        "gait.free_cycle": args.free_cycle,
        "gait.stabilizer": args.stabilizer,
        "gait.codesign": args.codesign,
        "robot.foot_start": args.foot_start,
    }
    overrides.update(servo_overrides(args.servo))
    config = load_config(args.config, overrides)
    if args.prior_from is not None:
        config = with_prior_from(config, args.prior_from)
    workers = None if config.workers == "auto" else config.workers
    parse_workers(workers)  # validate before anything is written
    if config.scheduler:
        from ..executors.dask import parse_scheduler

        parse_scheduler(config.scheduler)
    out = Path(args.out)
    check_out_dir(out)
    problem = config.problem("search")  # candidates are walked at the search setting
    judged = config.problem("verify")    # every reported gait at the verify setting
    store = RunDatabase.in_directory(out)
    try:
        resumed = _resume_or_start(store, config, args.force)
        done_before = total_walks(row.metrics for row in store.rows() if row.status != "running")
        executor = make_executor(workers, config.scheduler or None)
        bar = _progress_bar(config.budget, done_before, quiet=args.json)
        try:
            result = minimize(problem, method=config.method, budget=config.budget, seed=config.seed,
                              executor=executor, store=store, callback=bar.update, options=config.method_options(),
                              prior=config.prior)
        except KeyboardInterrupt:
            bar.close()
            print(f"\ninterrupted: {_stored(store)} evaluations are stored in {out / 'run.db'}; "
                  f"resume with: {_command_line()}", file=sys.stderr)
            return 130
        except (sqlite3.OperationalError, OSError) as exc:
            bar.close()
            print(f"\ngaitopt: error: cannot write the run ({exc}); {_stored(store)} evaluations are stored in "
                  f"{out / 'run.db'}; free space and resume with: {_command_line()}", file=sys.stderr)
            return 1
        finally:
            executor.shutdown(wait=False, cancel_futures=True)
        bar.close()
        chosen = _choose(config, judged, store, quiet=args.json, show=shows_progress(args))
        x, feasible, objective, nominal = chosen["x"], chosen["feasible"], chosen["objective"], chosen["nominal"]
        holdout = chosen["score"] if chosen["holdout"] is not None else None
        judged_rows = result_rows(judged, nominal, holdout=holdout)
        save_params(out / "best.json", x, space=config.gait, foot=config.foot, method=config.method, seed=config.seed,
                    objective=objective, feasible=feasible, metrics=nominal,
                    settings={"search": problem.describe(), "verify": judged.describe()})
        # "feasible" and "objective": the result's own criterion, the chance constraint and robust score on the
        # hold-out walks for a robust run, the nominal walk's for the paper's objective; "judged": every
        # constraint set by its name (verify.result_rows), as printed and in the report.
        summary = {
            "method": config.method, "n_walks": result.n_walks, "n_evaluations": result.n_evaluations,
            "feasible": feasible, "objective": objective, "judged": {what: ours for what, ours, _ in judged_rows},
            **{k: nominal.get(k) for k in ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm", "steps",
                                          "air_fraction", "clearance_mm")},
            "wall_s": round(result.wall_s, 2), "resumed": resumed, "objective_kind": config.objective,
            "search_settings": problem.describe(), "settings": judged.describe(),
            "chosen_by": chosen["by"],
        }
        if config.objective == "robust":
            summary["walks_feasible_share"] = chosen["score"].get("walks_feasible_share")
            summary[f"forward_p{config.robust.quantile * 100:g}_mm"] = chosen["score"].get("forward_q_mm")
        store.set_info(summary=summary)  # before the report, which shows the run's wall time from it
        extra = _after_run(args, config, judged, out, x, feasible)
        summary.update(extra)
        store.set_info(summary=summary)
    finally:
        store.close()
    if not args.json:
        print(f"\n{config.method} on the {config.foot} foot: {result.n_walks} walks ({result.n_evaluations} evaluations) "
              f"at the search setting ({problem.settings.describe()}), {result.wall_s:.1f} s")
        print(f"the result, {chosen['by']}, at the verify setting ({judged.settings.describe()}):")
        print(_table(nominal, judged_rows))
        for key, value in extra.items():
            print(f"{key}: {value}")
        print(f"best design: {out / 'best.json'}")
    else:
        print_json(summary)
    return 0


def _choose(config, judged, store, quiet: bool, show: bool = False) -> dict:
    """The run's result at the verify setting (verify.choose_result), its hold-out choice stored in
    the run database so that a finished run reports without walking the candidates again."""
    from ..executors.cores import available_cores
    from ..verify import choose_result

    r = config.robust
    cached = store.info().get("holdout")
    if not quiet and config.objective == "robust" and r.holdout_draws:
        print(f"choosing among the best {r.holdout_top} candidates on {r.holdout_draws} hold-out draws at the "
              "verify setting", file=sys.stderr)
    chosen = choose_result(judged, store.rows(), r.holdout_top, r.holdout_draws, nthread=available_cores(),
                           cached=cached, progress=progress_bar("hold-out choice", "walk", show))
    if chosen["holdout"] is not None and chosen["holdout"] != cached:
        store.set_info(holdout=chosen["holdout"])
    return chosen


def _after_run(args, config, problem, out: Path, x, feasible: bool) -> dict:
    """Verification (at the verify setting, `problem`) and report; a finished run's verify.json and
    report are used as they are when they belong to this result (same design, draws and seed)."""
    import json

    extra: dict = {}
    try:
        from ..verify import verification, write_nominal_walk
    except ImportError:
        verification = None
    show = shows_progress(args)
    if verification is not None and not args.no_verify:  # an infeasible result is verified too: the user sees why
        path = out / "verify.json"
        v = json.loads(path.read_text()) if path.exists() else {}
        same = (v.get("x") == [float(a) for a in x] and v.get("draws") == config.verify.draws
                and v.get("seed") == config.verify.seed and v.get("settings") == problem.describe())
        if not same:
            v, walk = verification(problem, x, draws=config.verify.draws, seed=config.verify.seed,
                                   progress=progress_bar("verify", "walk", show))
            write_json(path, v)
            write_nominal_walk(path, problem, x, walk)  # the walk the report draws
        extra["feasible_rate"] = v["feasible_rate"]
        if "survival_rate" in v:  # a verify.json of an older version has neither
            extra["survival_rate"] = v["survival_rate"]
            rows = breaks_rows(v["breaks"])
            extra["breaks_most"] = f"{rows[0][0]}, in {rows[0][2]} of {v['breaks']['walks']} walks" if rows else "nothing"
        extra["verified_forward_median_mm"] = v["forward_mm"]["median"]
        extra["verified_slip_median_mm"] = v["slip_mm"]["median"]
        extra["contact_model_within_tolerance"] = v["contact_model_within_tolerance"]
        extra["weakest_factor"] = v["weakest_factor"]
        extra["verdict"] = v["verdict"]
    try:
        from ..report.html import PAGE, REPORT_DIR, write_report
    except ImportError:
        write_report = None
    if write_report is not None and not args.no_report:
        facts = out / REPORT_DIR / "report.json"
        done = json.loads(facts.read_text()) if facts.exists() else {}
        fresh = (done.get("x_deg") == [float(a) for a in x] and (out / REPORT_DIR / PAGE).exists()
                 and (out / "verify.json").exists() and facts.stat().st_mtime >= (out / "verify.json").stat().st_mtime)
        if fresh:
            extra["report"] = str(out / REPORT_DIR / PAGE)
        else:
            extra["report"] = str(write_report(out, walks_progress=progress_bar("report", "walk", show),
                                               frames_progress=progress_bar("video", "frame", show)))
    return extra


def progress_text(progress) -> str:
    """The progress bar's note (pure): the best feasible Z_f, or while none is feasible how many of its walks the
    best so far held (a robust problem's chance constraint wants a share of them all)."""
    if math.isfinite(progress.best_forward_mm):
        return f"best feasible Z_f {progress.best_forward_mm:.1f} mm"
    if progress.best_walks and progress.best_walks_feasible_share is not None:
        held = round(progress.best_walks_feasible_share * progress.best_walks)
        return f"no feasible gait yet (the best so far held {held} of its {progress.best_walks} walks)"
    return "no feasible gait yet"


class _progress_bar:
    """tqdm bar: walks done, best feasible forward distance, ETA."""

    def __init__(self, total: int, initial: int, quiet: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=min(initial, total), unit="walk", file=sys.stderr, disable=quiet,
                        dynamic_ncols=True, smoothing=0.1)

    def update(self, progress) -> None:
        self.bar.n = progress.n_walks
        self.bar.set_postfix_str(progress_text(progress))

    def close(self) -> None:
        self.bar.close()


def run_verify_path(args, draws: int, seed: int, factor_draws: int) -> Path:
    """Where `gaitopt verify RUN` writes: RUN/verify.json (the file the report and a resumed `optimize` read) when
    the draws and seed are the run's own ([verify]) and the walk is the run's, else a file beside it named by
    what differs, e.g. RUN/verify.draws20-seed7.json, so that a verification under other draws never replaces
    the run's own."""
    from ..config import RunConfig, stored_config
    from ..storage.rundb import RunDatabase

    d = Path(args.run_dir)
    config = RunConfig()
    if (d / "run.db").exists():
        with RunDatabase.in_directory(d, readonly=True) as db:
            stored = db.info().get("config")
        if stored:
            config = stored_config(stored)
    parts = []
    own_factor_draws = min(VERIFY_FACTOR_DRAWS, config.verify.draws)  # verification walks at most `draws` of them
    if (draws, seed, min(factor_draws, draws)) != (config.verify.draws, config.verify.seed, own_factor_draws):
        parts.append(f"draws{draws}-seed{seed}"
                     + ("" if min(factor_draws, draws) == min(VERIFY_FACTOR_DRAWS, draws) else f"-factor{factor_draws}"))
    for flag in ("config", "servo"):
        if getattr(args, flag, None):
            parts.append(f"{flag}-{Path(getattr(args, flag)).stem}")
    if getattr(args, "foot", None) and args.foot != config.foot:
        parts.append(f"foot-{args.foot}")
    return d / ("verify.json" if not parts else f"verify.{'.'.join(parts)}.json")


def cmd_verify(args) -> int:
    """`gaitopt verify`: dt/2, the other contact model, perturbations one factor at a time and together, pushes."""
    from ..verify import verification, write_nominal_walk

    draws = parse_number("draws", args.draws, int, 0, 10000)
    seed = parse_number("seed", args.seed, int, 0, 2**32 - 1)
    factor_draws = parse_number("factor-draws", args.factor_draws, int, 0, 10000)
    x, problem, source = load_gait(args, allow_default=False)
    report, walk = verification(problem, x, draws=draws, seed=seed, factor_draws=factor_draws,
                                progress=progress_bar("verify", "walk", shows_progress(args)))
    foot = foot_summary(problem, x)
    if foot:
        report["foot_params"] = foot
    path = None
    if args.run_dir:
        path = run_verify_path(args, draws, seed, factor_draws)
    elif args.frames:  # beside the frames, where `gaitopt report --frames` finds it
        path = frames_verify_path(args.frames)
    if path is not None:
        write_json(path, report)
        write_nominal_walk(path, problem, x, walk)  # beside it: the walk the report draws
    if args.json:
        print_json({k: v for k, v in report.items() if k != "perturbed"})
        return 0
    print(f"verification of the {source}: {draws} perturbations (seed {seed})"
          + (f"; written to {path}" if path is not None else ""))
    print(f"  physics: {report['settings']}")
    if foot:
        print(f"  {foot_line(foot)}")
    rows = (("nominal", report["nominal"], ""), ("dt/2", report["dt_half"], report["dt_half_within_tolerance"]),
            ("contact", report["contact_model"], report["contact_model_within_tolerance"]))
    for label, m, ok in rows:
        tail = "" if ok == "" else f"  within tolerance {ok}"
        print(f"  {label:8} Z_f {m['forward_mm']:7.1f} mm  X_f {m['lateral_mm']:6.1f} mm  R_f {m['yaw_deg']:6.2f} deg  "
              f"Y_f {m['com_height_mm']:6.1f} mm  feasible {m['feasible']}{tail}")
    print(f"  (contact = {report['other_contact_model']})")
    print(f"  feasible in {report['feasible_rate'] * 100:.0f} % of {draws} perturbed walks (every constraint) "
          f"-> {report['verdict']}")
    print(f"  survived in {report['survival_rate'] * 100:.0f} % of them (Eq. 11-14 alone: no fall, straight, upright)")
    for line in breaks_table(report["breaks"]):
        print(f"  {line}")
    print("  one factor at a time: " + ", ".join(f"{k} {v * 100:.0f} %" for k, v in report["by_factor"].items())
          + f"; weakest: {report['weakest_factor']}")
    print(f"  largest lateral push survived: {report['push_impulse_survived_ns']:.2f} N*s")
    for key, unit in (("forward_mm", "mm"), ("lateral_mm", "mm"), ("yaw_deg", "deg"), ("com_height_mm", "mm"), ("slip_mm", "mm")):
        spread = report[key]
        if spread["median"] is not None:
            print(f"  {key:14} median {spread['median']:8.1f}  p5 {spread['p5']:8.1f}  p95 {spread['p95']:8.1f} {unit}")
    return 0
