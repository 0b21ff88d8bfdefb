"""The default problem against the previous default and the paper's objective, seeds 0-4 at the demo's budget.

Three configurations of `gaitopt optimize`, each run with sao on the toed foot at the same walk
budget and each chosen and verified as `gaitopt optimize` does it (benchmarks/_runs.py):

- `walking` (the default until issue 37, Eq. 1's 16 coefficients): walking required, searched at the
  search setting (RK4 2.5 ms), racing in stages 1/4/16 against the incumbent with fresh draws per
  batch, the result chosen among the top 5 on 15 hold-out draws at the verify setting. Every config
  but the `zmp` ones is on Eq. 1's space (`PAPER`); `zmp-share` is today's default (config.DEFAULT_SPACE);
- `previous` (the default until issue 19): no walking constraints, K = 5 walks (racing after the
  nominal one) on 4 draws shared by the whole run, searched at the verify setting (RK4 1 ms);
- `paper`: the paper's Eq. 16 on the nominal walk, searched at the search setting;
- `flat`: `walking` on the flat sole of the same outline (issue 21: toes against a flat sole);
- `codesign`: `walking` with the toed foot's parameters designed beside the gait (`--codesign
  foot`, bounds `[robot.foot]`: issue 21's co-design against the paper's foot at equal walks),
  its prior started at the paper's foot (`[robot] foot_start = "paper"`, the only start until the
  twelve seeds below);
- `codesign-short`: `codesign` with its prior's foot moved to the shortest heel its bounds allow
  (heel ratio 0.72: a 100 mm foot, the rest the paper's), where the walking gaits found on the
  paper's foot held 2-4 times as often on the draws it was picked on (BENCHMARKS.md, "The other foot
  variables, walked"); the same gait, bounds and budget, so only where the co-design starts differs.
  Over twelve seeds it beat the paper's foot (BENCHMARKS.md, "The co-design over twelve seeds"), so it is
  now the package's start (`foot_start = "short"`). This config still gives its centre as
  `prior_centre`, as its stored rows were made: the package's own start maps its first prior design
  sole-flat, which moves it by 1e-16 of the unit box, so a run of it is a new draw, not a replay;
- `lean`: `walking` with sao's fit made cheaper (64-row gradient steps at every fit, a refit only
  once a round's worth of new evaluations is in: issue 20's own time per walk); `lean-refit` and
  `lean-minibatch` are each of its two changes alone;
- `observed`: `walking` with a candidate stopped by racing scored on what its perturbed walks
  showed (`[robust] skipped_walks = "observed"`): its walks not run count as its perturbed walks
  that were run, not as its nominal walk (issue 20's robust target: verified feasibility; worse
  than the default in seeds 0-2, BENCHMARKS.md);
- `single-network`: `walking` with sao's surrogate one network instead of an ensemble of five
  (`[sao.surrogate] n_models = 1`: no spread, so no confidence bound to explore by; a fifth of the
  fit's cost). The paper objective's ablation is where it came from (issue 20's item 3).
- `counted`: `walking` with the chance constraint counting failed walks, each at a cost of its own
  beside its P (`[robust] chance_measure = "count"`), and a stopped candidate's walks not run failing in
  the share its walks run failed, the nominal one included (`skipped_walks = "share"`): a candidate
  whose nominal walk failed by a hair and one whose perturbed walks slid are scored on one footing
  (issue 20's robust target: verified feasibility).
- `walking-share`: `walking` with the default's rule for a stopped candidate (`skipped_walks =
  "share"`) alone, without `counted`'s count measure: whether the rule that helped on the walk engine
  helps on Eq. 1's space, where the package's default applies it too.
- `stages-8`: `walking` with racing's middle stage at 8 walks instead of 4 (`[robust] stages =
  [1, 8, 16]`): a candidate stopped by racing has shown 7 perturbed walks, not 3. Its 8 walks not
  run count as its nominal one, and 4 or more failures among the 7 break the chance constraint (of
  the default's 3, none can: 3 failures of 16 still hold at 0.8). Each candidate that passes its
  nominal walk costs more (issue 20's robust target: verified feasibility; worse than the default
  in seeds 0-2, BENCHMARKS.md).
- `gyro`: `walking` with the torso-rate feedback and its four gains designed beside the gait
  (`--stabilizer gyro`, gait.space): the one change measured to buy robustness under the previous
  objective (BENCHMARKS.md, "What the search can express"), tried on the robust target.
- `zmp` (the default until 2026-12-25): the robust objective on the ZMP walk engine's parameters instead of Eq. 1's 16 coefficients
  (`--space zmp`, zmp.space: step length, cycle, CoM height, foot lift, ZMP margin, double support,
  trunk pitch; each candidate planned by placo in the worker), prior centred on placo's default walk;
  `zmp-gyro` the same with the gyro's four gains beside them; `zmp-step` with step timing (a swing foot
  that lands early moves the plan on to its touchdown: simulation.controllers.StepTimer), `zmp-gyro-step`
  with both; `zmp-default` that default walk itself,
  not searched (0 walks of search), verified as the others are (issue 37: which space holds best);
  `zmp-chance95` the walk engine with the chance constraint at 0.95 instead of 0.8: all 16 of a
  candidate's walks must hold (ceil(0.95 x 16) = 16; at 0.8, 13), so the search cannot trade 3
  failed walks in 16 for distance (issue 37's target: 95 % of new draws); `zmp-k64` the walk engine with a
  fourth racing stage (`[robust] stages = [1, 4, 16, 64]`): a candidate that keeps up for 16 walks runs 48 more
  before it can become the best (the 9600-walk runs ranked best the candidates whose 16 walks were luckiest).
  Its walks not run count as its nominal walk, as `zmp`'s do, so a candidate stopped after 16 with up
  to 12 failures still meets the chance constraint (13 of 64 may fail); `zmp-k64-share` the same with them
  failing in the share its walks run failed (`skipped_walks = "share"`), and `zmp-share` that rule alone
  (stages 1, 4, 16: today's default, problem.DEFAULT_SKIPPED_WALKS; every other config names the rule
  it was measured under, `NOMINAL`), `zmp-gyro-share` and `zmp-flat-share` `zmp-gyro` and `zmp-flat`
  under that rule (the gyro's option and the toes' claim on today's default); `zmp-flat` the walk engine
  on the flat sole (the toes' claim on today's default; the co-design is Eq. 1's alone); `zmp-trim05` the walk
  engine on a robot whose trims were set to within +-0.5 deg (`[perturbations] trim_deg = 0.5`, searched and
  judged so: another robot than the targets', not comparable with the other rows' shares), `zmp-gyro-trim05`
  that robot with the gyro as well (with exact trims `zmp-gyro`'s results held on 98 %: benchmarks/without_factor.py);
- `zmp-share-cmaes`, `zmp-share-optuna-tpe`, `zmp-share-de`, `zmp-share-random`, `zmp-share-nevergrad`: today's
  default problem searched by another method instead of sao (`PEERS`), with the same prior designs offered
  first, the same walk budget, and its result chosen and verified the same way;
- `gyro-prior`: `gyro` with its prior designs drawn around the default gait with nonzero gains,
  `GYRO_PRIOR_GAINS_S`: the mean of the gains that `gyro`'s seeds 0 and 1 found, whose results held
  on 64-66 % of new draws, where seeds 2 and 3 ended with gains near 0 and held on 16-24 %. Seeds
  other than 0 and 1 test whether starting there finds the stabilized region every time (seeds
  2-4: 52 / 24 / 22 %, further than `gyro` but no more often, BENCHMARKS.md).

Per run: nominal Z_f at the verify setting, steps, time in the air, slip, the verified feasible
rate and median Z_f under `--draws` new perturbations, the weakest factor, and the wall time of the
search, the choice and the verification. Then medians [min - max] over seeds per configuration,
and with `--figure FILE` each run's front: the verified feasible rate against the verified median
Z_f of its top candidates (`--front N` of them, each verified with `--front-draws` draws; 0 skips).
Every run's database is kept under --out, so a stopped benchmark resumes where it was; finished
rows are cached in OUT/rows.json.

    python benchmarks/robust.py [--budget 600] [--seeds 0 1 2 3 4] [--configs walking previous paper]
        [--draws 50] [--workers 2] [--figure fronts.png] [--front 5] [--front-draws 20] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from _runs import optimize_and_verify, spread, verify_unsearched

from gaitopt.config import RunConfig
from gaitopt.gait.space import GYRO_VARIABLES, GaitSpace
from gaitopt.problem.defaults import DEFAULT_GAIT

#: `gyro-prior`'s gains, s (GYRO_VARIABLES' order: pitch to hip, pitch to ankle, roll to hip, roll
#: to ankle): the mean, rounded, of the results of `gyro` seeds 0 and 1 (benchmarks/results/
#: bench-robust-rows.json: -0.0064 / -0.0113, -0.0336 / -0.0257, 0.0047 / -0.0038, 0.0165 / 0.0167).
GYRO_PRIOR_GAINS_S = (-0.009, -0.030, 0.0, 0.017)


def prior_centre(space: GaitSpace, values: dict) -> list[float]:
    """A prior centre in `space`: the default gait widened (the problem's own centre, problem.prior_centre:
    the gait's 16 coefficients, deg, then the extras at their neutral values) with the named `values` set."""
    centre = space.widen(DEFAULT_GAIT)
    for name, value in values.items():
        centre[space.names.index(name)] = value
    return [float(v) for v in centre]


def gyro_prior_centre() -> list[float]:
    """`gyro-prior`'s prior centre: the default gait (deg), its gains at GYRO_PRIOR_GAINS_S (s)."""
    return prior_centre(GaitSpace(stabilizer="gyro"), dict(zip((v[0] for v in GYRO_VARIABLES), GYRO_PRIOR_GAINS_S)))


def short_foot_centre() -> list[float]:
    """The package's own co-design centre at its short start (`foot_start = "short"`, the heel ratio at
    foot_design.SHORT_HEEL_RATIO), given as `prior_centre` the way `codesign-short`'s rows were made."""
    return [float(v) for v in RunConfig(gait=GaitSpace(codesign="foot")).problem("search").prior_centre()]


#: How a stopped candidate's walks not run counted when every config below but `zmp-share` and
#: `zmp-k64-share` was measured (problem.DEFAULT_SKIPPED_WALKS is "share" since 2026-12-25): named,
#: so that their stored rows stay what they were.
NOMINAL = {"robust.skipped_walks": "nominal"}
#: Eq. 1's space, named: every config below but the `zmp` ones was measured on it, when it was the
#: package's default (config.DEFAULT_SPACE is the walk engine's now).
PAPER = {"gait.family": "paper", **NOMINAL}
#: The walk engine's space as the `zmp` configs were measured on it (`zmp-share` is today's default).
ENGINE = {"gait.family": "zmp", **NOMINAL}
#: Today's default problem (config.DEFAULT_SPACE, problem.DEFAULT_SKIPPED_WALKS), named.
DEFAULT = {**ENGINE, "robust.skipped_walks": "share"}
#: The peers a researcher would otherwise use, each on today's default problem with the same prior, budget,
#: choice of the result and verification as sao's `zmp-share` (optimizers.minimize's methods).
PEERS = ("cmaes", "optuna-tpe", "de", "random", "nevergrad")
CONFIGS = {
    "walking": PAPER,
    "previous": {**PAPER, "walking.required": False, "robust.stages": [1, 5], "robust.fresh_draws": False,
                 "robust.holdout_draws": 0, "search.integrator": "rk4", "search.timestep_s": 0.001},
    "paper": {**PAPER, "objective": "paper"},
    "flat": {**PAPER, "foot": "flat"},
    "codesign": {**PAPER, "gait.codesign": "foot", "robot.foot_start": "paper"},
    "codesign-short": {**PAPER, "gait.codesign": "foot", "prior_centre": short_foot_centre()},
    "lean": {**PAPER, "sao.refit_every": 8, "sao.surrogate.minibatch_at_first_fit": False},
    "lean-refit": {**PAPER, "sao.refit_every": 8},
    "lean-minibatch": {**PAPER, "sao.surrogate.minibatch_at_first_fit": False},
    "observed": {**PAPER, "robust.skipped_walks": "observed"},
    "single-network": {**PAPER, "sao.surrogate.n_models": 1},
    "counted": {**PAPER, "robust.skipped_walks": "share", "robust.chance_measure": "count"},
    "walking-share": {**PAPER, "robust.skipped_walks": "share"},
    "stages-8": {**PAPER, "robust.stages": [1, 8, 16]},
    "gyro": {**PAPER, "gait.stabilizer": "gyro"},
    "gyro-prior": {**PAPER, "gait.stabilizer": "gyro", "prior_centre": gyro_prior_centre()},
    "zmp": ENGINE,
    "zmp-gyro": {**ENGINE, "gait.stabilizer": "gyro"},
    "zmp-step": {**ENGINE, "gait.stabilizer": "step"},
    "zmp-gyro-step": {**ENGINE, "gait.stabilizer": "gyro+step"},
    "zmp-heading": {**ENGINE, "gait.stabilizer": "gyro+heading"},
    "zmp-default": ENGINE,
    "zmp-chance95": {**ENGINE, "robust.chance": 0.95},
    "zmp-k64": {**ENGINE, "robust.stages": [1, 4, 16, 64]},
    "zmp-k64-share": {**ENGINE, "robust.stages": [1, 4, 16, 64], "robust.skipped_walks": "share"},
    "zmp-share": DEFAULT,
    **{f"zmp-share-{method}": {**DEFAULT, "method": method} for method in PEERS},
    "zmp-flat": {**ENGINE, "foot": "flat"},
    "zmp-flat-share": {**ENGINE, "foot": "flat", "robust.skipped_walks": "share"},
    "zmp-gyro-share": {**ENGINE, "gait.stabilizer": "gyro", "robust.skipped_walks": "share"},
    "zmp-trim05": {**ENGINE, "perturbations.trim_deg": 0.5},
    "zmp-gyro-trim05": {**ENGINE, "gait.stabilizer": "gyro", "perturbations.trim_deg": 0.5},
}
#: Configs that are not searched: their prior centre (the space's default design) is verified as it is.
UNSEARCHED = ("zmp-default",)
KEYS = ("forward_mm", "steps", "air_fraction", "slip_mm", "verified_feasible_rate", "verified_survival_rate",
        "verified_forward_median_mm", "cost_of_transport", "rollover_share", "toe_load_share_mean")


def front(directory: Path, config: str, seed: int, budget: int, n: int, draws: int) -> list[dict]:
    """Verified feasible rate and median Z_f of the run's n best candidates (verify setting, `draws` draws)."""
    from gaitopt.config import load_config
    from gaitopt.problem import ranking
    from gaitopt.storage import RunDatabase
    from gaitopt.verify import verify_design

    cache = directory / f"front-{n}-{draws}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    judged = load_config(None, {**CONFIGS[config], "budget": budget, "seed": seed}).problem("verify")
    with RunDatabase.in_directory(directory, readonly=True) as db:
        top = ranking.ranked([r for r in db.rows() if r.status == "ok"])[:n]
    out = []
    for r in top:
        v = verify_design(judged, r.x, draws=draws, factor_draws=0)
        out.append({"seq": r.seq, "feasible_rate": v["feasible_rate"], "forward_median_mm": v["forward_mm"]["median"]})
    cache.write_text(json.dumps(out))
    return out


def nominal_extras(config: str, seed: int, budget: int, x) -> dict:
    """The metrics a row of an older version lacks, from its result's nominal walk at the verify setting."""
    from gaitopt.config import load_config

    overrides = {**CONFIGS[config], "budget": budget, "seed": seed}
    m = load_config(None, overrides).problem("verify").single_walk().evaluate(x)
    return {k: m.get(k) for k in ("cost_of_transport", "rollover_share", "toe_load_share_mean", "electrical_j")} | {
        "foot": CONFIGS[config].get("foot", "toed")}


def breaks_most(row: dict) -> str:
    """The constraint that fails most of a row's verified walks, with how many ('-' for rows before verify.breaks)."""
    failed = (row.get("verified_breaks") or {}).get("failed") or {}
    if not any(failed.values()):
        return "-"
    name = max(failed, key=failed.get)
    return f"{name} {failed[name]}"


def keep_row(cache: Path, key: str, row: dict) -> None:
    """Put one row into the cache as the file stands now, so rows another call wrote since this one read
    it stay; written to a temporary file, then renamed."""
    rows = json.loads(cache.read_text()) if cache.exists() else {}
    rows[key] = row
    part = cache.with_name(cache.name + ".part")
    part.write_text(json.dumps(rows, default=float))
    part.replace(cache)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--budget", type=int, default=600)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    p.add_argument("--draws", type=int, default=50, help="verification draws per run")
    p.add_argument("--workers", default=None)
    p.add_argument("--out", default="runs/bench-robust")
    p.add_argument("--figure", default=None)
    p.add_argument("--front", type=int, default=5)
    p.add_argument("--front-draws", type=int, default=20)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = out / "rows.json"
    done = json.loads(cache.read_text()) if cache.exists() else {}
    rows = []
    for name in args.configs:
        for seed in args.seeds:
            key = f"{name}-b{args.budget}-s{seed}-d{args.draws}"
            if key not in done:
                run = (verify_unsearched if name in UNSEARCHED else optimize_and_verify)
                done[key] = {"config": name, **run(out / f"{name}-b{args.budget}-s{seed}", CONFIGS[name], seed,
                                                   args.budget, args.workers, args.draws)}
                keep_row(cache, key, done[key])
                r = done[key]
                print(f"{name} seed {seed}: Z_f {r['forward_mm']:.1f} mm, verified {r['verified_feasible_rate']:.2f}, "
                      f"search {r['search_s']:.0f} s", flush=True)
            if "cost_of_transport" not in done[key]:  # a row cached before the energy metrics: walk its result again
                done[key].update(nominal_extras(name, seed, args.budget, done[key]["x"]))
                keep_row(cache, key, done[key])
            rows.append(done[key])
    if args.figure and args.front:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
        for name, colour in zip(args.configs, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
            for k, r in enumerate(x for x in rows if x["config"] == name):
                pts = front(out / f"{name}-b{args.budget}-s{r['seed']}", name, r["seed"], args.budget, args.front,
                            args.front_draws)
                ax.scatter([q["forward_median_mm"] or 0.0 for q in pts], [q["feasible_rate"] for q in pts], s=18,
                           color=colour, alpha=0.7, label=name if k == 0 else None)
        ax.axhline(0.8, color="k", ls="--", lw=1)
        ax.set_xlabel("verified median Z_f, mm")
        ax.set_ylabel("verified feasible rate")
        ax.set_title(f"Fronts: the top {args.front} candidates of each run, {args.front_draws} new draws each")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.figure)
    if args.json:
        print(json.dumps({"budget": args.budget, "draws": args.draws, "runs": rows}, default=float))
        return
    print(f"\nsao (a `-METHOD` config: that method), {args.budget} walks per run (config flat: the flat foot, else the toed); verified at the verify setting with {args.draws} new draws")
    print(f"{'config':11} {'seed':>4} {'Z_f mm':>7} {'steps':>5} {'air':>5} {'slip mm':>7} {'feasible':>8} "
          f"{'verified':>8} {'survived':>8} {'median Z_f':>10} {'contact':>7} {'weakest':>10} {'breaks most':>11} "
          f"{'search s':>8} {'choose s':>8} {'verify s':>8}")
    for r in rows:
        vz = r["verified_forward_median_mm"]
        survived = r.get("verified_survival_rate")
        print(f"{r['config']:11} {r['seed']:>4} {r['forward_mm']:7.1f} {r['steps']:>5} {r['air_fraction']:5.2f} "
              f"{r['slip_mm']:7.1f} {str(r['feasible']):>8} {r['verified_feasible_rate']:8.2f} "
              f"{'-' if survived is None else f'{survived:.2f}':>8} "
              f"{vz if vz is None else round(vz, 1)!s:>10} {str(r['contact_model_feasible']):>7} "
              f"{r['weakest_factor'] or '-':>10} {breaks_most(r):>11} {r['search_s']:8.0f} {r['choose_s']:8.0f} "
              f"{r['verify_s']:8.0f}")
    print()
    for name in args.configs:
        mine = [r for r in rows if r["config"] == name]
        print(f"{name:9} " + "; ".join(f"{k} {spread([r.get(k) for r in mine])}" for k in KEYS))


if __name__ == "__main__":
    main()
