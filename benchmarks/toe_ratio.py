"""Is the paper's big-toe width ratio of 0.28 the best? The walking default's gaits on feet of other ratios.

Issue 21 item 5. The paper (section 2.1) gives the big toe 22 of the foot's 78 mm (a ratio of
0.28) and says that this ratio walked furthest. Here the foot is the paper's foot, with the same
toe length, heel ratio, ankle position and springs, and only the big toe's share of the width
changed (robot.foot_design: the four lesser toes share what is left). Two measurements per ratio
and seed:

- `walked`: the result of the walking default's run of that seed (benchmarks/robust.py's rows.json,
  config `walking`, found on the paper's foot), walked on the foot of that ratio at the verify
  setting. The gait is not adapted to the foot. It gives the nominal Z_f and the feasible rate and
  median Z_f under `--draws` new perturbations.
- `reoptimized` (with `--budget B`, B > 0): a short sao run of B walks with the foot held at that
  ratio. Its prior designs are drawn around that seed's walking gait (`prior_centre`), and its
  result is chosen and verified as `gaitopt optimize` does it (benchmarks/_runs.py), with the
  same `--draws`.

The foot is held by bounds of width 2 x HOLD around each value (the co-design's design vector,
`--codesign foot`, with every foot variable pinned), so each walk is the co-design's per-walk model
fields, tested equal to a model compiled from the same foot. Then medians [min - max] over seeds per
ratio and measurement. Every measurement is cached in OUT/toe-ratio.json, so a stopped run resumes.

    python benchmarks/toe_ratio.py [--rows runs/bench-robust/rows.json] [--ratios R ...] [--draws 20]
        [--budget 0] [--workers 2] [--out runs/toe-ratio] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from _runs import optimize_and_verify, spread, walking_gaits

from gaitopt.config import load_config
from gaitopt.robot.foot_design import FOOT_NAMES, FOOT_NEUTRAL
from gaitopt.verify import verify_design

#: The paper's ratio, 22 / 78 mm (the co-design's neutral value), among the ratios swept by default.
PAPER_RATIO = FOOT_NEUTRAL[FOOT_NAMES.index("big_toe_width_ratio")]
RATIOS = (0.15, 0.22, PAPER_RATIO, 0.35, 0.45)
#: Half-width of the bounds that hold a foot variable at its value (in the variable's unit): the
#: co-design's bounds need low < high, and 1e-4 of a ratio is 0.008 mm of the big toe's width.
HOLD = 1e-4
KEYS = ("forward_mm", "steps", "slip_mm", "electrical_j", "cost_of_transport", "rollover_share",
        "verified_feasible_rate", "verified_forward_median_mm")


def foot_at(ratio: float) -> list[float]:
    """The paper's foot with the big-toe width ratio `ratio`: the five co-design values."""
    values = list(FOOT_NEUTRAL)
    values[FOOT_NAMES.index("big_toe_width_ratio")] = float(ratio)
    return values


def held_foot(ratio: float) -> dict:
    """Config overrides that co-design the foot with every variable held at foot_at(ratio)."""
    overrides = {"gait.codesign": "foot"}
    for name, v in zip(FOOT_NAMES, foot_at(ratio)):
        overrides[f"robot.foot.{name}"] = [v - HOLD, v + HOLD]
    return overrides


def walked(ratio: float, x16, draws: int) -> dict:
    """The gait x16 on the foot of that ratio: its nominal walk and verification, verify setting."""
    problem = load_config(None, held_foot(ratio)).problem("verify")
    x = np.concatenate([np.asarray(x16, dtype=float), foot_at(ratio)])
    m = problem.single_walk().evaluate(x)
    v = verify_design(problem, x, draws=draws, factor_draws=0)
    row = {k: m.get(k) for k in KEYS if k in m}
    row.update(feasible=bool(m["feasible"]), verified_feasible_rate=v["feasible_rate"],
               verified_forward_median_mm=v["forward_mm"]["median"])
    return row


def reoptimized(ratio: float, seed: int, x16, budget: int, draws: int, workers, out: Path) -> dict:
    """A short sao run of `budget` walks on the foot of that ratio, from the gait x16, chosen and verified."""
    overrides = {**held_foot(ratio), "prior_centre": [*map(float, x16), *foot_at(ratio)]}
    row = optimize_and_verify(out / f"ratio{ratio:.5f}-s{seed}-b{budget}", overrides, seed, budget, workers, draws)
    return {k: row.get(k) for k in (*KEYS, "feasible", "search_s", "x")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="runs/bench-robust/rows.json", help="benchmarks/robust.py's cached rows")
    p.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS), help="big-toe width / foot width (default: 0.15 0.22 22/78 0.35 0.45)")
    p.add_argument("--draws", type=int, default=20, help="verification draws per gait and foot")
    p.add_argument("--budget", type=int, default=0, help="walks of each short re-optimization (0: none)")
    p.add_argument("--workers", default=None)
    p.add_argument("--out", default="runs/toe-ratio", help="where each measurement is cached")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    gaits = walking_gaits(args.rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache_path = out / "toe-ratio.json"
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    kinds = ["walked"] + (["reoptimized"] if args.budget > 0 else [])
    table = []
    for seed, x16 in gaits:
        for ratio in args.ratios:
            for kind in kinds:
                key = f"{kind}-r{ratio:.5f}-s{seed}-d{args.draws}" + (f"-b{args.budget}" if kind == "reoptimized" else "")
                if key not in cache or cache[key].get("gait") != x16:
                    measured = (walked(ratio, x16, args.draws) if kind == "walked" else
                                reoptimized(ratio, seed, x16, args.budget, args.draws, args.workers, out))
                    cache[key] = {"seed": seed, "ratio": ratio, "kind": kind, "gait": x16, **measured}
                    cache_path.write_text(json.dumps(cache, default=float))
                    r = cache[key]
                    print(f"seed {seed} ratio {ratio:.3f} {kind}: Z_f {r['forward_mm']:.1f} mm, "
                          f"verified {r['verified_feasible_rate']:.2f}", flush=True)
                table.append(cache[key])
    if args.json:
        print(json.dumps({"draws": args.draws, "budget": args.budget, "rows": table}, default=float))
        return
    print(f"\nthe walking default's results (seeds {[s for s, _ in gaits]}) on feet of other big-toe ratios, "
          f"verify setting, {args.draws} draws each" + (f"; re-optimized for {args.budget} walks" if args.budget else ""))
    print("| ratio | measurement | " + " | ".join(KEYS) + " |")
    print("|" + " --- |" * (len(KEYS) + 2))
    for ratio in args.ratios:
        for kind in kinds:
            mine = [r for r in table if r["ratio"] == ratio and r["kind"] == kind]
            print(f"| {ratio:.3f} | {kind} | " + " | ".join(spread([r.get(k) for r in mine]) for k in KEYS) + " |")


if __name__ == "__main__":
    main()
