"""Do the toe springs save energy? The same gaits on toes with no springs, the paper's, four times stiffer, and locked.

Issue 21 item 3 (the paper, section 2.1: the toe joints' torsion springs are there "to reduce
energy consumption"). The gaits are the results of the walking default's runs of
benchmarks/robust.py (OUT/rows.json, config `walking`, one per seed), found with the paper's
springs. Each is walked, at the verify setting and under the default problem's constraints
(walking required), on four feet of the same outline:

- `free`: toe spring stiffness x0 (the toes hinge freely, damping only);
- `paper`: x1, 0.52 N*mm/deg (big toe) and 0.26 N*mm/deg (lesser toes);
- `stiff`: x4;
- `locked`: the flat foot, one rigid plate (the toes cannot bend at all).

The stiffness is set through the foot co-design variable `toe_stiffness_scale` (robot.foot_design),
so the model is the paper's with only the springs changed. Per gait and foot: the nominal walk's
Z_f, electrical energy (servo work plus copper loss, J), cost of transport, the springs' stored and
returned energy, and `gaitopt verify`'s feasible rate and median Z_f under `--draws` new
perturbations. Then medians [min - max] over the gaits per foot, and the change against `paper`
per gait. No re-optimization: a gait tuned for one foot is walked on the others, which is the
question "does this foot's spring save energy for this gait"; a short re-optimization per foot is
the next step (not done here).

    python benchmarks/springs.py [--rows runs/bench-robust/rows.json] [--draws 20] [--out runs/springs] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from _runs import spread, walking_gaits

from gaitopt.config import load_config
from gaitopt.robot.foot_design import FOOT_NAMES, FOOT_NEUTRAL
from gaitopt.verify import verify_design

#: The feet compared: name -> (config overrides, toe spring scale or None for the flat foot).
FEET = {"free": 0.0, "paper": 1.0, "stiff": 4.0, "locked": None}
KEYS = ("forward_mm", "electrical_j", "cost_of_transport", "toe_spring_stored_j", "toe_spring_returned_j",
        "slip_mm", "steps", "verified_feasible_rate", "verified_forward_median_mm")


def problem_and_x(foot: str, x16):
    """The verify-setting problem of the default config on that foot, and the gait's design vector there."""
    scale = FEET[foot]
    if scale is None:
        return load_config(None, {"foot": "flat"}).problem("verify"), np.asarray(x16, dtype=float)
    problem = load_config(None, {"gait.codesign": "foot"}).problem("verify")
    values = list(FOOT_NEUTRAL)
    values[FOOT_NAMES.index("toe_stiffness_scale")] = scale
    return problem, np.concatenate([np.asarray(x16, dtype=float), values])


def measure(foot: str, x16, draws: int) -> dict:
    problem, x = problem_and_x(foot, x16)
    m = problem.single_walk().evaluate(x)
    v = verify_design(problem, x, draws=draws, factor_draws=0)
    row = {k: m.get(k) for k in KEYS if k in m}
    row.update(verified_feasible_rate=v["feasible_rate"], verified_forward_median_mm=v["forward_mm"]["median"],
               feasible=bool(m["feasible"]))
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="runs/bench-robust/rows.json", help="benchmarks/robust.py's cached rows")
    p.add_argument("--draws", type=int, default=20, help="verification draws per gait and foot")
    p.add_argument("--out", default="runs/springs", help="where each measurement is cached")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    gaits = walking_gaits(args.rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache_path = out / f"springs-d{args.draws}.json"
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    for seed, x16 in gaits:
        for foot in FEET:
            key = f"seed{seed}-{foot}"
            if key not in cache or cache[key].get("x") != x16:
                cache[key] = {"seed": seed, "foot": foot, "x": x16, **measure(foot, x16, args.draws)}
                cache_path.write_text(json.dumps(cache, default=float))
                r = cache[key]
                print(f"seed {seed} {foot:6}: Z_f {r['forward_mm']:.1f} mm, {r['electrical_j']:.1f} J, "
                      f"verified {r['verified_feasible_rate']:.2f}", flush=True)
    table = [cache[f"seed{seed}-{foot}"] for seed, _ in gaits for foot in FEET]
    if args.json:
        print(json.dumps({"draws": args.draws, "rows": table}, default=float))
        return
    print(f"\nthe walking default's results (seeds {[s for s, _ in gaits]}), verify setting, {args.draws} draws each")
    print("| foot | " + " | ".join(KEYS) + " |")
    print("|" + " --- |" * (len(KEYS) + 1))
    for foot in FEET:
        mine = [r for r in table if r["foot"] == foot]
        print(f"| {foot} | " + " | ".join(spread([r.get(k) for r in mine]) for k in KEYS) + " |")
    print("\nper gait, against the paper's springs: electrical energy change, verified feasible rate")
    for seed, _ in gaits:
        base = cache[f"seed{seed}-paper"]
        parts = []
        for foot in FEET:
            r = cache[f"seed{seed}-{foot}"]
            change = 100.0 * (r["electrical_j"] / base["electrical_j"] - 1.0) if base["electrical_j"] else float("nan")
            parts.append(f"{foot} {change:+.1f} % ({r['verified_feasible_rate']:.2f})")
        print(f"seed {seed}: " + "; ".join(parts))


if __name__ == "__main__":
    main()
