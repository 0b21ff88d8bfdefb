"""The README's picture: a frame of the default's seed-0 gait beside where each searched space's results hold.

Left: the design that `benchmarks/robust.py --configs zmp-share --seeds 0` found (the default
configuration, so `make demo`'s gait on that host), walked once on the toed robot at the verify setting and rendered
with the video's renderer (`gaitopt.report._render.render_frames`, the camera the video uses).
Right: every run of `benchmarks/results/bench-spaces-rows.json` (BENCHMARKS.md, "Which design space
holds"), its verified median Z_f against the share of 50 new draws on which it holds with walking
required, one marker per config, and issue 37's targets (95 %, 200 mm) dashed. Rendering needs an
OpenGL context:

    MUJOCO_GL=egl .venv/bin/python benchmarks/readme_figure.py [-o docs/gaitopt.png] [--time 1.5]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gaitopt.config import RunConfig  # noqa: E402
from gaitopt.report._render import DEFAULT_VIEW, VIEWS, Motion, render_frames  # noqa: E402
from gaitopt.robot.model import robot_params, scene_xml  # noqa: E402
from gaitopt.simulation.metrics import walk_metrics  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ROWS = ROOT / "benchmarks" / "results" / "bench-spaces-rows.json"
#: How each config of the comparison is drawn: label, marker, colour.
STYLE = {
    "zmp-share": ("walk engine, searched (the default)", "o", "tab:blue"),
    "zmp": ("walk engine, searched (the default before 2026-12-25)", "v", "tab:orange"),
    "zmp-gyro": ("walk engine with the gyro, searched", "D", "tab:purple"),
    "zmp-chance95": ("walk engine, chance 0.95", "s", "tab:cyan"),
    "zmp-default": ("placo's default walk, unsearched", "*", "tab:green"),
    "walking": ("Eq. 1's 16 coefficients, searched", "^", "tab:red"),
}
#: The budget of the runs drawn (the demo's); the budget curve's other runs are BENCHMARKS.md's.
BUDGET = 600
#: The default configuration's config in the rows (its seed 0 is the frame on the left).
DEFAULT_CONFIG = "zmp-share"
#: Issue 37's targets for the default: held on 95 % of new draws, a median perturbed Z_f of 200 mm.
TARGET_RATE, TARGET_MM = 0.95, 200.0


def walk_frame(x, t_s: float, width: int, height: int, view: str):
    """One rendered frame (height, width, 3) of design x of the default space at time t_s, and its metrics."""
    traj = RunConfig().problem("verify").simulator().walk(x)
    motion = Motion.of(traj)
    if not 0 < t_s < motion.duration_s:
        raise SystemExit(f"--time {t_s}: the frame must lie inside the walk (0-{motion.duration_s:.1f} s)")
    # render_frames draws t = k / fps for k = 0 .. floor(duration * fps) - 1: at fps = n / t_s frame n is
    # at t_s, and the n + 1 frames must fit in the walk.
    n = math.ceil(t_s / (motion.duration_s - t_s))
    frames = list(render_frames(motion, scene_xml(robot_params("toed")), width, height, fps=n / t_s,
                                duration_s=min((n + 1) * t_s / n, motion.duration_s), view=view))
    return frames[n], walk_metrics(traj)


def holds_axes(ax, rows: dict) -> None:
    """Each run's verified median Z_f against its verified feasible rate, by config, with the targets."""
    for config, (label, marker, colour) in STYLE.items():
        runs = [r for key, r in rows.items() if r["config"] == config and f"-b{BUDGET}-" in key]
        if runs:
            ax.scatter([r["verified_forward_median_mm"] for r in runs], [100 * r["verified_feasible_rate"] for r in runs],
                       marker=marker, s=70 if marker != "*" else 160, color=colour, label=f"{label} ({len(runs)})")
    ax.axhline(100 * TARGET_RATE, ls="--", color="0.5", lw=1)
    ax.axvline(TARGET_MM, ls="--", color="0.5", lw=1)
    ax.set_xlabel("median Z_f under 50 new perturbations, mm")
    ax.set_ylabel("held with walking required, % of the 50")
    ax.set_ylim(0, 100)
    drawn = [r["verified_forward_median_mm"] for key, r in rows.items() if f"-b{BUDGET}-" in key
             and r["config"] in STYLE]
    ax.set_xlim(0, max(260.0, 1.08 * max(drawn, default=0.0)))  # every run on the page
    ax.legend(fontsize=8, loc="lower right")  # the runs sit above 50 % or left of 120 mm
    ax.grid(alpha=0.3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default=str(ROOT / "docs" / "gaitopt.png"), help="PNG to write")
    parser.add_argument("--rows", default=str(ROWS), help="robust.py's rows (the comparison of the spaces)")
    parser.add_argument("--time", type=float, default=1.5, help="walk time of the frame, s")
    parser.add_argument("--view", default=DEFAULT_VIEW, choices=tuple(VIEWS), help="the video's camera preset")
    parser.add_argument("--dpi", type=int, default=110)
    args = parser.parse_args()
    if not os.environ.get("MUJOCO_GL"):
        parser.error("set MUJOCO_GL (egl, or osmesa) before running: the frame is rendered offscreen")
    rows = json.loads(Path(args.rows).read_text())
    seed0 = rows[f"{DEFAULT_CONFIG}-b{BUDGET}-s0-d50"]
    frame, metrics = walk_frame(seed0["x"], args.time, 480, 480, args.view)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.0, 4.6), dpi=args.dpi, gridspec_kw={"width_ratios": [1.0, 1.3]})
    left.imshow(frame)
    left.set_axis_off()
    left.set_title(f"the default's seed-0 gait at t = {args.time:.1f} s (Z_f {metrics['forward_mm']:.1f} mm in 4.8 s)",
                   fontsize=10)
    holds_axes(right, rows)
    right.set_title("sao, 600 walks a run, toed foot (BENCHMARKS.md); dashed: the targets", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=args.dpi)
    print(f"{args.out}: {Path(args.out).stat().st_size / 1024:.0f} KB; frame at {args.time} s,"
          f" Z_f {metrics['forward_mm']:.1f} mm")


if __name__ == "__main__":
    main()
