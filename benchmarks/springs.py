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
held at its value by narrow bounds as in benchmarks/foot_sweep.py, so the model is the paper's with
only the springs changed. Per gait and foot: the nominal walk's Z_f, electrical energy (servo work
plus copper loss, J), cost of transport, the springs' stored and returned energy, and `gaitopt
verify`'s feasible rate and median Z_f under `--draws` new perturbations. Then medians [min - max]
over the gaits per foot, and the change against `paper` per gait. A gait tuned for one foot walked
on the others asks "does this foot's spring save energy for this gait"; with `--budget B` (B > 0)
each gait is also re-optimized briefly on each foot (a short sao run of B walks, its prior designs
drawn around the gait, chosen and verified as `gaitopt optimize` does it), which removes the bias
towards the foot the gaits were found on.
Every measurement is cached in OUT/springs-d<draws>.json, so a stopped run resumes.

    python benchmarks/springs.py [--rows runs/bench-robust/rows.json] [--draws 20] [--budget 0] [--workers 2]
        [--out runs/springs] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from _runs import spread, walking_gaits
from foot_sweep import foot_at, held_foot, reoptimized, walked

#: The feet compared: name -> the toe springs' stiffness scale, or None for the flat foot.
FEET = {"free": 0.0, "paper": 1.0, "stiff": 4.0, "locked": None}
KEYS = ("forward_mm", "electrical_j", "cost_of_transport", "toe_spring_stored_j", "toe_spring_returned_j",
        "slip_mm", "steps", "verified_feasible_rate", "verified_forward_median_mm")


def on_foot(foot: str, x16) -> tuple[dict, list]:
    """Config overrides of that foot (the paper's toed foot with the springs scaled, held through the
    co-design's bounds, or the flat one) and the gait's design vector there."""
    scale = FEET[foot]
    if scale is None:
        return {"foot": "flat"}, [*x16]
    values = foot_at("toe_stiffness_scale", scale)
    return held_foot(values), [*x16, *values]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="runs/bench-robust/rows.json", help="benchmarks/robust.py's cached rows")
    p.add_argument("--draws", type=int, default=20, help="verification draws per gait and foot")
    p.add_argument("--budget", type=int, default=0, help="walks of each short re-optimization (0: none)")
    p.add_argument("--workers", default=None)
    p.add_argument("--out", default="runs/springs", help="where each measurement is cached")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    gaits = walking_gaits(args.rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache_path = out / f"springs-d{args.draws}.json"
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    kinds = ["walked"] + (["reoptimized"] if args.budget > 0 else [])
    table = []
    for seed, x16 in gaits:
        for foot in FEET:
            for kind in kinds:
                key = f"seed{seed}-{foot}" if kind == "walked" else f"reoptimized-b{args.budget}-seed{seed}-{foot}"
                if key not in cache or cache[key].get("gait") != x16:
                    overrides, x = on_foot(foot, x16)
                    measured = (walked(overrides, x, args.draws, KEYS) if kind == "walked" else
                                reoptimized(overrides, x, seed, args.budget, args.draws, args.workers,
                                            out / f"{foot}-s{seed}-b{args.budget}", KEYS))
                    cache[key] = {"seed": seed, "foot": foot, "kind": kind, **measured, "gait": x16}
                    cache_path.write_text(json.dumps(cache, default=float))
                    r = cache[key]
                    print(f"seed {seed} {foot:6} {kind}: Z_f {r['forward_mm']:.1f} mm, {r['electrical_j']:.1f} J, "
                          f"verified {r['verified_feasible_rate']:.2f}", flush=True)
                table.append(cache[key])
    if args.json:
        print(json.dumps({"draws": args.draws, "rows": table}, default=float))
        return
    print(f"\nthe walking default's results (seeds {[s for s, _ in gaits]}), verify setting, {args.draws} draws each"
          + (f"; re-optimized on each foot for {args.budget} walks" if args.budget else ""))
    print("| foot | measurement | " + " | ".join(KEYS) + " |")
    print("|" + " --- |" * (len(KEYS) + 2))
    for foot in FEET:
        for kind in kinds:
            mine = [r for r in table if r["foot"] == foot and r["kind"] == kind]
            print(f"| {foot} | {kind} | " + " | ".join(spread([r.get(k) for r in mine]) for k in KEYS) + " |")
    print("\nper gait, against the paper's springs: electrical energy change, verified feasible rate")
    for kind in kinds:
        for seed, _ in gaits:
            mine = {r["foot"]: r for r in table if r["seed"] == seed and r["kind"] == kind}
            base = mine["paper"]["electrical_j"]
            parts = [f"{foot} {100.0 * (r['electrical_j'] / base - 1.0) if base else float('nan'):+.1f} % "
                     f"({r['verified_feasible_rate']:.2f})" for foot, r in mine.items()]
            print(f"{kind}, seed {seed}: " + "; ".join(parts))


if __name__ == "__main__":
    main()
