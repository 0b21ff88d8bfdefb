"""What limits the held share: the rows' results on verify's draws with one factor of error taken away.

verify's one-factor check (`by_factor`) walks each factor alone; it says which factor hurts most
alone, not how much the gait would hold if that factor were gone, with the others still acting.
This script asks the second. Each result of `benchmarks/robust.py` (benchmarks/results/
bench-spaces-rows.json) is walked at the verify setting on verify's 50 draws (seed 12345, the
draws the row's share was measured on), with one factor put back to nominal in every draw
(simulation.perturbations.without_factor; `--without`), and with the drawn trims scaled
(`--trim-scales`: 0.5 is trims within +-0.5 deg instead of +-1, the same draws halved: a robot
whose trims were set with more care). Each line gives the share held with walking required, the
share surviving the paper's constraints alone, and what broke, beside the row's own figures with
every factor drawn.

    .venv/bin/python benchmarks/without_factor.py --rows zmp-b600-s0-d50 --without trim friction --trim-scales 0.5

Each row's walks per variant are kept in `--out` (ROW-VARIANT.json), so a stopped call loses one set;
`--save benchmarks/results/without-factor.json` adds those reported to the file, row by row, keeping the
rows of earlier calls (BENCHMARKS.md, "Which design space holds", reads it).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from _runs import verify_draw_walks
from robust import CONFIGS

from gaitopt.config import load_config
from gaitopt.simulation.perturbations import FACTORS, without_factor
from gaitopt.verify import VERIFY_SEED, violated, what_breaks

ROWS = Path(__file__).resolve().parent / "results" / "bench-spaces-rows.json"
DEFAULT_ROWS = [f"zmp-b600-s{seed}-d50" for seed in range(5)]


def variant_draws(draws: list, variant: str) -> list:
    """verify's draws changed as `variant` says: "without-F" (factor F nominal) or "trim-xS" (trims times S)."""
    if variant.startswith("without-"):
        return [without_factor(p, variant.removeprefix("without-")) for p in draws]
    scale = float(variant.removeprefix("trim-x"))
    return [replace(p, trim_deg=tuple(scale * t for t in p.trim_deg)) for p in draws]


def walk_variant(row: dict, variant: str, n_draws: int, threads: int) -> dict:
    """The row's design walked on verify's draws changed by `variant`: shares and what broke, JSON-ready. The
    problem is the row's config's (benchmarks/robust.py's CONFIGS: its space, stabilizer, foot and error)."""
    judged = load_config(None, CONFIGS[row["config"]]).problem("verify").single_walk()
    walks = verify_draw_walks(judged, row["x"], n_draws, threads, change=lambda draws: variant_draws(draws, variant))
    breaks = what_breaks(violated(judged, walks), list(judged.constraint_violations(walks[0])))
    return {"variant": variant, "walks": n_draws, "feasible_rate": breaks["feasible_rate"],
            "survival_rate": breaks["survival_rate"],
            "forward_median_mm": float(np.median([w["forward_mm"] for w in walks])),
            "yaw_abs_median_deg": float(np.median([abs(w["yaw_deg"]) for w in walks])),
            "breaks": {name: k for name, k in breaks["failed"].items() if k}}


def broke(breaks: dict) -> str:
    """What broke, the most first: "yaw 9, slip 4"."""
    return ", ".join(f"{k} {v}" for k, v in sorted(breaks.items(), key=lambda kv: -kv[1]) if v) or "-"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", nargs="+", default=DEFAULT_ROWS, help="keys of bench-spaces-rows.json")
    p.add_argument("--without", nargs="*", default=["trim"], choices=list(FACTORS), help="factors taken away, one at a time")
    p.add_argument("--trim-scales", type=float, nargs="*", default=[0.5], help="scales of the drawn trims")
    p.add_argument("--draws", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/bench-without")
    p.add_argument("--save", metavar="FILE.json", help="write every row's variants here (row -> variant -> figures)")
    args = p.parse_args()
    rows = json.loads(ROWS.read_text())
    unknown = [key for key in args.rows if key not in rows]
    if unknown:
        raise SystemExit(f"--rows: {', '.join(unknown)} not in {ROWS.name} (rows: {', '.join(rows)})")
    for scale in args.trim_scales:
        if not 0.0 <= scale <= 1.0:
            raise SystemExit(f"--trim-scales: {scale} is outside 0..1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    variants = [f"without-{f}" for f in args.without] + [f"trim-x{s:g}" for s in args.trim_scales]
    print(f"verify's {args.draws} draws (seed {VERIFY_SEED}) at the verify setting, one change at a time:")
    print("| row | draws | held, walking required | surviving (Eq. 11-14) | median Z_f, mm | median abs yaw, deg | "
          "what broke |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    saved: dict = {}
    for key in args.rows:
        row = rows[key]
        print(f"| {key} | every factor (the row) | {100 * row['verified_feasible_rate']:.0f} % | "
              f"{100 * row['verified_survival_rate']:.0f} % | {row['verified_forward_median_mm']:.1f} | - | "
              f"{broke(row['verified_breaks']['failed'])} |", flush=True)
        for variant in variants:
            cache = out / f"{key}-{variant}.json"
            r = (json.loads(cache.read_text()) if cache.exists() else walk_variant(row, variant, args.draws, args.threads))
            cache.write_text(json.dumps(r))
            saved.setdefault(key, {})[variant] = r
            print(f"| {key} | {variant} | {100 * r['feasible_rate']:.0f} % | {100 * r['survival_rate']:.0f} % | "
                  f"{r['forward_median_mm']:.1f} | {r['yaw_abs_median_deg']:.2f} | {broke(r['breaks'])} |", flush=True)
    if args.save:
        save = Path(args.save)
        kept = json.loads(save.read_text()) if save.exists() else {}
        kept.update(saved)
        save.write_text(json.dumps(kept, indent=1) + "\n")


if __name__ == "__main__":
    main()
