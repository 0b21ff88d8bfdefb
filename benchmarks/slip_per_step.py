"""Slip, measured before it is judged (issue 37, item 4): `slip_mm` and the contact points' own slip, per step.

The walking-required rule "slip at most Z_f / 3" (problem.WalkingConstraints.max_slip_ratio) fails most
perturbed walks of the stored gaits. This script measures, at the verify setting (the default
SimSettings), how much a sole slides in a walk and per step, for

- `stand`: the `home` pose held for the whole 4.8 s (WalkSimulator.hold_controls), the noise floor;
- `zmp`: the placo ZMP walk with ZmpParams' defaults (gaitopt.zmp, walked open loop as walk_zmp does);
- `default`: problem.defaults.DEFAULT_GAIT;
- `walking-sN`: the stored results of the robust benchmark's `walking` config
  (benchmarks/results/bench-robust-rows.json; seed 0 is the demo's gait of 2026-12-19, 66.0 mm);
- `paper-opt`: the paper-objective gait of the fidelity study (tests/fixtures/fidelity_gaits.json,
  "opt[rk4-2ms-elliptic-imp10 (default)]": sao, 80 walks, `GaitProblem()`, i.e. Eq. 16 with no walking
  constraint); no results file under benchmarks/results/ keeps a paper-objective design vector;
- `lhs1`, `lhs2`, `opt-implicitfast`: gaits of the same fixture that slide about as far as they go
  (slip comparable to Z_f): the shuffles a slip rule must keep out;

each on floor friction 0.4, 0.8 (the setting's own: the nominal walk) and 1.0
(simulation.perturbations.Perturbation.floor_friction); and the gaits of `--draw-gaits` (by default the demo's)
on the first `--draws` of the 50 perturbed draws of `gaitopt verify` (seed 12345; slip_mm only). Each walk of
the friction table is measured twice:

- `slip_mm` (simulation.metrics.walk_metrics), and its split over the crouch (0-0.3 s), the periodic
  part (0.3-3.3 s) and the rest (3.3-4.8 s: the last steps, standing up, the hold), recomputed here
  from the same trajectory with the same formula (checked against `slip_mm`);
- the contact points' slip (as benchmarks/slip_metric.py): the normal-force-weighted horizontal speed
  of each foot body's material point at each of its sole geoms' floor contacts, integrated while the
  foot's contact forces sum above 0.5 N, a physics step at a time (mj_step, mj_contactForce,
  mj_objectVelocity), on the same model with the walk's floor friction, up to the walk's last valid step.

Per step is per landing (`steps`); per contact-second is per second a foot is on the floor, both feet
summed (stance_left_s + stance_right_s). Every walk goes into the JSON as it is measured, so the
script resumes where it stopped; `--report` prints the tables from the JSON alone. The candidate rules
(`RULES`) are judged on each walk, alone and together with every other constraint of the default problem
(the paper's Eq. 11-14 and walking required: steps, air, clearance). docs/benchmarks/slip.md has the results.

    python benchmarks/slip_per_step.py [--out benchmarks/results/slip-per-step.json] [--draws 50]
        [--draw-gaits walking-s0 ...] [--time-walk] [--report]
    python benchmarks/slip_per_step.py --draw-gaits walking-s1 walking-s2 walking-s3 walking-s4 --draws 20
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from slip_metric import MIN_FORCE_N, sole_sides

from gaitopt.config import load_config
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation.metrics import sole_slip_rows, walk_metrics
from gaitopt.simulation.perturbations import NOMINAL, Perturbation, draw_perturbations
from gaitopt.simulation.settings import sole_floor_geoms
from gaitopt.verify import VERIFY_DRAWS, VERIFY_SEED

ROOT = Path(__file__).resolve().parents[1]
ROWS = ROOT / "benchmarks" / "results" / "bench-robust-rows.json"
FIXTURE = ROOT / "tests" / "fixtures" / "fidelity_gaits.json"
#: Floor frictions walked: the ends of verify's range and the nominal floor (the setting's own, 0.8).
FRICTIONS = (0.4, 0.8, 1.0)
NOMINAL_FRICTION = 0.8
#: The walking config's seeds taken from the robust benchmark's rows.
SEEDS = (0, 1, 2, 3, 4)
#: Fixture gaits walked as shuffles (name here -> name in the fixture).
SHUFFLES = {"paper-opt": "opt[rk4-2ms-elliptic-imp10 (default)]",
            "opt-implicitfast": "opt[implicitfast-2ms-elliptic-imp10]", "lhs1": "lhs1", "lhs2": "lhs2"}
#: The walk's windows for the split of slip_mm, s (gait.functions: the cycles run 0.3-3.3 s).
WINDOWS = {"crouch": (0.0, 0.3), "periodic": (0.3, 3.3), "after": (3.3, 99.0)}
#: The gait whose verify draws are walked by default: the demo's.
DRAW_GAIT = "walking-s0"
#: Per-step floor of the proposed rule, mm per landing: twice what the ZMP walk reads (1.8-2.3 mm a step on every
#: floor), above every stored gait on floors 0.8-1.0 (at most 3.9), 2.5 times below the least-sliding shuffle (10.2).
K_MM = 4.0
#: The proposed rule's cap: the floor never lets the soles slide more than this share of Z_f.
CAP = 2.0 / 3.0
PROPOSED = f"max(Z_f/3, min({K_MM:g} mm x steps, 2 Z_f/3))"
#: A walk is a shuffle when its soles slide at least this share of its Z_f (or it goes nowhere while they slide).
SHUFFLE_RATIO = 2.0 / 3.0


def rule_bounds(forward_mm: float, steps: int) -> dict[str, float]:
    """Each candidate rule's slip bound, mm, for a walk of Z_f `forward_mm` and `steps` landings."""
    z = max(forward_mm, 0.0)
    return {
        "Z_f/3 (now)": z / 3.0,
        "Z_f/2": z / 2.0,
        f"max(Z_f/3, {K_MM:g} mm x steps)": max(z / 3.0, K_MM * steps),
        PROPOSED: max(z / 3.0, min(K_MM * steps, CAP * z)),
        "max(Z_f/3, min(6 mm x steps, 2 Z_f/3))": max(z / 3.0, min(6.0 * steps, CAP * z)),
    }


def is_shuffle(forward_mm: float, slip_mm: float) -> bool:
    """Slip comparable to Z_f: at least SHUFFLE_RATIO of it (a robot that stands, slip under 1 mm, is not one)."""
    return slip_mm >= 1.0 and slip_mm >= SHUFFLE_RATIO * max(forward_mm, 0.0)


RULES = tuple(rule_bounds(0.0, 0))


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def gaits() -> dict[str, np.ndarray | str]:
    """Walk name -> design vector (deg), or "stand" / "zmp" for a command sequence."""
    rows = json.loads(ROWS.read_text())
    fixture = json.loads(FIXTURE.read_text())["gaits"]
    out: dict = {"stand": "stand", "zmp": "zmp", "default": np.asarray(DEFAULT_GAIT, dtype=float)}
    for seed in SEEDS:
        out[f"walking-s{seed}"] = np.asarray(rows[f"walking-b600-s{seed}-d50"]["x"], dtype=float)
    for name, key in SHUFFLES.items():
        out[name] = np.asarray(fixture[key], dtype=float)
    return out


def slip_split_mm(traj) -> dict[str, float]:
    """slip_mm of simulation.metrics.walk_metrics, row by row (metrics.sole_slip_rows), summed over WINDOWS (mm)."""
    end = int(traj.sample_rows[-1])
    speeds, _ = sole_slip_rows(traj, end)
    per_row = (speeds[0] + speeds[1]) * traj.settings.timestep_s * 1e3
    t = traj.time_s[1 : end + 1]
    out = {name: float(per_row[(t > a) & (t <= b)].sum()) for name, (a, b) in WINDOWS.items()}
    out["total"] = float(per_row.sum())
    return out


def contact_point_slip(sim, ctrl: np.ndarray, friction: float | None, last_step: int) -> dict:
    """The contact points' slip (see the module docstring) of a command sequence, mm, per window and foot."""
    model = copy.copy(sim.model)
    if friction is not None:
        model.geom_friction[sole_floor_geoms(model), 0] = friction
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, sim.home_state(), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    floor = model.geom("floor").id
    sole = sole_sides(model)
    force6, vel6 = np.zeros(6), np.zeros(6)
    dt = model.opt.timestep
    windows = {name: 0.0 for name in WINDOWS}
    feet = np.zeros(2)
    contact_s = np.zeros(2)
    com0 = float(data.subtree_com[sim.index.torso_body, 0])
    geom_side = np.full(model.ngeom, -1)
    for g, side in sole.items():
        geom_side[g] = side
    elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    for step, row in enumerate(ctrl[:last_step]):
        data.ctrl[:] = row
        mujoco.mj_step(model, data)
        speed_force, force = np.zeros(2), np.zeros(2)
        n = data.ncon
        if n:
            pair = data.contact.geom[:n]
            geom = np.where(pair[:, 0] == floor, pair[:, 1], np.where(pair[:, 1] == floor, pair[:, 0], -1))
            side = np.where(geom >= 0, geom_side[geom], -1)
            use = np.flatnonzero(side >= 0)
            if len(use):
                if elliptic:  # the normal force: the contact's first constraint row (mj_contactForce's force[0])
                    normal = np.abs(data.efc_force[data.contact.efc_address[:n][use]])
                else:
                    normal = np.empty(len(use))
                    for j, c in enumerate(use):
                        mujoco.mj_contactForce(model, data, int(c), force6)
                        normal[j] = abs(force6[0])
                body = model.geom_bodyid[geom[use]]
                vel = np.empty((len(use), 6))
                for b in np.unique(body):  # mj_objectVelocity once per body (world frame, at the body's origin)
                    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, int(b), vel6, 0)
                    vel[body == b] = vel6
                point_vel = vel[:, 3:] + np.cross(vel[:, :3], data.contact.pos[:n][use] - data.xpos[body])
                speed = np.hypot(point_vel[:, 0], point_vel[:, 1])
                np.add.at(speed_force, side[use], normal * speed)
                np.add.at(force, side[use], normal)
        touching = force > MIN_FORCE_N
        slide = np.where(touching, speed_force / np.where(touching, force, 1.0), 0.0) * dt * 1e3
        feet += slide
        contact_s += touching * dt
        t = (step + 1) * dt
        for name, (a, b) in WINDOWS.items():
            if a < t <= b:
                windows[name] += float(slide.sum())
        if not np.isfinite(data.qpos).all():
            break
    mujoco.mj_forward(model, data)
    return {"total_mm": float(feet.sum()), "left_mm": float(feet[0]), "right_mm": float(feet[1]),
            "windows_mm": windows, "contact_s": float(contact_s.sum()),
            "forward_mm": (float(data.subtree_com[sim.index.torso_body, 0]) - com0) * 1e3}


def controls_of(sim, gait, zmp_walk) -> np.ndarray:
    if isinstance(gait, str):
        if gait == "stand":
            return sim.hold_controls()
        from gaitopt.zmp.commands import zmp_controls
        return zmp_controls(sim, zmp_walk)
    return sim._clip(sim.controls(gait))


def violations_without_slip(problem, metrics: dict) -> dict[str, float]:
    v = problem.constraint_violations(metrics)
    v.pop("slip", None)
    return {k: float(val) for k, val in v.items()}


def record(problem, metrics: dict) -> dict:
    keep = ("forward_mm", "lateral_mm", "yaw_deg", "samples", "completed", "slip_mm", "slip_left_mm",
            "slip_right_mm", "twist_deg", "stance_left_s", "stance_right_s", "steps", "air_fraction",
            "clearance_mm", "wall_s")
    out = {k: metrics[k] for k in keep}
    out["other_violations"] = violations_without_slip(problem, metrics)
    return out


def measure(args) -> None:
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    problem = load_config(None, {"gait.family": "paper"}).problem("verify").single_walk()
    sim = problem.simulator()
    data.setdefault("date", "2026-12-23")
    data["settings"] = problem.describe()
    command = " ".join([".venv/bin/python benchmarks/slip_per_step.py", *sys.argv[1:]])
    if command not in data.setdefault("commands", []):
        data["commands"].append(command)
    walks = data.setdefault("walks", {})
    todo = [(n, g, f) for n, g in gaits().items() for f in FRICTIONS if f"{n}@{f:g}" not in walks]
    if "walk_time_ms" not in data or todo or args.time_walk:
        start = time.perf_counter()
        sim.walk(np.asarray(DEFAULT_GAIT, dtype=float))
        data["walk_time_ms"] = (time.perf_counter() - start) * 1e3
        data["walk_time_load"] = os.getloadavg()[0]
        print(f"one verify-setting walk (DEFAULT_GAIT, nominal): {data['walk_time_ms']:.0f} ms", flush=True)
        write_json(out, data)
    zmp_walk = None
    for name, gait, friction in todo:
        if name == "zmp" and zmp_walk is None:
            from gaitopt.zmp import ZmpParams, plan_walk
            zmp_walk = plan_walk(ZmpParams())
        p = NOMINAL if friction == NOMINAL_FRICTION else Perturbation(floor_friction=friction)
        ctrl = controls_of(sim, gait, zmp_walk)
        traj = sim.walk(gait, p) if not isinstance(gait, str) else sim.simulate(ctrl, p)
        m = walk_metrics(traj)
        rec = record(problem, m)
        split = slip_split_mm(traj)
        if abs(split["total"] - m["slip_mm"]) > 1e-6 * max(1.0, m["slip_mm"]):
            raise SystemExit(f"{name}: the recomputed slip {split['total']} is not slip_mm {m['slip_mm']}")
        rec["slip_windows_mm"] = {k: split[k] for k in WINDOWS}
        t0 = time.perf_counter()
        rec["contact_point"] = contact_point_slip(sim, ctrl, None if p is NOMINAL else friction, traj.valid_steps)
        rec["contact_point_wall_s"] = time.perf_counter() - t0
        rec["friction"] = friction
        walks[f"{name}@{friction:g}"] = rec
        write_json(out, data)
        cp = rec["contact_point"]
        print(f"{name:17s} mu {friction:.1f}: Z_f {m['forward_mm']:7.1f} mm, steps {m['steps']:2d}, "
              f"slip_mm {m['slip_mm']:6.1f}, "
              f"contact-point {cp['total_mm']:6.1f} mm (its Z_f {cp['forward_mm']:.1f})", flush=True)
    perturbations = draw_perturbations(VERIFY_DRAWS, sim.model.nbody, sim.model.nu, VERIFY_SEED)[: args.draws]
    for gait in args.draw_gaits if args.draws else ():
        block = data.setdefault("draws", {}).setdefault(f"{gait}-verify-draws",
                                                        {"gait": gait, "seed": VERIFY_SEED, "walks": []})
        x = gaits()[gait]
        for i in range(len(block["walks"]), len(perturbations), 2):
            chunk = perturbations[i : i + 2]
            for j, traj in enumerate(sim.walk_batch([x] * len(chunk), nthread=1, perturbations=chunk)):
                m = walk_metrics(traj)
                block["walks"].append({**record(problem, m), "floor_friction": chunk[j].floor_friction,
                                       "draw": i + j})
            write_json(out, data)
            print(f"{gait}: draws {len(block['walks'])}/{len(perturbations)}", flush=True)


def per(value: float, n: float) -> float | None:
    return value / n if n > 0 else None


def fmt(v, digits=1) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def slip_ok(r: dict, rule: str) -> bool:
    return r["slip_mm"] <= rule_bounds(r["forward_mm"], r["steps"])[rule]


def others_broken(r: dict) -> list[str]:
    return [k for k, v in r["other_violations"].items() if v > 0.0]


def report(args) -> None:
    data = json.loads(Path(args.out).read_text())
    walks = data["walks"]
    load = data.get("walk_time_load")
    print(f"{data['settings']}; {data['date']}; one verify-setting walk {data['walk_time_ms']:.0f} ms"
          + (f" (load average {load:.2f} on the host's cores)" if load is not None else "") + "\n")
    print("| walk | floor friction | Z_f, mm | steps | slip_mm | slip_mm / step | slip_mm / contact-s, mm/s "
          "| slip_mm in 0.3-3.3 s | contact-point slip, mm | contact-point / step | contact-point / contact-s, mm/s "
          "| slip / Z_f | shuffle |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for key, r in walks.items():
        name = key.split("@")[0]
        contact_s = r["stance_left_s"] + r["stance_right_s"]
        cp = r["contact_point"]
        z, slip, steps = r["forward_mm"], r["slip_mm"], r["steps"]
        ratio = slip / z if z > 0 else None
        print(f"| {name} | {r['friction']:.1f} | {z:.1f} | {steps} | {slip:.1f} | {fmt(per(slip, steps))} "
              f"| {fmt(per(slip, contact_s))} | {r['slip_windows_mm']['periodic']:.1f} | {cp['total_mm']:.1f} "
              f"| {fmt(per(cp['total_mm'], steps))} | {fmt(per(cp['total_mm'], cp['contact_s']))} "
              f"| {fmt(ratio, 2)} | {'yes' if is_shuffle(z, slip) else 'no'} |")
    print("\nThe slip rule alone: pass / FAIL (its bound, mm); * = the walk is then feasible with walking required "
          "(every other constraint of the default problem holds):\n")
    print("| walk | friction | " + " | ".join(RULES) + " | other constraints broken |")
    print("| --- | --- | " + " | ".join("---" for _ in RULES) + " | --- |")
    for key, r in walks.items():
        bounds = rule_bounds(r["forward_mm"], r["steps"])
        broken = others_broken(r)
        cells = [f"{'pass' if slip_ok(r, rule) else 'FAIL'} ({bounds[rule]:.0f})"
                 + (" *" if slip_ok(r, rule) and not broken else "") for rule in RULES]
        print(f"| {key.split('@')[0]} | {r['friction']:.1f} | " + " | ".join(cells)
              + f" | {', '.join(broken) or '-'} |")
    now = RULES[0]
    print("\nfrom FAIL to pass against the rule of now, by the slip rule alone:")
    for rule in RULES[1:]:
        changed = [k for k, r in walks.items() if slip_ok(r, rule) and not slip_ok(r, now)]
        shuffles = [k for k, r in walks.items() if slip_ok(r, rule) and is_shuffle(r["forward_mm"], r["slip_mm"])]
        print(f"- {rule}: {', '.join(changed) or 'none'}; shuffles passed: {', '.join(shuffles) or 'none'}")
    blocks = data.get("draws", {})
    if not blocks:
        return
    print("\nThe verify draws (seed 12345, the first N of gaitopt verify's 50): slip breaks / feasible with walking "
          "required / shuffles (slip >= 2 Z_f / 3) passed by the slip rule\n")
    print("| rule | " + " | ".join(f"{b['gait']} ({len(b['walks'])} draws)" for b in blocks.values()) + " |")
    print("| --- | " + " | ".join("---" for _ in blocks) + " |")
    for rule in RULES:
        cells = []
        for block in blocks.values():
            ws = block["walks"]
            ok = [slip_ok(w, rule) for w in ws]
            feasible = sum(o and not others_broken(w) for o, w in zip(ok, ws))
            shuffles = sum(o and is_shuffle(w["forward_mm"], w["slip_mm"]) for o, w in zip(ok, ws))
            cells.append(f"{len(ws) - sum(ok)} / {feasible} / {shuffles}")
        print(f"| {rule} | " + " | ".join(cells) + " |")
    print()
    for block in blocks.values():
        ws = block["walks"]
        per_step = [w["slip_mm"] / w["steps"] for w in ws if w["steps"] > 0]
        ratio = [w["slip_mm"] / w["forward_mm"] for w in ws if w["forward_mm"] > 0]
        failed_now = [w["slip_mm"] / max(w["steps"], 1) for w in ws if not slip_ok(w, RULES[0])]
        still = [w["slip_mm"] / max(w["steps"], 1) for w in ws if not slip_ok(w, PROPOSED)]
        only = sum(not slip_ok(w, RULES[0]) and not others_broken(w) for w in ws)
        span = (lambda v: f"{min(v):.1f}-{max(v):.1f}" if v else "-")
        print(f"- {block['gait']}: slip_mm per step median {np.median(per_step):.2f} [{min(per_step):.2f} - "
              f"{max(per_step):.2f}] mm, slip / Z_f median {np.median(ratio):.2f} "
              f"[{min(ratio):.2f} - {max(ratio):.2f}], "
              f"shuffles {sum(is_shuffle(w['forward_mm'], w['slip_mm']) for w in ws)}; slip breaks now "
              f"{len(failed_now)} ({only} by slip alone), {span(failed_now)} mm a step; left by the proposal "
              f"{len(still)}, {span(still)} mm a step")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "slip-per-step.json"))
    p.add_argument("--draws", type=int, default=VERIFY_DRAWS, help="verify draws walked per gait (0: none)")
    p.add_argument("--draw-gaits", nargs="+", default=[DRAW_GAIT], help="the gaits walked on the verify draws")
    p.add_argument("--report", action="store_true", help="print the tables from the JSON, walk nothing")
    p.add_argument("--time-walk", action="store_true",
                   help="time one verify-setting walk again (nothing else is walked again)")
    args = p.parse_args()
    if not args.report:
        measure(args)
    report(args)


if __name__ == "__main__":
    main()
