"""The paper's figures (Figs. 5-7) and two more, from a run directory: matplotlib Agg, PNG and SVG.

- Fig. 5 `fig5_convergence`: best feasible objective F and the forward distance Z_f of that design
  against the number of walks, a line per run, the paper's optimum as reference (for robust runs
  with no feasible evaluation: the best robust score and the best feasible share of walks instead);
- Fig. 6 `fig6_com`: CoM of the best gait, forward, lateral and height against time, and top view;
- Fig. 7 `fig7_waveforms`: the gait functions over one cycle, commanded and measured, both legs;
- `fig_contact`: which foot touches the floor when (gait phases) and the floor's normal force;
- `fig_cop`: centre of pressure (the ZMP on flat ground) against the support polygon.

Nothing is re-optimized: Fig. 5 reads the database; the others re-simulate the best stored design
once (`WalkSimulator.walk`, deterministic) into a `Trajectory`, the same record the metrics read. Every figure has a fixed size in pixels, FIGURE_PX.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from ..gait import CYCLE_S, LEG_COMMAND_NAMES
from ..gait.functions import END_S, START_S, STOP_S
from ..problem.problem import PAPER_FORWARD_MM, PAPER_LATERAL_MM, PAPER_YAW_DEG, com_height_min_mm
from ..simulation.metrics import foot_corners_xy, support_margins_mm, walk_metrics

#: Resolution of the saved PNGs, px per inch.
DPI = 100
#: Figure sizes, inches (width, height); times DPI gives FIGURE_PX.
FIGURE_IN = {
    "fig5_convergence": (9.0, 6.5),
    "fig6_com": (10.0, 7.0),
    "fig7_waveforms": (11.0, 8.0),
    "fig_contact": (10.0, 5.0),
    "fig_cop": (12.0, 7.0),
    "fig_robustness": (12.0, 5.0),
}
#: Size of each saved PNG, px (width, height).
FIGURE_PX = {name: (round(w * DPI), round(h * DPI)) for name, (w, h) in FIGURE_IN.items()}
#: Start of the gait cycle drawn in Fig. 7, s (the second cycle: every function is periodic there).
WAVEFORM_CYCLE_START_S = 1.2
#: A CoP closer than this to the support polygon's edge counts as "at the edge", mm.
EDGE_MARGIN_MM = 5.0
#: Shortest stance drawn as a footprint in the CoP figure, s (contact chatter is left out).
FOOTPRINT_MIN_S = 0.1
#: Standard gravity, m/s^2.
GRAVITY = 9.80665

_SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red"}
_RC = {"svg.hashsalt": "gaitopt", "font.size": 9, "axes.titlesize": 10, "axes.grid": True, "grid.alpha": 0.3,
       "legend.fontsize": 8}


def _figure(name: str) -> Figure:
    fig = Figure(figsize=FIGURE_IN[name], dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _shade_phases(ax, duration_s: float) -> None:
    """Grey bands: start-up (0-0.3 s), stop (3.3-3.6 s) and the stability check (3.6 s on)."""
    ax.axvspan(0.0, START_S, color="0.85", alpha=0.5, lw=0)
    ax.axvspan(STOP_S, END_S, color="0.85", alpha=0.5, lw=0)
    ax.axvspan(END_S, max(duration_s, END_S), color="0.93", alpha=0.6, lw=0)


def robust_progress_figure(runset) -> Figure:
    """Fig. 5 of robust runs in which no evaluation met the chance constraint: the best robust score F so far
    (top) and the largest share of a candidate's walks that were feasible so far (bottom) against walks."""
    fig = _figure("fig5_convergence")
    ax_f, ax_s = fig.subplots(2, 1, sharex=True)
    for k, run in enumerate(runset.runs):
        h = run.history()
        colour = f"C{k % 10}"
        finite = np.isfinite(h["any_objective"])
        ax_f.step(h["n_walks"][finite], h["any_objective"][finite], where="post", color=colour, lw=1.6,
                  label=f"{run.label}: {len(run.rows)} evaluations, none met the chance constraint")
        ax_s.step(h["n_walks"], h["feasible_share"], where="post", color=colour, lw=1.6, label=run.label)
    ax_f.axhline(-PAPER_FORWARD_MM, color="k", ls="--", lw=1, label=f"paper: F = -Z_f = {-PAPER_FORWARD_MM:.2f} mm")
    ax_f.set_ylabel("best robust score F = -Z_f p20 + 1000 P_chance")
    ax_f.set_title("Fig. 5  Progress of a robust run with no candidate meeting the chance constraint: best score")
    ax_f.legend(loc="upper right")
    ax_s.axhline(0.8, color="k", ls="--", lw=1, label="chance constraint: 80 % of walks")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_ylabel("best share of a candidate's walks feasible")
    ax_s.set_xlabel("walks")
    ax_s.set_title("Largest share of a candidate's walks (nominal, then its batch's perturbations) that were feasible")
    ax_s.legend(loc="lower right")
    ax_s.set_xlim(left=0)
    return fig


def convergence_figure(runset) -> Figure:
    """Fig. 5: best feasible F (top) and Z_f of that design (bottom) against walks, per run; for robust runs in
    which no evaluation is feasible, their progress towards the chance constraint (`robust_progress_figure`)."""
    histories = [run.history() for run in runset.runs]
    if runset.runs and not any(np.isfinite(h["objective"]).any() for h in histories) \
            and any(np.isfinite(h["feasible_share"]).any() for h in histories):
        return robust_progress_figure(runset)
    fig = _figure("fig5_convergence")
    ax_f, ax_z = fig.subplots(2, 1, sharex=True)
    for k, run in enumerate(runset.runs):
        h = run.history()
        colour = f"C{k % 10}"
        n_feasible = sum(1 for r in run.rows if r.status == "ok" and r.feasible)
        label = f"{run.label}: {len(run.rows)} evaluations, {n_feasible} feasible"
        finite = np.isfinite(h["objective"])
        if finite.any():
            ax_f.step(h["n_walks"][finite], h["objective"][finite], where="post", color=colour, lw=1.6, label=label)
            ax_z.step(h["n_walks"][finite], h["forward_mm"][finite], where="post", color=colour, lw=1.6,
                      label=f"{run.label}: best feasible design")
        else:
            ax_f.plot([], [], color=colour, lw=1.6, label=label + " (no feasible design yet)")
        z_all = np.array([r.metrics.get("forward_mm", np.nan) if r.status == "ok" else np.nan for r in run.rows], float)
        feas = np.array([r.status == "ok" and r.feasible for r in run.rows])
        n = h["n_walks"]
        ax_z.scatter(n[~feas], z_all[~feas], s=6, color=colour, alpha=0.18, lw=0)
        ax_z.scatter(n[feas], z_all[feas], s=10, color=colour, alpha=0.7, lw=0)
    ax_f.axhline(-PAPER_FORWARD_MM, color="k", ls="--", lw=1, label=f"paper: F = -Z_f = {-PAPER_FORWARD_MM:.2f} mm")
    ax_z.axhline(PAPER_FORWARD_MM, color="k", ls="--", lw=1, label=f"paper: Z_f = {PAPER_FORWARD_MM:.2f} mm")
    ax_f.set_ylabel("best feasible objective F = -Z_f + 1000 P")
    ax_f.set_title("Fig. 5  Convergence: best feasible objective against walks")
    ax_f.legend(loc="upper right")
    ax_z.set_ylabel("forward distance Z_f, mm")
    ax_z.set_xlabel("walks")
    ax_z.set_title("Forward distance of the best feasible design (dots: every evaluation, faint = infeasible)")
    rows = [r for run in runset.runs for r in run.rows if r.status == "ok"]
    z_values = [r.metrics.get("forward_mm") for r in rows if r.feasible] or [r.metrics.get("forward_mm") for r in rows]
    z_values = [v for v in z_values if v is not None and math.isfinite(v)]
    if z_values:  # keep the reference and the feasible designs in view; far-off infeasible dots are cut
        lo, hi = min(z_values), max(z_values)
        ax_z.set_ylim(min(lo, 0.0) - 20, max(hi, PAPER_FORWARD_MM) + 20)
    ax_z.legend(loc="lower right")
    ax_z.set_xlim(left=0)
    return fig


def com_figure(rec) -> Figure:
    """Fig. 6: whole-body CoM of the walk: forward, lateral, height against time, and the top view."""
    fig = _figure("fig6_com")
    axes = fig.subplots(2, 2)
    t = rec.time_s
    com = rec.com_m * 1e3
    rel = com - com[0]
    panels = [(axes[0, 0], rel[:, 0], "forward (world x), mm", "Forward Z"),
              (axes[0, 1], rel[:, 1], "lateral (world y, left +), mm", "Lateral X"),
              (axes[1, 0], com[:, 2], "CoM height above floor, mm", "Height Y")]
    for ax, values, ylabel, title in panels:
        _shade_phases(ax, rec.duration_s)
        ax.plot(t, values, color="tab:green", lw=1.4)
        ax.set_xlabel("time, s")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.set_xlim(0, max(rec.duration_s, 1e-3))
    r = walk_metrics(rec)
    y_min = float(com_height_min_mm(r["start_com_height_mm"]))
    axes[1, 0].axhline(y_min, color="k", ls="--", lw=1, label=f"Eq. 13: Y_f >= {y_min:.1f} mm")
    axes[1, 0].legend(loc="lower left")
    top = axes[1, 1]
    top.plot(rel[:, 0], rel[:, 1], color="tab:green", lw=1.4)
    top.plot(rel[0, 0], rel[0, 1], "o", color="k", ms=4, label="start")
    top.plot(rel[-1, 0], rel[-1, 1], "s", color="k", ms=4, label="end")
    top.set_xlabel("forward, mm")
    top.set_ylabel("lateral, mm")
    top.set_title("Top view")
    top.legend(loc="best")
    fig.suptitle(f"Fig. 6  CoM trajectory of the best gait ({rec.foot} foot): Z_f {r['forward_mm']:.1f} mm, "
                 f"X_f {r['lateral_mm']:.1f} mm, R_f {r['yaw_deg']:.2f} deg, Y_f {r['com_height_mm']:.1f} mm\n"
                 "grey bands: start-up 0-0.3 s, stop 3.3-3.6 s, stability check from 3.6 s")
    return fig


def waveform_figure(rec, cycle_start_s: float = WAVEFORM_CYCLE_START_S) -> Figure:
    """Fig. 7: leg joint angles over one gait cycle, commanded (solid) and measured (dashed), both legs, deg."""
    fig = _figure("fig7_waveforms")
    axes = fig.subplots(2, 2).ravel()
    start = rec.index_at(cycle_start_s)
    stop = rec.index_at(cycle_start_s + CYCLE_S)
    sl = slice(start, stop + 1)
    t = rec.time_s[sl] - rec.time_s[start]
    column = {name: k for k, name in enumerate(LEG_COMMAND_NAMES)}
    groups = [("(a) hip and ankle roll", ("hip_roll", "ankle_roll")), ("(b) hip pitch", ("hip_pitch",)),
              ("(c) knee pitch", ("knee_pitch",)), ("(d) ankle pitch", ("ankle_pitch",))]
    roll_colours = {("left", "hip_roll"): "tab:blue", ("left", "ankle_roll"): "tab:cyan",
                    ("right", "hip_roll"): "tab:red", ("right", "ankle_roll"): "tab:orange"}
    for ax, (title, joints) in zip(axes, groups):
        for side in ("left", "right"):
            for joint in joints:
                k = column[f"{side}_{joint}"]
                colour = roll_colours.get((side, joint), _SIDE_COLOURS[side])
                label = f"{side} {joint.replace('_', ' ')}" if len(joints) > 1 else side
                if stop > start:
                    ax.plot(t, rec.leg_commanded_deg[sl, k], color=colour, lw=1.5, label=f"{label} commanded")
                    ax.plot(t, rec.leg_measured_deg[sl, k], color=colour, lw=1.2, ls="--", label=f"{label} measured")
        ax.set_title(title)
        ax.set_xlabel(f"time in the cycle, s (t - {cycle_start_s:g} s)")
        ax.set_ylabel("joint angle, deg")
        ax.set_xlim(0, CYCLE_S)
        ax.legend(loc="best", ncol=2 if len(joints) > 1 else 1)
    note = "" if stop > start else " - the walk ended before this cycle"
    fig.suptitle(f"Fig. 7  Gait functions over one cycle ({cycle_start_s:g}-{cycle_start_s + CYCLE_S:g} s): "
                 f"commanded (solid) and measured (dashed){note}")
    return fig


def _intervals(mask: np.ndarray, t: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """(start s, length s) of each run of True in mask."""
    out = []
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    for a, b in zip(edges[::2], edges[1::2]):
        out.append((float(t[a]), float((b - a) * dt)))
    return out


def contact_figure(rec) -> Figure:
    """Foot contact (gait phase) diagram and the floor's normal force on each foot, N."""
    fig = _figure("fig_contact")
    ax_phase, ax_force = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    t, dt = rec.time_s, rec.dt_s
    for row, side in enumerate(("left", "right")):
        spans = _intervals(rec.contact[:, row], t, dt)
        ax_phase.broken_barh(spans, (1 - row - 0.3, 0.6), color=_SIDE_COLOURS[side], lw=0, zorder=2,
                             label=f"{side} foot on floor")
    both = _intervals(rec.contact.all(axis=1), t, dt)
    ax_phase.broken_barh(both, (-0.5, 2.0), color="0.75", alpha=0.5, lw=0, zorder=0, label="double support")
    ax_phase.set_yticks([1, 0], ["left", "right"])
    ax_phase.set_ylim(-0.6, 1.6)
    ax_phase.grid(False)
    ds = rec.contact.all(axis=1).mean() * 100
    single = (rec.contact.sum(axis=1) == 1).mean() * 100
    air = (~rec.contact.any(axis=1)).mean() * 100
    ax_phase.set_title(f"Gait phases: double support {ds:.0f} %, single support {single:.0f} %, "
                       f"no foot on floor {air:.0f} % of the walk; {walk_metrics(rec)['steps']} steps")
    ax_phase.legend(loc="upper right", ncol=3)
    _shade_phases(ax_force, rec.duration_s)
    for row, side in enumerate(("left", "right")):
        ax_force.plot(t, rec.foot_force_n[:, row], color=_SIDE_COLOURS[side], lw=1.0, label=f"{side} foot")
    ax_force.plot(t, rec.foot_force_n.sum(axis=1), color="k", lw=0.8, alpha=0.6, label="both feet")
    weight = rec.total_mass_kg * GRAVITY
    ax_force.axhline(weight, color="k", ls="--", lw=1, label=f"body weight {weight:.1f} N")
    ax_force.set_ylim(0, max(2.2 * weight, 1.0))
    ax_force.set_ylabel("normal force, N")
    ax_force.set_xlabel("time, s")
    ax_force.set_xlim(0, max(rec.duration_s, 1e-3))
    ax_force.legend(loc="upper right", ncol=4)
    fig.suptitle("Foot contact: gait phase diagram and vertical ground reaction (MuJoCo contact forces)")
    return fig


def _polygon_extent(rec, rows: np.ndarray) -> np.ndarray:
    """Per row: min x, max x, min y, max y of the support polygon, m (NaN with no foot down)."""
    out = np.full((len(rows), 4), np.nan)
    for j, row in enumerate(rows):
        polys = rec.support_polygons(row)
        if polys:
            c = np.vstack(polys)
            out[j] = (c[:, 0].min(), c[:, 0].max(), c[:, 1].min(), c[:, 1].max())
    return out


def cop_figure(rec, every_s: float = 0.005) -> Figure:
    """Centre of pressure (ZMP on flat ground) against the support polygon: top view and x, y, margin in time."""
    fig = _figure("fig_cop")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.15, 1))
    top = fig.add_subplot(grid[:, 0])
    ax_x, ax_y, ax_m = (fig.add_subplot(grid[k, 1]) for k in range(3))
    step = max(1, round(every_s / rec.dt_s))
    rows = np.arange(0, len(rec.time_s), step)
    t = rec.time_s[rows]
    cop = rec.cop_m[rows] * 1e3
    com = rec.com_m[rows] * 1e3
    # Footprints: each foot's outline at the middle of every stance of at least FOOTPRINT_MIN_S.
    back, front, half = rec.foot_outline_m
    for k, side in enumerate(("left", "right")):
        for start, length in _intervals(rec.contact[:, k], rec.time_s, rec.dt_s):
            if length < FOOTPRINT_MIN_S:
                continue
            mid = rec.index_at(start + length / 2)
            corners = foot_corners_xy(rec.sole_xy_m[mid, k], rec.foot_heading_rad[mid, k], back, front, half) * 1e3
            top.add_patch(Polygon(corners, closed=True, facecolor=_SIDE_COLOURS[side], alpha=0.10, lw=0))
            top.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=_SIDE_COLOURS[side], lw=0.9))
    top.plot([], [], color="tab:blue", lw=1, label="left footprint (mid-stance)")
    top.plot([], [], color="tab:red", lw=1, label="right footprint (mid-stance)")
    top.plot(com[:, 0], com[:, 1], color="tab:green", lw=1.2, label="CoM ground projection")
    points = top.scatter(cop[:, 0], cop[:, 1], c=t, s=3, cmap="viridis", label="CoP = ZMP (colour: time)")
    fig.colorbar(points, ax=top, label="time, s", shrink=0.6)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("world x (forward), mm")
    top.set_ylabel("world y (left), mm")
    top.set_title("Top view: CoP and support polygon")
    top.legend(loc="upper left")
    extent = _polygon_extent(rec, rows) * 1e3
    for ax, j, name in ((ax_x, 0, "x (forward)"), (ax_y, 1, "y (lateral)")):
        _shade_phases(ax, rec.duration_s)
        ax.fill_between(t, extent[:, 2 * j], extent[:, 2 * j + 1], color="tab:purple", alpha=0.18, lw=0,
                        label="support polygon")
        ax.plot(t, com[:, j], color="tab:green", lw=1.0, label="CoM")
        ax.plot(t, cop[:, j], color="k", lw=0.8, label="CoP")
        ax.set_ylabel(f"{name}, mm")
        ax.set_xlim(0, max(rec.duration_s, 1e-3))
        ax.legend(loc="upper left", ncol=3)
    margins = support_margins_mm(rec)
    margin = margins[rows]
    _shade_phases(ax_m, rec.duration_s)
    ax_m.plot(t, margin, color="k", lw=0.8)
    ax_m.axhline(EDGE_MARGIN_MM, color="tab:orange", ls="--", lw=1, label=f"{EDGE_MARGIN_MM:g} mm from the edge")
    ax_m.set_ylabel("CoP inside polygon, mm")
    ax_m.set_xlabel("time, s")
    ax_m.set_xlim(0, max(rec.duration_s, 1e-3))
    ax_m.legend(loc="upper right")
    stance = np.isfinite(margins)
    if stance.any():
        at_edge = float((margins[stance] < EDGE_MARGIN_MM).mean() * 100)
        ax_m.set_title(f"CoP inside the polygon: least {np.nanmin(margins):.1f} mm, "
                       f"< {EDGE_MARGIN_MM:g} mm {at_edge:.0f} % of stance", fontsize=9)
    fig.suptitle("Centre of pressure against the support polygon: the ZMP of a gait designed without ZMP")
    return fig


def robustness_figure(runset) -> Figure:
    """Nominal Z_f against the share of feasible walks per candidate, and the best gait's verified walks."""
    import json

    fig = _figure("fig_robustness")
    ax_front, ax_hist = fig.subplots(1, 2, width_ratios=(3, 2))
    verify = None
    for k, run in enumerate(runset.runs):
        rows = [r for r in run.rows if r.status == "ok" and "walks_feasible_share" in r.metrics]
        if rows:
            z = np.array([r.metrics["forward_mm"] for r in rows], dtype=float)
            rate = np.array([r.metrics["walks_feasible_share"] for r in rows], dtype=float)
            ax_front.scatter(z, rate, s=10, alpha=0.5, color=f"C{k % 10}", lw=0, label=f"{run.label}: {len(rows)} candidates")
        path = run.directory / "verify.json"
        if verify is None and path.is_file():
            try:
                verify = json.loads(path.read_text())
            except (OSError, ValueError):
                verify = None
    ax_front.axhline(0.8, color="k", ls="--", lw=1, label="chance constraint: 80 % of walks")
    ax_front.axvline(PAPER_FORWARD_MM, color="0.4", ls=":", lw=1, label=f"paper: Z_f = {PAPER_FORWARD_MM:.0f} mm")
    ax_front.set_xlabel("nominal forward distance Z_f, mm")
    ax_front.set_ylabel("share of the candidate's walks that are feasible")
    ax_front.set_ylim(-0.05, 1.05)
    ax_front.set_title("Distance against robustness (robust objective runs)")
    ax_front.legend(loc="best")
    if verify and verify.get("perturbed"):
        walks = verify["perturbed"]
        for key, colour in (("forward_mm", "tab:green"), ("lateral_mm", "tab:blue")):
            ax_hist.hist([w[key] for w in walks], bins=15, alpha=0.5, color=colour, label=key.replace("_mm", ", mm"))
        ax_hist.hist([w["yaw_deg"] for w in walks], bins=15, alpha=0.5, color="tab:red", label="yaw, deg")
        ax_hist.set_title(f"Best gait under {len(walks)} verify perturbations: {verify['feasible_rate'] * 100:.0f} % "
                          f"feasible ({verify['verdict']})")
        ax_hist.set_xlabel("Z_f, X_f (mm) and R_f (deg) of each perturbed walk")
        ax_hist.legend(loc="best")
    else:
        ax_hist.set_title("no verify.json in the best run")
    return fig


FIGURES = {
    "fig5_convergence": ("runs", convergence_figure),
    "fig6_com": ("trajectory", com_figure),
    "fig7_waveforms": ("trajectory", waveform_figure),
    "fig_contact": ("trajectory", contact_figure),
    "fig_cop": ("trajectory", cop_figure),
    "fig_robustness": ("runs", robustness_figure),
}


def save_figure(fig: Figure, directory: str | Path, name: str) -> dict[str, Path]:
    """Write `name.png` and `name.svg` into directory (no creation date or software URL in them)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = {"png": directory / f"{name}.png", "svg": directory / f"{name}.svg"}
    with rc_context({"svg.hashsalt": "gaitopt"}):
        fig.savefig(paths["png"], dpi=DPI, metadata={"Software": None})
        fig.savefig(paths["svg"], metadata={"Creator": None, "Date": None})
    return paths


def write_figures(runset, rec, directory: str | Path) -> dict[str, dict[str, Path]]:
    """Draw every figure of FIGURES and save it as PNG and SVG; returns {name: {png, svg}}.
    Without a runset (a gait's report, not a run's) only the figures of the walk."""
    out = {}
    with rc_context(_RC):
        for name, (source, draw) in FIGURES.items():
            if source == "runs" and runset is None:
                continue
            fig = draw(runset if source == "runs" else rec)
            out[name] = save_figure(fig, directory, name)
    return out
