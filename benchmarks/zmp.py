"""The conventional method beside the paper's: the placo ZMP walk, open loop, against the trig gaits.

Rows (each walked by the same WalkSimulator: toed foot, the default physics, which is the verify
setting, the same metrics):
- `zmp`: the placo ZMP walk at `gaitopt zmp`'s defaults, open loop (its joint frames every 20 ms);
- `default`: DEFAULT_GAIT (problem.defaults), the paper's Eq. 10 form found by a short random search;
- `zmp-fit`: the least-squares Eq. 1 fit of the ZMP walk's joints, walked as a paper gait;
- one row per `--params FILE` (e.g. a run's best.json: the demo's gait, an `--objective paper` gait).

Columns: Z_f, X_f, R_f, Y_f, steps, slip, N and the paper's feasibility of the nominal walk; the same
walk at half the time step and under the other contact model (Z_f and feasibility); the share of
`--draws` perturbed walks (verify's distribution, seed 12345) that stay feasible and their median
Z_f; and the setup effort, the parameters a user must choose. A ZMP walk has no Eq. 10
coefficients, so verify's design-noise factor does not apply to it (every other factor does:
friction, masses, delay, gain, trim, backlash, torque).

    python benchmarks/zmp.py [--draws 20] [--params FILE ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from gaitopt.config import RunConfig
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.params_io import load_params
from gaitopt.problem.problem import GaitProblem
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation import SimSettings, WalkSimulator, walk_metrics
from gaitopt.simulation.perturbations import draw_perturbations
from gaitopt.zmp import fit_walk, plan_walk, require_placo
from gaitopt.zmp.evaluate import walk_zmp
from gaitopt.zmp.plan import ZmpParams

SEED = 12345


def _zmp_walker(walk):
    def walker(sim, perturbation=None):
        return walk_zmp(sim, walk, perturbation)[1]
    return walker


def _design_walker(x):
    def walker(sim, perturbation=None):
        return walk_metrics(sim.walk(x, perturbation))
    return walker


#: The paper's problem, and the default problem's per-walk constraints (walking required), to score each walk.
PAPER, WALKING = GaitProblem(), RunConfig(gait=PAPER_SPACE).problem().single_walk()


def _row(label: str, walker, effort: str, sims: dict, perturbations, zmp: bool) -> dict:
    nominal_sim = sims["nominal"]
    m = walker(nominal_sim)
    row = {"gait": label, "setup_effort": effort, **{k: m[k] for k in (
        "forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "steps", "slip_mm", "samples", "failure",
        "cop_margin_mm", "torque_ratio", "air_fraction", "clearance_mm", "cost_of_transport")},
        "feasible": PAPER.score(m)["feasible"], "walking_feasible": WALKING.score(m)["feasible"]}
    for name in ("dt_half", "contact"):
        other = walker(sims[name])
        row[f"{name}_forward_mm"] = other["forward_mm"]
        row[f"{name}_feasible"] = PAPER.score(other)["feasible"]
        row[f"{name}_walking_feasible"] = WALKING.score(other)["feasible"]
    runs = []
    for p in perturbations:
        if zmp:
            p = replace(p, design_noise_deg=())
        pm = walker(nominal_sim, p)
        runs.append((PAPER.score(pm)["feasible"], WALKING.score(pm)["feasible"], pm["forward_mm"]))
    row["perturbed_feasible_rate"] = float(np.mean([f for f, _, _ in runs])) if runs else float("nan")
    row["perturbed_walking_feasible_rate"] = float(np.mean([w for _, w, _ in runs])) if runs else float("nan")
    row["perturbed_median_forward_mm"] = float(np.median([z for *_, z in runs])) if runs else float("nan")
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20, help="perturbed walks per gait (verify uses 50)")
    parser.add_argument("--params", action="append", default=[], metavar="FILE", help="another gait to compare")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    require_placo()
    start = time.perf_counter()
    settings = SimSettings()
    sims = {"nominal": WalkSimulator("toed", settings), "dt_half": WalkSimulator("toed", settings.halved()),
            "contact": WalkSimulator("toed", settings.other_contact_model())}
    model = sims["nominal"].model
    perturbations = draw_perturbations(args.draws, model.nbody, model.nu, SEED)
    zp = ZmpParams()
    walk = plan_walk(zp)
    fit = fit_walk(walk)
    rows = [
        _row("zmp (placo, open loop)", _zmp_walker(walk),
             "5 walk parameters (step length, cycle, CoM height, foot lift, ZMP margin; 3 more with defaults) "
             "+ a URDF with trunk and sole frames; 0 simulations to plan", sims, perturbations, zmp=True),
        _row("DEFAULT_GAIT (Eq. 1)", _design_walker(DEFAULT_GAIT),
             "16 coefficients, from a short random search over simulated walks", sims, perturbations, zmp=False),
        _row("Eq. 1 fit of the zmp walk", _design_walker(fit.x),
             "none beyond the zmp walk's: 16 coefficients by least squares", sims, perturbations, zmp=False),
    ]
    for path in args.params:
        x, data = load_params(path)
        if len(x) != 16:
            parser.error(f"--params: {path} is not a gait of the paper's 16 coefficients")
        rows.append(_row(str(path), _design_walker(x), "16 coefficients from an optimizer run", sims,
                         perturbations, zmp=False))
    report = {"settings": settings.describe(), "draws": args.draws, "seed": SEED, "zmp_params": zp.as_dict(),
              "zmp_plan": {k: v for k, v in walk.summary().items() if k in (
                  "steps", "planned_forward_mm", "zmp_inside_min_mm", "start_s", "end_s")},
              "fit": fit.as_dict(), "rows": rows, "wall_s": time.perf_counter() - start}
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"physics: {report['settings']}; {args.draws} perturbed walks per gait (seed {SEED}); "
          f"{report['wall_s']:.0f} s")
    print(f"zmp plan: {walk.steps} steps of {zp.step_length_mm:g} mm, planned CoM travel "
          f"{walk.planned_forward_mm:.1f} mm, planned ZMP >= {walk.zmp_inside_mm.min():.1f} mm inside its support; "
          f"Eq. 1 fit RMS residual {' / '.join(f'{v:.1f}' for v in fit.rms_deg)} deg (roll/hip/knee/ankle)")
    print()
    print("feasible: the paper's constraints / the default problem's (walking required: steps, air, clearance, slip)")
    print("| gait | Z_f mm | X_f mm | R_f deg | Y_f mm | steps | air | clearance mm | slip mm | N | feasible "
          "| dt/2 Z_f (feasible) | other contact Z_f (feasible) | perturbed feasible | perturbed median Z_f "
          "| cost of transport | setup effort |")
    print("|---" * 17 + "|")
    yes = {True: "yes", False: "no"}
    for r in rows:
        n = f"{r['samples']}" + ("" if r["samples"] == 240 else f" ({r['failure']})")
        print(f"| {r['gait']} | {r['forward_mm']:.1f} | {r['lateral_mm']:.1f} | {r['yaw_deg']:.2f} | "
              f"{r['com_height_mm']:.1f} | {r['steps']} | {r['air_fraction']:.2f} | {r['clearance_mm']:.1f} | "
              f"{r['slip_mm']:.1f} | {n} | {yes[r['feasible']]} / {yes[r['walking_feasible']]} | "
              f"{r['dt_half_forward_mm']:.1f} ({yes[r['dt_half_feasible']]} / {yes[r['dt_half_walking_feasible']]}) | "
              f"{r['contact_forward_mm']:.1f} ({yes[r['contact_feasible']]} / {yes[r['contact_walking_feasible']]}) | "
              f"{100 * r['perturbed_feasible_rate']:.0f} % / {100 * r['perturbed_walking_feasible_rate']:.0f} % | "
              f"{r['perturbed_median_forward_mm']:.1f} | {r['cost_of_transport']:.1f} | {r['setup_effort']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
