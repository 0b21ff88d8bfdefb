"""The README's picture: a frame of the default gait's walk beside the robustness front.

Walks `DEFAULT_GAIT` once on the toed robot at the verify setting, renders one frame of it with
the video's renderer (`gaitopt.report._render.render_frames`, the camera the video uses), and puts
it beside `docs/fronts-walking.png` (the robust default's fronts, BENCHMARKS.md) in one matplotlib
figure, written as PNG. Rendering needs an OpenGL context:

    MUJOCO_GL=egl .venv/bin/python benchmarks/readme_figure.py [-o docs/gaitopt.png] [--time 1.5]
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

from gaitopt.problem.defaults import DEFAULT_GAIT  # noqa: E402
from gaitopt.report._render import DEFAULT_VIEW, VIEWS, Motion, render_frames  # noqa: E402
from gaitopt.robot.model import robot_params, scene_xml  # noqa: E402
from gaitopt.simulation.metrics import walk_metrics  # noqa: E402
from gaitopt.simulation.rollout import WalkSimulator  # noqa: E402

DOCS = Path(__file__).resolve().parent.parent / "docs"


def walk_frame(t_s: float, width: int, height: int, view: str):
    """One rendered frame (height, width, 3) of the default gait's walk at time t_s, and its metrics."""
    traj = WalkSimulator("toed").walk(DEFAULT_GAIT)
    motion = Motion.of(traj)
    if not 0 < t_s < motion.duration_s:
        raise SystemExit(f"--time {t_s}: the frame must lie inside the walk (0-{motion.duration_s:.1f} s)")
    # render_frames draws t = k / fps for k = 0 .. floor(duration * fps) - 1: at fps = n / t_s frame n is
    # at t_s, and the n + 1 frames must fit in the walk.
    n = math.ceil(t_s / (motion.duration_s - t_s))
    frames = list(render_frames(motion, scene_xml(robot_params("toed")), width, height, fps=n / t_s,
                                duration_s=min((n + 1) * t_s / n, motion.duration_s), view=view))
    return frames[n], walk_metrics(traj)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default=str(DOCS / "gaitopt.png"), help="PNG to write")
    parser.add_argument("--front", default=str(DOCS / "fronts-walking.png"), help="the fronts figure to put beside it")
    parser.add_argument("--time", type=float, default=1.5, help="walk time of the frame, s")
    parser.add_argument("--view", default=DEFAULT_VIEW, choices=tuple(VIEWS), help="the video's camera preset")
    parser.add_argument("--dpi", type=int, default=110)
    args = parser.parse_args()
    if not os.environ.get("MUJOCO_GL"):
        parser.error("set MUJOCO_GL (egl, or osmesa) before running: the frame is rendered offscreen")

    frame, metrics = walk_frame(args.time, 480, 480, args.view)
    front = mpimg.imread(args.front)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.6), dpi=args.dpi,
                                      gridspec_kw={"width_ratios": [1.0, front.shape[1] / front.shape[0]]})
    left.imshow(frame)
    left.set_title(f"the default gait at t = {args.time:.1f} s (Z_f {metrics['forward_mm']:.1f} mm in 4.8 s)",
                   fontsize=10)
    right.imshow(front)
    right.set_title("the robust default, sao, 600 walks, seeds 0-4 (2026-12-16, BENCHMARKS.md)", fontsize=10)
    for ax in (left, right):
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(args.out, dpi=args.dpi)
    print(f"{args.out}: {Path(args.out).stat().st_size / 1024:.0f} KB; frame at {args.time} s,"
          f" Z_f {metrics['forward_mm']:.1f} mm")


if __name__ == "__main__":
    main()
