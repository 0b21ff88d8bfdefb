"""One foot variable swept, the rest of the paper's foot kept: the walking default's gaits on each foot.

Issue 21 items 5 and 3. The paper (section 2.1) gives the big toe 22 of the foot's 78 mm (a ratio
of 0.28) and says that this ratio walked furthest; it gives the toes torsion springs "to reduce
energy consumption". Here the foot is the paper's foot with one co-design variable
(robot.foot_design) set to each of `--values`: by default the big-toe width ratio (the four lesser
toes share what the big toe leaves), or `--variable toe_stiffness_scale --values 0 1 4` for the
springs. Two measurements per value and seed:

- `walked`: the result of the walking default's run of that seed (benchmarks/robust.py's rows.json,
  config `walking`, found on the paper's foot), walked on that foot at the verify setting. The gait
  is not adapted to the foot. It gives the nominal Z_f, energy and roll-over, and the feasible rate
  and median Z_f under `--draws` new perturbations.
- `reoptimized` (with `--budget B`, B > 0): a short sao run of B walks with the foot held at that
  value. Its prior designs are drawn around that seed's walking gait (`prior_centre`), and its
  result is chosen and verified as `gaitopt optimize` does it (benchmarks/_runs.py), with the same
  `--draws`.

The foot is held by bounds of width 2 x HOLD around each value (the co-design's design vector,
`--codesign foot`, with every foot variable pinned), so each walk is the co-design's per-walk model
fields, tested equal to a model compiled from the same foot; at the paper's value the walk is the
plain toed foot's, bit for bit. Then medians [min - max] over seeds per value and measurement.
`--verify-seed S` verifies the `walked` gaits on another stream of draws than the runs' own: a foot
picked on one stream's results is tested on new draws.
Every measurement is cached in OUT/foot-sweep.json, so a stopped run resumes.

    python benchmarks/foot_sweep.py [--rows runs/bench-robust/rows.json] [--variable big_toe_width_ratio]
        [--values V ...] [--draws 20] [--verify-seed 12345] [--budget 0] [--workers 2] [--out runs/foot-sweep]
        [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from _runs import optimize_and_verify, spread, walking_gaits

from gaitopt.config import VerifyOptions, load_config
from gaitopt.robot.foot_design import FOOT_NEUTRAL, FOOT_RANGES, FOOT_VARIABLE_NAMES
from gaitopt.verify import verify_design

#: The values swept by default, per variable; each list holds the paper's value (the co-design's
#: neutral one: a big-toe ratio of 22 / 78, springs x1), so the sweep walks the paper's foot too.
NEUTRAL = dict(zip(FOOT_VARIABLE_NAMES, FOOT_NEUTRAL))
VALUES = {
    "big_toe_width_ratio": (0.15, 0.22, NEUTRAL["big_toe_width_ratio"], 0.35, 0.45),
    "toe_stiffness_scale": (0.0, 1.0, 4.0),
    "toe_length_m": (0.020, NEUTRAL["toe_length_m"], 0.040),
    "heel_ratio": (0.72, NEUTRAL["heel_ratio"], 0.82),
    "ankle_position_ratio": (0.25, NEUTRAL["ankle_position_ratio"], 0.45),
}
#: Half-width of the bounds that hold a foot variable at its value (in the variable's unit): the
#: co-design's bounds need low < high, and 1e-4 of a ratio is 0.008 mm of the big toe's width.
HOLD = 1e-4
#: The verification draws' stream: `gaitopt verify`'s default, which the runs' own verification uses.
VERIFY_SEED = VerifyOptions.seed
KEYS = ("forward_mm", "steps", "slip_mm", "electrical_j", "cost_of_transport", "rollover_share",
        "verified_feasible_rate", "verified_forward_median_mm")


def foot_at(variable: str, value: float) -> list[float]:
    """The paper's foot with `variable` at `value`: the five co-design values."""
    return [float(value) if name == variable else v for name, v in zip(FOOT_VARIABLE_NAMES, FOOT_NEUTRAL)]


def held_foot(foot: list[float]) -> dict:
    """Config overrides that co-design the foot with every variable held at its value in `foot`. A
    bound may not pass FOOT_RANGES: at 0 (free toes) the springs' bound is [0, 2 HOLD]."""
    overrides = {"gait.codesign": "foot"}
    for name, v in zip(FOOT_VARIABLE_NAMES, foot):
        lo = min(max(v - HOLD, FOOT_RANGES[name][0]), FOOT_RANGES[name][1] - 2 * HOLD)
        overrides[f"robot.foot.{name}"] = [lo, lo + 2 * HOLD]
    return overrides


def walked(overrides: dict, x, draws: int, keys=KEYS, verify_seed: int = VERIFY_SEED) -> dict:
    """The design vector x under the config `overrides` (a foot among them): its nominal walk and its
    verification, verify setting, `draws` draws of the stream `verify_seed`."""
    problem = load_config(None, overrides).problem("verify")
    x = np.asarray(x, dtype=float)
    m = problem.single_walk().evaluate(x)
    v = verify_design(problem, x, draws=draws, seed=verify_seed, factor_draws=0)
    row = {k: m.get(k) for k in keys if k in m}
    row.update(feasible=bool(m["feasible"]), verified_feasible_rate=v["feasible_rate"],
               verified_forward_median_mm=v["forward_mm"]["median"])
    return row


def reoptimized(overrides: dict, x, seed: int, budget: int, draws: int, workers, directory: Path, keys=KEYS) -> dict:
    """A short sao run of `budget` walks under `overrides`, its prior designs drawn around the design
    vector x, chosen and verified as `gaitopt optimize` does it."""
    row = optimize_and_verify(directory, {**overrides, "prior_centre": [*map(float, x)]}, seed, budget, workers, draws)
    return {k: row.get(k) for k in (*keys, "feasible", "search_s", "x")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="runs/bench-robust/rows.json", help="benchmarks/robust.py's cached rows")
    p.add_argument("--variable", choices=FOOT_VARIABLE_NAMES, default="big_toe_width_ratio",
                   help="the foot variable swept (docs/codesign.md), the others at the paper's values")
    p.add_argument("--values", type=float, nargs="+", default=None,
                   help="its values, in its unit (default: VALUES, the paper's among them)")
    p.add_argument("--draws", type=int, default=20, help="verification draws per gait and foot")
    p.add_argument("--verify-seed", type=int, default=VERIFY_SEED,
                   help=f"the stream of the `walked` verification draws; another than the runs' own ({VERIFY_SEED}) tests "
                        "a foot chosen on those draws on new ones")
    p.add_argument("--budget", type=int, default=0, help="walks of each short re-optimization (0: none)")
    p.add_argument("--workers", default=None)
    p.add_argument("--out", default="runs/foot-sweep", help="where each measurement is cached")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    gaits = walking_gaits(args.rows)
    values = args.values or list(VALUES[args.variable])
    lo, hi = FOOT_RANGES[args.variable]
    bad = [v for v in values if not lo <= v <= hi]
    if bad:
        p.error(f"values: {bad} outside the allowed range of {args.variable}, {lo}..{hi}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache_path = out / "foot-sweep.json"
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    kinds = ["walked"] + (["reoptimized"] if args.budget > 0 else [])
    if not 0 <= args.verify_seed < 2**32:
        p.error(f"verify-seed: {args.verify_seed} outside the allowed range 0..{2**32 - 1}")
    if args.verify_seed != VERIFY_SEED and args.budget > 0:
        p.error("verify-seed: applies to the `walked` measurement only; leave --budget at 0 with it")
    stream = f"-v{args.verify_seed}" if args.verify_seed != VERIFY_SEED else ""
    table = []
    for seed, x16 in gaits:
        for value in values:
            foot = foot_at(args.variable, value)
            for kind in kinds:
                name = f"{args.variable}{value:.5g}-s{seed}"
                key = f"{kind}-{name}-d{args.draws}{stream}" + (f"-b{args.budget}" if kind == "reoptimized" else "")
                if key not in cache or cache[key].get("gait") != x16:
                    overrides, x = held_foot(foot), [*x16, *foot]
                    measured = (walked(overrides, x, args.draws, verify_seed=args.verify_seed) if kind == "walked" else
                                reoptimized(overrides, x, seed, args.budget, args.draws, args.workers,
                                            out / f"{name}-b{args.budget}"))
                    cache[key] = {"seed": seed, "variable": args.variable, "value": value, "kind": kind, "gait": x16,
                                  "verify_seed": args.verify_seed, **measured}
                    cache_path.write_text(json.dumps(cache, default=float))
                    r = cache[key]
                    print(f"seed {seed} {args.variable} {value:.4g} {kind}: Z_f {r['forward_mm']:.1f} mm, "
                          f"verified {r['verified_feasible_rate']:.2f}", flush=True)
                table.append(cache[key])
    if args.json:
        print(json.dumps({"variable": args.variable, "draws": args.draws, "budget": args.budget, "rows": table},
                         default=float))
        return
    print(f"\nthe walking default's results (seeds {[s for s, _ in gaits]}) on the paper's foot with {args.variable} "
          f"changed, verify setting, {args.draws} draws each (stream {args.verify_seed})"
          + (f"; re-optimized for {args.budget} walks" if args.budget else ""))
    print(f"| {args.variable} | measurement | " + " | ".join(KEYS) + " |")
    print("|" + " --- |" * (len(KEYS) + 2))
    for value in values:
        for kind in kinds:
            mine = [r for r in table if r["value"] == value and r["kind"] == kind]
            print(f"| {value:.4g} | {kind} | " + " | ".join(spread([r.get(k) for r in mine]) for k in KEYS) + " |")


if __name__ == "__main__":
    main()
