"""`RUN_DIR/report/index.html`: one self-contained offline page about a run (or several).

The page embeds everything it shows (figures as PNG data, the video as MP4 data, the replay as
JSON and a script) and refers to nothing outside itself: it has no http(s) address at all. Beside
it, the same figures as PNG and SVG, the video as walk.mp4, and report.json (the table, the design
and the timings, machine-readable).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import sys
import time
from dataclasses import asdict
from importlib.resources import files
from pathlib import Path

import numpy as np

from ..version import __version__
from ..errors import InputError
from ..jsonable import dumps
from ..config import design_bounds, stored_config
from ..problem.problem import COM_DROP_LIMIT_MM
from ..robot.foot_design import describe_foot
from ..simulation import walk_metrics
from ..verify import breaks_rows, read_nominal_walk, result_rows
from . import figures as figs
from .replay import REPLAY_HTML, REPLAY_JS, replay_data, replay_json
from .runs import find_runs
from .video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_VIEW, DEFAULT_WIDTH, check_video_options, write_video

REPORT_DIR = "report"
PAGE = "index.html"
VIDEO = "walk.mp4"
#: The paper's result (section 4) and constraints (Eq. 11-14): key -> (symbol, label, paper value, constraint, unit).
TABLE = [
    ("forward_mm", "Z_f", "forward distance", figs.PAPER_FORWARD_MM, "maximised", "mm"),
    ("lateral_mm", "X_f", "lateral drift", figs.PAPER_LATERAL_MM, "|X_f| <= 20 (Eq. 11)", "mm"),
    ("yaw_deg", "R_f", "heading change", figs.PAPER_YAW_DEG, "|R_f| <= 5 (Eq. 12)", "deg"),
    ("com_height_mm", "Y_f", "final CoM height", None,
     f"Y_f >= Y_min = standing CoM - {COM_DROP_LIMIT_MM:.1f} (Eq. 13)", "mm"),
    ("samples", "N", "samples completed", 240, "N = 240 (Eq. 14)", "of 240"),
]
EXTRA = [
    ("slip_mm", "foot slip while in contact, both feet", "mm", 1),
    ("steps", "steps (landings after a swing)", "", 0),
    ("double_support_fraction", "double-support fraction", "", 3),
    ("peak_torque_nm", "peak leg servo torque (limit 1.373)", "N*m", 3),
    ("cop_margin_mm", "least CoP distance inside the support polygon", "mm", 1),
    # energy and naturalness (simulation.metrics, issue 21)
    ("work_j", "servos' positive mechanical work", "J", 2),
    ("electrical_j", "electrical energy (work plus copper loss)", "J", 2),
    ("cost_of_transport", "cost of transport, electrical / (m g Z_f)", "", 2),
    ("toe_spring_stored_j", "energy the toe springs stored", "J", 4),
    ("toe_spring_returned_j", "energy the toe springs gave back", "J", 4),
    ("rollover_share", "heel-to-toe CoP travel per stance, share of foot length", "", 2),
    ("heel_strike_share", "stances starting on the heel", "", 2),
    ("toe_off_share", "stances ending on the toes", "", 2),
    ("com_vertical_sine_r2", "CoM height against a sinusoid, R^2", "", 2),
]
_FUNCTIONS = ("roll (hip and ankle)", "hip pitch", "knee pitch", "ankle pitch")
#: Caption of each figure.
CAPTIONS = {
    "fig5_convergence": "Fig. 5: convergence. Best feasible objective F and the forward distance of that design "
                        "against the number of walks, one line per run; dashed: the paper's optimum. For robust runs in which "
                        "no candidate met the chance constraint: the best robust score and the largest share of a "
                        "candidate's walks that were feasible, against walks.",
    "fig6_com": "Fig. 6: CoM trajectory of the best gait, forward, lateral and height against time, and top view.",
    "fig7_waveforms": "Fig. 7: gait functions over one cycle, commanded (servo targets) and measured (joint angles), "
                      "both legs.",
    "fig_contact": "Gait phases: when each foot touches the floor, and the floor's normal force on each foot.",
    "fig_robustness": "Distance against robustness: every candidate's nominal Z_f (search setting) against the "
                      "share of the walks it ran (nominal, then its batch's perturbations, up to K) in which the "
                      "constraints hold (robust objective; racing stops a candidate early); and the best gait's "
                      "walks under gaitopt verify's perturbations at the verify setting.",
    "fig_cop": "Centre of pressure (sum of normal force times contact point over the sum of normal forces, from "
               "MuJoCo's contacts), which is the ZMP on flat ground, against the support polygon of the feet on "
               "the floor. The paper's gaits (Eq. 1) are not designed by the ZMP; a walk engine's are planned "
               "on a model of it (LIPM), and this is where the ZMP went in the simulated walk.",
}

#: The page's style sheet (assets/report.css).
_CSS = (files(__package__) / "assets" / "report.css").read_text(encoding="utf-8")


def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _num(value, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    try:
        v = float(value)
    except (TypeError, ValueError):
        return _e(value)
    return f"{v:.{digits}f}" if math.isfinite(v) else "-"


def _data_uri(path: Path, mime: str) -> str:
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _bounds(config: dict, space) -> np.ndarray:
    overrides = {k: v for k, v in (config.get("bounds") or {}).items() if k in space.names}
    if space.codesign == "foot":  # the co-designed foot's bounds: table [robot.foot]
        overrides.update(stored_config(config).robot.foot.overrides())
    return design_bounds(space, overrides)


def _foot_paragraph(space, x: np.ndarray) -> str:
    """A co-designed foot in mm, N*mm/deg and g (empty without co-design)."""
    foot = space.foot_params(x)
    if foot is None:
        return ""
    d = describe_foot(foot)
    return (f"<p class=sub>Co-designed foot (robot.foot_design): {d['length_mm']:.1f} x {d['width_mm']:.0f} mm, "
            f"heel {d['heel_length_mm']:.1f} mm, toes {d['toe_length_mm']:.1f} mm long and "
            + _e("/".join(f"{w:.1f}" for w in d["toe_widths_mm"])) + " mm wide, ankle "
            f"{d['ankle_from_heel_back_mm']:.1f} mm from the heel's back, toe springs "
            f"{d['big_toe_stiffness_nmm_per_deg']:.3g} / {d['lesser_toe_stiffness_nmm_per_deg']:.3g} N*mm/deg, "
            f"heel {d['heel_mass_g']:.1f} g, toes {d['toe_mass_g']:.1f} g.</p>")


def _utc(timestamp) -> str:
    if not isinstance(timestamp, (int, float)):
        return "-"
    return _dt.datetime.fromtimestamp(timestamp, _dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def _results_table(metrics: dict, judged_rows) -> str:
    """The nominal walk's Z_f, X_f, R_f, Y_f and N beside the paper's, how the result is judged (verify.result_rows:
    each constraint set by its own name), then the walk's other metrics."""
    rows = ["<table id=\"results\"><tr><th class=l>quantity</th><th>symbol</th><th>gaitopt (MuJoCo)</th>"
            "<th>paper (Adams)</th><th class=l>constraint</th><th class=l>unit</th></tr>"]
    for key, symbol, label, paper, constraint, unit in TABLE:
        digits = 0 if key == "samples" else 3
        rows.append(f"<tr><td class=l>{_e(label)}</td><td>{symbol}</td><td>{_num(metrics.get(key), digits)}</td>"
                    f"<td>{_num(paper, digits) if paper is not None else '-'}</td><td class=l>{_e(constraint)}</td>"
                    f"<td class=l>{_e(unit)}</td></tr>")
    for what, ours, paper in judged_rows:
        style = "ok" if ours.startswith("holds") else "bad" if ours.startswith("fails") else ""
        value = f'<span class="{style}">{_e(ours)}</span>' if style else _e(ours)
        rows.append(f"<tr class=judged><td class=l colspan=2>{_e(what)}</td><td>{value}</td><td>{_e(paper)}</td>"
                    "<td class=l></td><td class=l></td></tr>")
    for key, label, unit, digits in EXTRA:
        rows.append(f"<tr><td class=l>{_e(label)}</td><td></td><td>{_num(metrics.get(key), digits)}</td><td>-</td>"
                    f"<td class=l></td><td class=l>{_e(unit)}</td></tr>")
    rows.append("</table>")
    return "".join(rows)


def _chosen(run, row) -> tuple[dict | None, str]:
    """(the result's hold-out score, or None, and how the result was chosen) of a run whose result is `row`."""
    chosen = (run.info.get("holdout") or {}).get("chosen") or {}
    by = (run.info.get("summary") or {}).get("chosen_by")
    if chosen.get("seq") == row.seq:
        n = len((run.info.get("holdout") or {}).get("seqs") or [])
        return chosen.get("score"), by or f"the best of the search's top {n} on its hold-out draws"
    return None, by or "the search's best (feasible first, then the least F)"


def _runs_table(runset, root: Path) -> str:
    out = ["<table id=\"runs\"><tr><th class=l>run</th><th class=l>folder</th><th>seed</th><th>budget</th>"
           "<th>evaluations</th><th>failed</th><th>feasible</th><th>best F</th><th>its Z_f, mm</th>"
           "<th>wall time, s</th><th>s per evaluation</th></tr>"]
    for run in runset.runs:
        best = run.best()
        summary = run.info.get("summary", {})
        failed = sum(1 for r in run.rows if r.status == "failed")
        feasible = sum(1 for r in run.rows if r.status == "ok" and r.feasible)
        sims = [r.wall_s for r in run.rows if r.wall_s > 0]
        folder = "." if run.directory == root else run.directory.relative_to(root).as_posix()
        out.append(
            f"<tr><td class=l>{_e(run.label)}</td><td class=l>{_e(folder)}</td><td>{_e(run.config.get('seed', '-'))}</td>"
            f"<td>{_e(run.config.get('budget', '-'))}</td><td>{len(run.rows)}</td><td>{failed}</td><td>{feasible}</td>"
            f"<td>{_num(best.objective if best else None)}</td>"
            f"<td>{_num(best.metrics.get('forward_mm') if best else None, 1)}</td>"
            f"<td>{_num(summary.get('wall_s'), 1)}</td><td>{_num(np.mean(sims) if sims else None, 3)}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _design_heading(space) -> str:
    """The design table's heading: Eq. 10's coefficients in deg, or the walk engine's parameters."""
    return "Design vector (Eq. 10), deg" if space.n_coefficients else "Design vector: the walk engine's parameters"


def _design_table(x: np.ndarray, bounds: np.ndarray, space) -> str:
    """Eq. 1's coefficients (a paper space's first `n_coefficients`) as the paper's table, then every other
    variable (a widened space's extras, or all of the walk engine's) with its bounds and unit."""
    out = []
    n = space.n_coefficients
    if n:
        out.append("<table id=\"design\"><tr><th class=l>gait function (Eq. 1)</th>"
                   + "".join(f"<th>{c}</th>" for c in "abcd") + "</tr>")
        for i, name in enumerate(_FUNCTIONS):
            cells = []
            for j in range(4):
                k = 4 * i + j
                cells.append(f"<td>{x[k]:.3f}<br><small>[{bounds[k, 0]:g}, {bounds[k, 1]:g}]</small></td>")
            out.append(f"<tr><td class=l>{i + 1}: {_e(name)}</td>{''.join(cells)}</tr>")
        out.append("</table>")
    if space.dim > n:  # each variable in its unit (gait.space's extras, zmp.space's parameters)
        out.append(f"<table id=\"{'design-extra' if n else 'design'}\"><tr><th class=l>variable</th><th>value</th>"
                   "<th>bounds</th><th class=l>unit</th></tr>")
        for k in range(n, space.dim):
            out.append(f"<tr><td class=l>{_e(space.names[k])}</td><td>{x[k]:.4f}</td>"
                       f"<td>[{bounds[k, 0]:g}, {bounds[k, 1]:g}]</td><td class=l>{space.units[k]}</td></tr>")
        out.append("</table>")
    return "".join(out)


def _verify_html(path: Path, gait: str | None = None) -> str:
    """The verification's table from a verify.json (empty when there is none, or it is of another gait)."""
    if not path.is_file():
        return ""
    try:
        v = json.loads(path.read_text())
    except (OSError, ValueError):
        return ""
    if gait is not None and v.get("gait") != gait:
        return ""
    rows = [("verification: feasible rate under perturbations (every constraint)", _num(v.get("feasible_rate"), 2)),
            ("survival rate under perturbations (Eq. 11-14: no fall, straight, upright)", _num(v.get("survival_rate"), 2)),
            ("verified under", str(v.get("settings", "-"))),
            ("dt/2 within tolerance", str(v.get("dt_half_within_tolerance", "-"))),
            (f"other contact model ({v.get('other_contact_model', '-')}) within tolerance",
             str(v.get("contact_model_within_tolerance", "-"))),
            ("largest lateral push survived, N*s", _num(v.get("push_impulse_survived_ns"), 2)),
            ("verdict", v.get("verdict", "-"))]
    rows += [(f"one factor at a time: {k}, feasible rate", _num(r, 2)) for k, r in v.get("by_factor", {}).items()]
    rows += [(f"one factor at a time: {k}", f"skipped: {why}") for k, why in (v.get("skipped_factors") or {}).items()]
    return _kv_table(rows, "verify") + _breaks_html(v.get("breaks"))


def _breaks_html(breaks: dict | None) -> str:
    """verify's "what breaks" table: per constraint, the perturbed walks it fails and those it alone fails."""
    if not breaks:
        return ""
    rows = "".join(f"<tr><td class=l>{_e(label)}</td><td>{failed}</td><td>{only}</td></tr>"
                   for _, label, failed, only in breaks_rows(breaks))
    return (f"<table id=\"breaks\"><tr><th class=l>what breaks, of {breaks['walks']} perturbed walks</th>"
            f"<th>fails in</th><th>the only cause in</th></tr>{rows or '<tr><td class=l>nothing</td><td>0</td><td>0</td></tr>'}"
            "</table>")


def _video_html(video_info, hint: str) -> str:
    if video_info is None:
        return f"<p class=sub>No video was rendered (see the note above, or make one with <code>{_e(hint)}</code>).</p>"
    return (f"<video id=\"walk-video\" controls autoplay muted loop playsinline width=\"{video_info.width}\" "
            f"height=\"{video_info.height}\" src=\"{_data_uri(Path(video_info.path), 'video/mp4')}\"></video>"
            f"<p class=sub>{video_info.frames} frames, {video_info.fps:g} fps (real time), "
            f"{video_info.width}x{video_info.height} px, MuJoCo offscreen renderer ({_e(video_info.backend)}); "
            f"file {VIDEO} beside this page.</p>")


def _figures_html(figure_paths: dict) -> str:
    parts = ["<h2>Figures</h2>"]
    for name, paths in figure_paths.items():
        w, h = figs.FIGURE_PX[name]
        parts.append(f"<figure id=\"{name}\"><img alt=\"{_e(CAPTIONS[name])}\" width=\"{w}\" height=\"{h}\" "
                     f"src=\"{_data_uri(paths['png'], 'image/png')}\"><figcaption>{_e(CAPTIONS[name])} "
                     f"Files: {_e(paths['png'].name)}, {_e(paths['svg'].name)}.</figcaption></figure>")
    return "".join(parts)


def _kv_table(pairs, table_id: str) -> str:
    rows = "".join(f"<tr><td class=l>{_e(k)}</td><td class=l>{_e(v)}</td></tr>" for k, v in pairs)
    return f"<table id=\"{table_id}\">{rows}</table>"


def _say(line: str) -> None:
    print(f"gaitopt report: {line}", file=sys.stderr)


def _kept_walk(verify_json: Path, problem, x):
    """(verify's nominal walk of x under `problem`, or None, and one line saying which and why)."""
    rec, path, why = read_nominal_walk(verify_json, problem, x)
    if rec is not None:
        return rec, f"drawing verify's nominal walk from {path} (nothing walked again)"
    return None, f"walking the design again: verify's nominal walk {path} is {why}"


def write_report(run_dir: str | Path, video: bool = True, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT,
                 fps: float = DEFAULT_FPS, view: str = DEFAULT_VIEW, video_duration_s: float | None = None,
                 walks_progress=None, frames_progress=None) -> Path:
    """Write RUN_DIR/report/index.html (and the figures, video and report.json beside it); returns its path.

    Reads the run database(s); the best design's walk at the verify setting is verify's nominal walk,
    kept beside the best run's verify.json (verify.write_nominal_walk), when it is the walk of this
    design, problem and setting. Otherwise the design is walked again (deterministic) at the verify
    setting, and at the search setting to check it against the database. One line on stderr says
    which. The walk is rendered (width x height px, fps frames/s) unless video is False.
    `walks_progress(done, total)` is called as the walks finish (none when nothing is walked),
    `frames_progress(done, total)` as the video's frames are rendered.
    """
    started = time.perf_counter()
    check_video_options(width, height, fps, video_duration_s, view)
    root = Path(run_dir)
    runset = find_runs(root)
    run, row = runset.best()
    if row is None:
        raise InputError(f"run_dir: '{root}' holds no finished evaluation yet")
    config = stored_config(run.config)
    if len(row.x) != config.gait.dim:  # e.g. a database written without its config (read as Eq. 1's)
        raise InputError(f"run_dir: '{run.directory}' holds designs of {len(row.x)} variables, but its design space "
                         f"({config.gait.describe()}) has {config.gait.dim}"
                         + ("" if run.config else "; its database stores no config, so it is read as Eq. 1's"))
    out = root / REPORT_DIR
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"run_dir: cannot create '{out}': {exc.strerror}") from None
    timings: dict = {}
    problem = config.problem()  # the run's own robot (foot, servo model, space) at the verify setting
    warnings = []
    tick = time.perf_counter()
    rec, walk_source = _kept_walk(run.directory / "verify.json", problem, row.x)
    _say(walk_source)
    if rec is not None:
        timings["verify's nominal walk, read back (every step recorded), s"] = time.perf_counter() - tick
    else:
        rec = problem.simulator().walk(row.x)
        if walks_progress is not None:
            walks_progress(1, 2)
        timings["re-simulation at the verify setting (one walk, every step recorded), s"] = time.perf_counter() - tick
        searched = walk_metrics(config.problem("search").simulator().walk(row.x))  # as the database holds it
        if walks_progress is not None:
            walks_progress(2, 2)
        stored_forward = row.metrics.get("forward_mm")
        if stored_forward is not None and abs(searched["forward_mm"] - stored_forward) > 1e-6:
            warnings.append(f"The design walked again at the search setting goes {searched['forward_mm']:.3f} mm, the "
                            f"database says {stored_forward:.3f} mm: the code, the settings or MuJoCo changed since "
                            "the run.")
    replayed = walk_metrics(rec)
    holdout, chosen_by = _chosen(run, row)
    search = {"objective": row.objective, "feasible": row.feasible, "n_walks": row.metrics.get("n_walks"),
              "walks_feasible_share": row.metrics.get("walks_feasible_share")}
    judged_rows = result_rows(problem, replayed, search=search, holdout=holdout)
    if not any(r.feasible for r in run.rows if r.status == "ok"):
        warnings.append("No evaluation of this run met its constraints in the search"
                        + (" (the chance constraint)" if "walks_feasible_share" in row.metrics else "")
                        + f"; the result is still {chosen_by}, and the table says which constraints its walks meet.")

    tick = time.perf_counter()
    figure_paths = figs.write_figures(runset, rec, out)
    timings["figures (5, PNG and SVG), s"] = time.perf_counter() - tick

    video_info = None
    video_path = out / VIDEO
    if video:
        tick = time.perf_counter()
        try:
            video_info = write_video(rec, video_path, width, height, fps, video_duration_s, view,
                                     progress=frames_progress)
        except RuntimeError as exc:  # no OpenGL at all: the rest of the report still stands
            warnings.append(f"No video: {exc}")
            print(f"gaitopt report: warning: {exc}", file=sys.stderr)
        timings["video, whole job (child process), s"] = time.perf_counter() - tick
        if video_info is not None:
            timings["video render per frame, s"] = video_info.render_s_per_frame
            timings["video encoding, s"] = video_info.encode_s
    tick = time.perf_counter()
    replay = replay_data(rec)
    timings["3-D replay data, s"] = time.perf_counter() - tick

    metrics = dict(row.metrics)
    metrics.update(replayed)
    page = _page(root, runset, run, row, rec, metrics, figure_paths, video_info, replay, warnings, timings,
                 walk_source, judged_rows, chosen_by)
    tick = time.perf_counter()
    (out / PAGE).write_text(page, encoding="utf-8")
    timings["whole report, s"] = time.perf_counter() - started
    facts = {
        "run_dir": str(root), "best_run": str(run.directory), "method": run.method, "foot": run.foot,
        "x_deg": [float(v) for v in row.x], "names": list(problem.space.names), "objective": row.objective,
        "feasible": row.feasible, "chosen_by": chosen_by, "judged": {what: ours for what, ours, _ in judged_rows},
        "metrics": {k: v for k, v in metrics.items() if isinstance(v, (int, float, str, bool))},
        "paper": {k: p for k, _, _, p, _, _ in TABLE}, "figures": {k: {f: p.name for f, p in v.items()}
                                                                  for k, v in figure_paths.items()},
        "video": video_info.as_dict() if video_info else None, "timings_s": timings, "warnings": warnings,
        "walk_source": walk_source,
    }
    (out / "report.json").write_text(dumps(facts, indent=2) + "\n")
    return out / PAGE


def _page(root, runset, run, row, rec, metrics, figure_paths, video_info, replay, warnings, timings,
          walk_source: str, judged_rows, chosen_by: str) -> str:
    import mujoco

    cfg = run.config
    title = f"gaitopt report: {root.resolve().name}"
    methods = ", ".join(r.label for r in runset.runs)
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
             f"<title>{_e(title)}</title><style>{_CSS}</style></head><body><main>",
             f"<h1>{_e(title)}</h1>",
             f"<p class=sub>KHR-3HV, {_e(run.foot)} foot; {len(runset.runs)} run(s): {_e(methods)}. "
             f"The result: evaluation #{row.seq} of <b>{_e(run.label)}</b>, {_e(chosen_by)}. "
             f"gaitopt {_e(__version__)}, MuJoCo {_e(mujoco.__version__)}; run started {_e(_utc(run.info.get('created')))}; "
             f"page written {_e(_utc(time.time()))}.</p>"]
    for w in warnings:
        parts.append(f"<div class=warn>{_e(w)}</div>")
    parts.append("<h2>Result beside the paper's</h2><div class=grid><div>")
    parts.append(_results_table(metrics, judged_rows))
    parts.append("<p class=sub>The paper simulated the KHR-3HV in Adams and reports X_f, Z_f, R_f of its optimum "
                 "(section 4); gaitopt's numbers are the result's nominal walk at the verify setting ("
                 f"{_e(walk_source)}). Rows marked search: are the result's own evaluation in the search (search "
                 "setting); hold-out: its walks on draws no candidate was searched on (verify setting).</p></div><div>")
    parts.append(_verify_html(run.directory / "verify.json"))
    parts.append("</div></div>")
    parts.append("<h2>Runs</h2>" + _runs_table(runset, root))

    parts.append("<h2>Video of the walk</h2>" + _video_html(video_info, "gaitopt video RUN_DIR -o walk.mp4"))

    parts.append("<h2>Interactive 3-D replay</h2>" + REPLAY_HTML)
    parts.append(f"<p class=sub>{len(replay['poses'])} frames every {replay['dt']:g} s of the same walk, drawn in "
                 "this page (no network, no plug-in).</p>")

    parts.append(_figures_html(figure_paths))

    space = stored_config(cfg).gait
    x = np.asarray(row.x, dtype=float)
    parts.append(f"<h2>{_design_heading(space)}</h2>")
    parts.append(_design_table(x, _bounds(cfg, space), space))
    if space.n_coefficients:
        sine2 = " + e sin(2wt) (knee and ankle)" if space.clearance else ""
        how = (f"Each gait function is a + b cos(wt) + c sin(wt) + d cos(2wt){sine2}, "
               f"w = 2 pi / {space.cycle_s(x):.3g} s")
    else:
        how = ("The walk engine's parameters: placo plans the walk (footsteps, LIPM pattern, whole-body IK) and "
               "its joint frames are walked")
    parts.append(f"<p class=sub>{how}; gait space {_e(space.describe())}; "
                 "bounds of the search in brackets. x = " + _e(" ".join(f"{v:.4f}" for v in row.x)) + "</p>")
    parts.append(_foot_paragraph(space, x))

    parts.append("<h2>Settings</h2><div class=grid>")
    general = [(k, cfg.get(k)) for k in ("method", "budget", "seed", "foot", "workers", "scheduler", "max_slip_mm",
                                         "robust", "robust_quantile") if k in cfg]
    parts.append("<div><b>run</b>" + _kv_table(general, "settings-run") + "</div>")
    parts.append("<div><b>simulation</b>" + _kv_table(sorted((cfg.get("simulation") or {}).items()), "settings-sim")
                 + "</div>")
    method_opts = cfg.get(run.method)
    if isinstance(method_opts, dict):
        parts.append(f"<div><b>{_e(run.method)} options</b><pre>{_e(json.dumps(method_opts, indent=1))}</pre></div>")
    parts.append("</div>")

    parts.append("<h2>Timings</h2>")
    summary = run.info.get("summary", {})
    sims = [r.wall_s for r in run.rows if r.wall_s > 0]
    timing_rows = [("optimization wall time (best run), s", _num(summary.get("wall_s"), 1)),
                   ("evaluations in the best run", str(len(run.rows))),
                   ("mean time per evaluation, s", _num(np.mean(sims) if sims else None, 3)),
                   ("this walk, MuJoCo rollout, s", _num(rec.wall_s, 3))]
    timing_rows += [(k, _num(v, 3)) for k, v in timings.items()]
    parts.append(_kv_table(timing_rows, "timings"))
    parts.append(f"<script type=\"application/json\" id=\"replay-data\">{replay_json(replay)}</script>")
    parts.append(f"<script>{REPLAY_JS}</script>")
    parts.append("</main></body></html>\n")
    return "".join(parts)


def write_gait_report(problem, x, source: str, out_dir: str | Path, verify_json: str | Path | None = None,
                      video: bool = True, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT,
                      fps: float = DEFAULT_FPS, view: str = DEFAULT_VIEW,
                      video_duration_s: float | None = None, walks_progress=None, frames_progress=None) -> Path:
    """The same page for one gait without a run (`gaitopt report --frames FILE | --params FILE`):
    OUT_DIR/index.html with the walk's table, its verification (`verify_json`, when it is of this
    gait), video, 3-D replay, the walk's figures and the gait itself, titled with `source`; returns its path.
    The walk is verify's nominal walk kept beside `verify_json` when it is of this gait, problem and
    setting, else the gait walked once (one line on stderr says which); progress callbacks as write_report's.
    """
    started = time.perf_counter()
    check_video_options(width, height, fps, video_duration_s, view)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"out: cannot create '{out}': {exc.strerror}") from None
    timings: dict = {}
    tick = time.perf_counter()
    x = np.asarray(x, dtype=float)
    rec, walk_source = (None, "walking the gait: no verify report of it") if verify_json is None else \
        _kept_walk(Path(verify_json), problem, x)
    _say(walk_source)
    if rec is None:
        rec = problem.simulator().walk(x)
        if walks_progress is not None:
            walks_progress(1, 1)
        timings["simulation (one walk, every step recorded), s"] = time.perf_counter() - tick
    else:
        timings["verify's nominal walk, read back (every step recorded), s"] = time.perf_counter() - tick
    scored = problem.single_walk().score(walk_metrics(rec))
    warnings = []
    tick = time.perf_counter()
    figure_paths = figs.write_figures(None, rec, out)
    timings[f"figures ({len(figure_paths)}, PNG and SVG), s"] = time.perf_counter() - tick
    video_info = None
    if video:
        tick = time.perf_counter()
        try:
            video_info = write_video(rec, out / VIDEO, width, height, fps, video_duration_s, view,
                                     progress=frames_progress)
        except RuntimeError as exc:
            warnings.append(f"No video: {exc}")
            print(f"gaitopt report: warning: {exc}", file=sys.stderr)
        timings["video, whole job (child process), s"] = time.perf_counter() - tick
    replay = replay_data(rec)
    import mujoco

    space = problem.space  # a GaitSpace, or joint frames (gait.frames) with no design variables
    title = f"gaitopt report: {source}"
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
             f"<title>{_e(title)}</title><style>{_CSS}</style></head><body><main>",
             f"<h1>{_e(title)}</h1>",
             f"<p class=sub>KHR-3HV, {_e(problem.foot)} foot; {_e(space.describe() if space.dim == 0 else 'a design')} "
             f"walked once at {_e(problem.describe())} ({_e(walk_source)}). "
             f"gaitopt {_e(__version__)}, MuJoCo {_e(mujoco.__version__)}; "
             f"page written {_e(_utc(time.time()))}.</p>"]
    parts += [f"<div class=warn>{_e(w)}</div>" for w in warnings]
    parts.append("<h2>Result beside the paper's</h2><div class=grid><div>")
    parts.append(_results_table(scored, result_rows(problem, scored)))
    parts.append("<p class=sub>The paper simulated the KHR-3HV in Adams and reports X_f, Z_f, R_f of its optimum "
                 "(section 4); the gait's walk at the verify setting, judged by the paper's Eq. 11-14 and by the "
                 "default problem's walking constraints.</p></div><div>")
    if verify_json is not None:
        parts.append(_verify_html(Path(verify_json), gait=space.describe()))
    parts.append("</div></div>")
    parts.append("<h2>Video of the walk</h2>" + _video_html(video_info, "gaitopt video --frames FILE -o walk.mp4"))
    parts.append("<h2>Interactive 3-D replay</h2>" + REPLAY_HTML)
    parts.append(f"<p class=sub>{len(replay['poses'])} frames every {replay['dt']:g} s of the same walk.</p>")
    parts.append(_figures_html(figure_paths))
    if space.dim == 0:  # joint frames (gait.frames)
        parts.append("<h2>Joint frames</h2>" + _kv_table(
            [("source", space.source), ("frames", f"{space.n_frames} every {space.frame_s * 1e3:g} ms"),
             ("walk time of the frames, s", f"{space.start_s:.3f} - {space.end_s:.3f}"),
             ("joints", ", ".join(space.joint_names)), ("gait cycle (CoM-sine metric), s", f"{space.cycle:g}"),
             ("content digest", space.digest),
             ("before and after the frames", "cubic step from and back to the home pose (gait.frames)")],
            "frames"))
    else:
        parts.append(f"<h2>{_design_heading(space)}</h2>" + _design_table(x, problem.bounds, space))
    parts.append("<h2>Settings</h2>" + _kv_table(sorted(asdict(problem.settings).items()), "settings-sim"))
    timings["whole report, s"] = time.perf_counter() - started
    parts.append("<h2>Timings</h2>" + _kv_table([("this walk, MuJoCo rollout, s", _num(rec.wall_s, 3))]
                                                + [(k, _num(v, 3)) for k, v in timings.items()], "timings"))
    parts.append(f"<script type=\"application/json\" id=\"replay-data\">{replay_json(replay)}</script>")
    parts.append(f"<script>{REPLAY_JS}</script></main></body></html>\n")
    (out / PAGE).write_text("".join(parts), encoding="utf-8")
    facts = {"source": source, "gait": space.describe(), "foot": problem.foot, "x_deg": [float(v) for v in x],
             "settings": problem.describe(), "feasible": scored["feasible"], "objective": scored["objective"],
             "metrics": {k: v for k, v in scored.items() if isinstance(v, (int, float, str, bool))},
             "figures": {k: {f: p.name for f, p in v.items()} for k, v in figure_paths.items()},
             "video": video_info.as_dict() if video_info else None, "timings_s": timings, "warnings": warnings,
             "walk_source": walk_source}
    (out / "report.json").write_text(dumps(facts, indent=2) + "\n")
    return out / PAGE
