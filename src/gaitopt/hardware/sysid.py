"""Servo identification: fit the simulator's servo model to a logged response of one real servo.

The model (robot.mjcf.servo_class, `ServoParams`): torque = clip(kp * error, +-1.373 N*m)
- kv * speed, on a joint with armature and friction loss; the command reaches the servo
`delay_s` late. This module fits kp (`kp_nm_per_rad`), kv (`kv_nms_per_rad`), armature
(`armature_kgm2`), friction loss (`frictionloss_nm`) and the delay (`delay_s`); the torque
limit stays the datasheet's 1.373 N*m.

Rig: one hinge in MuJoCo with the same position actuator, damping, armature and friction loss
as the walk model, driving a known load inertia (`load_inertia_kgm2`) about a vertical axis
(no gravity): a servo on the bench with a bar of known inertia on its horn (a bar of mass m and
length L turning about its centre: m L^2 / 12). RK4 at 1 ms (the servo loop's time constants
are 1-10 ms).

Log format (CSV, one servo; a header line naming the columns, any order, extra columns ignored):

    time_s,commanded_deg,measured_deg
    0.000,0.0,0.02
    0.005,10.0,0.03
    ...

- `time_s`: when the command was sent, s, increasing (need not be uniform);
- `commanded_deg`: the target sent at that time, deg; it is held until the next row;
- `measured_deg`: the position the servo reported at that time, deg (an ICS reply gives it).
Degrees may be the servo's own angle or the joint's: the fit does not depend on the sign or on
a constant offset. The servo must be at rest at the first row. `gaitopt play --log` writes such
a log for every servo it drives, with a `joint` column: pick one servo with `joint=`.

Excitation (`excitation`, `gaitopt sysid --make-test`): steps of 2, 5, 15 and 40 deg each way,
held 0.25 s (small steps show the gain and the armature, large ones saturate the torque and
show the damping through the no-load speed), then a chirp of 2 deg from 1 to 12 Hz; 7 s.

Fitting: `mujoco.sysid` (MuJoCo's system-identification toolbox, in the mujoco 4.0.1 wheel) was
inspected and is not used: it needs the `mujoco[sysid]` extra (absl-py, plotly, pyyaml,
tabulate, jinja2, colorama), none of which the pinned environment has (`import mujoco.sysid`
then silently exports nothing), and its optimizer is itself scipy's least_squares (or MuJoCo's
`mujoco.minimize`) around rollouts, which is what this module does directly with
`scipy.optimize.least_squares`: over log(kp, kv, armature, friction loss) (positive, and
scaled alike), the residual being the simulated minus the measured position at the log's
times (deg), each simulation a `mujoco.rollout` call. The delay is fitted by a 1-D search on a
1 ms grid (`fit_servo`): delay trades against gain and inertia (a later servo that is stiffer
looks alike for a while), so at every delay tried the four values are fitted again, and the
delay kept is the one whose fit leaves the smallest residual. Least squares over all five at
once, with the delay continuous, stalled in that valley in trials; the profile does not.

Identifiability: the fitted values' relative 1-sigma errors (from the Jacobian) are written to
servo.toml. With the default excitation, 5 ms samples, 0.05 deg noise and a load of about 1e-3
kg*m^2 they are under 1 % for kp and kv, about 2 % for the armature and 3-8 % for the friction
loss (the weakest: a stiff servo shows friction only as an offset of friction / kp, hundredths
of a degree). A load much lighter than the armature hides the armature; a servo whose natural
frequency is above the sampling rate's reach hides it too.

A bench log still differs from the walk: the servo's gain, friction and delay carry over, but a
limb's inertia and gravity load are the walk model's business, not the rig's.
"""

from __future__ import annotations

import csv
import io
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout
from scipy.optimize import least_squares

from ..errors import InputError, check_number, read_user_file, read_user_toml
from ..robot.mjcf import servo_class
from ..robot.parameters import SERVO_RANGES, ServoParams

#: Fitted fields of ServoParams (units in the names).
FIT_FIELDS = ("kp_nm_per_rad", "kv_nms_per_rad", "armature_kgm2", "frictionloss_nm")
#: The fields a servo.toml may give, with their allowed ranges (robot.parameters.SERVO_RANGES).
OVERRIDE_RANGES = {name: SERVO_RANGES[name] for name in FIT_FIELDS + ("delay_s",)}
#: Rig time step, s.
RIG_TIMESTEP_S = 0.001
#: Largest delay searched, s.
DEFAULT_MAX_DELAY_S = 0.060
#: Servo span, rad (+-135 deg).
_RANGE_RAD = math.radians(135.0)


@dataclass(frozen=True)
class ServoLog:
    """One servo's logged response: times (s), commanded and measured positions (deg)."""

    time_s: np.ndarray
    commanded_deg: np.ndarray
    measured_deg: np.ndarray
    source: str = ""


@dataclass(frozen=True)
class SysidResult:
    """Identified servo: the model's parameters, the delay, and how well they fit."""

    params: ServoParams
    delay_s: float
    #: RMS of simulated minus measured position over the log, deg.
    rms_deg: float
    load_inertia_kgm2: float
    samples: int
    #: Approximate 1-sigma relative uncertainty of each fitted field (from the Jacobian), -.
    relative_sigma: dict
    evaluations: int


# ---------------------------------------------------------------- the rig


def rig_xml(params: ServoParams, load_inertia_kgm2: float, timestep_s: float = RIG_TIMESTEP_S) -> str:
    """MJCF of the single-servo rig: one hinge (z axis, no gravity) driving the load inertia; the
    servo's joint and actuator are the walk model's (robot.mjcf.servo_class)."""
    inertia = max(load_inertia_kgm2, 1e-9)
    root = ET.Element("mujoco", model="servo_rig")
    ET.SubElement(root, "compiler", angle="radian")
    ET.SubElement(root, "option", timestep=repr(float(timestep_s)), integrator="RK4", gravity="0 0 0")
    servo_class(ET.SubElement(root, "default"), params, "servo")
    body = ET.SubElement(ET.SubElement(root, "worldbody"), "body", name="load")
    span = f"{-_RANGE_RAD!r} {_RANGE_RAD!r}"
    ET.SubElement(body, "joint", {"name": "servo", "class": "servo", "axis": "0 0 1", "range": span})
    ET.SubElement(body, "inertial", pos="0 0 0", mass="0.1", diaginertia=f"{inertia!r} {inertia!r} {inertia!r}")
    ET.SubElement(ET.SubElement(root, "actuator"), "position",
                  {"name": "servo", "class": "servo", "joint": "servo", "ctrlrange": span})
    return ET.tostring(root, encoding="unicode")


class ServoRig:
    """The rig, compiled once; simulates logs for any parameters and delays."""

    def __init__(self, load_inertia_kgm2: float, timestep_s: float = RIG_TIMESTEP_S):
        self.load_inertia_kgm2 = load_inertia_kgm2
        self.timestep_s = timestep_s
        self.model = mujoco.MjModel.from_xml_string(rig_xml(ServoParams(), load_inertia_kgm2, timestep_s))
        self.data = mujoco.MjData(self.model)
        self.calls = 0

    def model_for(self, params: ServoParams) -> mujoco.MjModel:
        m = self.model.__copy__()
        m.dof_armature[0] = params.armature_kgm2
        m.dof_damping[0] = params.kv_nms_per_rad
        m.dof_frictionloss[0] = params.frictionloss_nm
        m.actuator_gainprm[0, 0] = params.kp_nm_per_rad
        m.actuator_biasprm[0, 1] = -params.kp_nm_per_rad
        m.actuator_forcerange[0] = (-params.torque_limit_nm, params.torque_limit_nm)
        # MuJoCo 4 caches the inertia of a single-body chain (dof_M0): recompute it for the new armature.
        mujoco.mj_setConst(m, mujoco.MjData(m))
        return m

    def controls(self, log: ServoLog, delay_s: float) -> np.ndarray:
        """Actuator target per step (n_steps,), rad: the log's command held from each row to the
        next, `delay_s` late (before the first command arrives: the position at rest), averaged over
        each step, so that the target, and the fit, change smoothly with the delay."""
        edges = log.time_s - log.time_s[0]
        rest = log.measured_deg[0]
        span = 1.0 + edges[-1]
        integral = np.concatenate([[0.0], np.cumsum(log.commanded_deg[:-1] * np.diff(edges))])
        knots = np.concatenate([[-span], edges, [edges[-1] + span]])
        values = np.concatenate([[-rest * span], integral, [integral[-1] + log.commanded_deg[-1] * span]])
        n = int(math.ceil(edges[-1] / self.timestep_s)) + 1
        a = np.arange(n) * self.timestep_s - delay_s
        cmd = (np.interp(a + self.timestep_s, knots, values) - np.interp(a, knots, values)) / self.timestep_s
        return np.radians(cmd)

    def simulate(self, params_list: list[ServoParams], controls: list[np.ndarray], initial_deg: float) -> np.ndarray:
        """Joint angle after every step, deg: (n_runs, n_steps + 1), column 0 the initial state."""
        models = [self.model_for(p) for p in params_list]
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[0] = math.radians(initial_deg)
        mujoco.mj_forward(self.model, self.data)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state0, spec)
        control = np.stack(controls)[:, :, None]
        if len(models) == 1 and len(controls) > 1:
            models = models * len(controls)
        state, _ = rollout.rollout(models, self.data, state0[None], control)
        self.calls += len(controls)
        q = np.degrees(state[:, :, 1])  # FULLPHYSICS state: time, qpos, qvel, ...
        return np.concatenate([np.full((len(controls), 1), initial_deg), q], axis=1)

    def predict(self, params: ServoParams, log: ServoLog, delay_s: float) -> np.ndarray:
        """Simulated position at the log's times, deg."""
        return self._at_log_times(self.simulate([params], [self.controls(log, delay_s)], log.measured_deg[0])[0], log)

    def _at_log_times(self, q: np.ndarray, log: ServoLog) -> np.ndarray:
        t = np.arange(len(q)) * self.timestep_s
        return np.interp(log.time_s - log.time_s[0], t, q)


def simulate_log(params: ServoParams, delay_s: float, time_s, commanded_deg, load_inertia_kgm2: float,
                 initial_deg: float = 0.0, timestep_s: float = RIG_TIMESTEP_S,
                 noise_deg: float = 0.0, quantum_deg: float = 0.0, seed: int = 0) -> ServoLog:
    """The log a servo with `params` and `delay_s` would give on the rig for the commands
    (times in s, commands in deg), with Gaussian noise (deg) and rounding to `quantum_deg`."""
    time_s = np.asarray(time_s, dtype=float)
    commanded = np.asarray(commanded_deg, dtype=float)
    rig = ServoRig(load_inertia_kgm2, timestep_s)
    log = ServoLog(time_s, commanded, np.full(len(time_s), float(initial_deg)))
    measured = rig.predict(params, log, delay_s)
    rng = np.random.default_rng(seed)
    if noise_deg:
        measured = measured + rng.normal(0.0, noise_deg, len(measured))
    if quantum_deg:
        measured = np.round(measured / quantum_deg) * quantum_deg
    return ServoLog(time_s, commanded, measured, source="simulated")


def excitation(period_s: float = 0.005, centre_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Test signal: (times s, commands deg) of steps of 2, 5, 15 and 40 deg each way, each held
    0.25 s, then a 2-deg chirp from 1 to 12 Hz over 2.5 s; about 7 s, all about `centre_deg`."""
    hold = int(round(0.25 / period_s))
    levels = []
    for amplitude in (2.0, 5.0, 15.0, 40.0):
        levels += [amplitude, 0.0, -amplitude, 0.0]
    steps = np.repeat(np.array([0.0] + levels), hold)
    duration, f0, f1 = 2.5, 1.0, 12.0
    t_chirp = np.arange(int(round(duration / period_s))) * period_s
    chirp = 2.0 * np.sin(2 * np.pi * (f0 * t_chirp + (f1 - f0) * t_chirp**2 / (2 * duration)))
    cmd = np.concatenate([steps, chirp, np.zeros(hold)]) + centre_deg
    return np.arange(len(cmd)) * period_s, cmd


# ---------------------------------------------------------------- fitting


#: Bounds of the fitted values: kp N*m/rad, kv N*m*s/rad, armature kg*m^2, friction loss N*m.
_LOW = np.array([0.5, 1e-3, 1e-6, 1e-5])
_HIGH = np.array([500.0, 5.0, 0.05, 1.0])


def _vector(params: ServoParams) -> np.ndarray:
    values = np.clip([getattr(params, f) for f in FIT_FIELDS], _LOW * 1.01, _HIGH / 1.01)
    return np.log(values)


def _params(x: np.ndarray, base: ServoParams) -> ServoParams:
    return replace(base, **{f: float(v) for f, v in zip(FIT_FIELDS, np.exp(x[: len(FIT_FIELDS)]))})


class _Fit:
    """Residuals of one log on the rig: simulated minus measured position, deg."""

    def __init__(self, rig: ServoRig, log: ServoLog, start: ServoParams):
        self.rig, self.log, self.start = rig, log, start

    def residual(self, params: ServoParams, delay_s: float) -> np.ndarray:
        return self.rig.predict(params, self.log, delay_s) - self.log.measured_deg

    def least_squares(self, params: ServoParams, delay_s: float, tolerance: float = 1e-10):
        """Fit the four servo values (in log space, so they stay positive) at a fixed delay."""

        def residual(x):
            return self.residual(_params(x, self.start), delay_s)

        fit = least_squares(residual, _vector(params), bounds=(np.log(_LOW), np.log(_HIGH)), diff_step=1e-4,
                            x_scale="jac", ftol=tolerance, xtol=tolerance, gtol=tolerance, max_nfev=160)
        return _params(fit.x, self.start), fit


def onset_delay(log: ServoLog, min_step_deg: float = 10.0) -> float:
    """A first guess of the delay, s, without a model: over the commanded steps of at least
    `min_step_deg`, the shortest time from the step to the first sample that has moved a tenth of
    a degree (plus 5 noise sigmas) towards it, less one sampling interval."""
    cmd, meas, t = log.commanded_deg, log.measured_deg, log.time_s
    noise = float(np.median(np.abs(np.diff(meas, 2)))) / 0.6745 / math.sqrt(6) if len(meas) > 2 else 0.0
    threshold = 0.1 + 5 * noise
    latencies = []
    for i in np.flatnonzero(np.abs(np.diff(cmd)) >= min_step_deg) + 1:
        direction = math.copysign(1.0, cmd[i] - cmd[i - 1])
        moved = np.flatnonzero(direction * (meas[i:] - meas[i - 1]) > threshold)
        if len(moved):
            latencies.append(t[i + moved[0]] - t[i])
    if not latencies:
        return 0.010
    interval = float(np.median(np.diff(t)))
    return max(0.0, min(latencies) - interval)


def fit_servo(log: ServoLog, load_inertia_kgm2: float, start: ServoParams | None = None,
              max_delay_s: float = DEFAULT_MAX_DELAY_S, timestep_s: float = RIG_TIMESTEP_S) -> SysidResult:
    """Fit kp, kv, armature, friction loss and delay to a log (see the module docstring):
    1. a first delay from the step onsets (`onset_delay`), rounded to the 1 ms grid; least
       squares over the four servo values at that delay, from `start` (ServoParams' defaults);
    2. a descent over the grid: least squares again at the delays either side (warm-started),
       moving to the better one until a delay fits better than both its neighbours;
    3. least squares at that delay with tight tolerances."""
    check_log(log)
    if not 0.0 < load_inertia_kgm2 <= 1.0:
        raise InputError(f"load_inertia: {load_inertia_kgm2} kg*m^2 is outside the allowed range (0, 1]")
    start = start or ServoParams()
    rig = ServoRig(load_inertia_kgm2, timestep_s)
    fit = _Fit(rig, log, start)
    step = 0.001
    grid = np.arange(int(round(max_delay_s / step)) + 1) * step
    k = int(np.argmin(np.abs(grid - min(onset_delay(log), max_delay_s))))
    profile = {}  # grid index -> (cost, params): the four values fitted at that delay

    def at(i: int, warm: ServoParams):
        if i not in profile:
            p, lsq = fit.least_squares(warm, float(grid[i]), tolerance=1e-5)
            profile[i] = (float(np.sum(lsq.fun**2)), p)
        return profile[i]

    # The delay: a 1-D descent over the whole-millisecond grid from the onset guess, with the four
    # servo values re-fitted (warm-started) at every delay tried; stops at a delay better than both
    # neighbours.
    at(k, start)
    while True:
        cost, p = profile[k]
        neighbours = [i for i in (k - 1, k + 1) if 0 <= i < len(grid)]
        for i in neighbours:
            at(i, p)
        best = min(neighbours, key=lambda i: profile[i][0])
        if profile[best][0] >= cost:
            break
        k = best
    delay = float(grid[k])
    params, lsq = fit.least_squares(profile[k][1], delay)
    residual = fit.residual(params, delay)
    rms = float(np.sqrt(np.mean(residual**2)))
    sigma = {}
    jac = lsq.jac[:, : len(FIT_FIELDS)]
    dof = max(len(residual) - jac.shape[1], 1)
    try:  # the Jacobian is in log(value): its standard errors are relative errors
        cov = np.linalg.pinv(jac.T @ jac) * float(residual @ residual) / dof
        sigma = {f: float(np.sqrt(max(cov[i, i], 0.0))) for i, f in enumerate(FIT_FIELDS)}
    except np.linalg.LinAlgError:
        pass
    return SysidResult(params=params, delay_s=delay, rms_deg=rms, load_inertia_kgm2=load_inertia_kgm2,
                       samples=len(log.time_s), relative_sigma=sigma, evaluations=rig.calls)


# ---------------------------------------------------------------- files


def check_log(log: ServoLog, where: str = "log") -> None:
    """InputError unless the log has enough increasing, finite samples."""
    n = len(log.time_s)
    if n < 20:
        raise InputError(f"{where}: {n} samples; need at least 20 (a step or chirp response)")
    for name in ("time_s", "commanded_deg", "measured_deg"):
        if not np.isfinite(getattr(log, name)).all():
            raise InputError(f"{where}: column {name} has a value that is not a finite number")
    dt = np.diff(log.time_s)
    if (dt <= 0).any():
        k = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"{where}: time_s must increase; row {k + 1} ({log.time_s[k]}) is not after the one before")
    if log.time_s[-1] - log.time_s[0] > 600.0:
        raise InputError(f"{where}: spans {log.time_s[-1] - log.time_s[0]:.0f} s; the allowed range is up to 600 s")
    if np.ptp(log.commanded_deg) < 0.5:
        raise InputError(f"{where}: commanded_deg moves by less than 0.5 deg: nothing to identify")


def read_log(path: str | Path, joint: str | None = None) -> ServoLog:
    """Read a servo log (format in the module docstring); `joint` picks one servo of a play log."""
    path = Path(path)
    where = f"log '{path}'"
    text = read_user_file(path, "log")
    reader = csv.DictReader(io.StringIO(text))
    need = {"time_s", "commanded_deg", "measured_deg"}
    columns = set(reader.fieldnames or [])
    if not need <= columns:
        raise InputError(f"{where}: needs columns time_s, commanded_deg, measured_deg (has {', '.join(sorted(columns))})")
    rows = list(reader)
    if "joint" in columns:
        joints = list(dict.fromkeys(r["joint"] for r in rows))
        if joint is None and len(joints) > 1:
            raise InputError(f"{where}: holds {len(joints)} servos; pick one with --joint ({', '.join(joints)})")
        if joint is not None:
            if joint not in joints:
                raise InputError(f"joint: '{joint}' is not in {where} (it has {', '.join(joints)})")
            rows = [r for r in rows if r["joint"] == joint]
    elif joint is not None:
        raise InputError(f"joint: {where} has no joint column; leave --joint out")
    if "phase" in columns:  # a play log: the pose read (free command) is not a response
        rows = [r for r in rows if r["phase"] != "pose"]
    try:
        values = np.array([[float(r["time_s"]), float(r["commanded_deg"]), float(r["measured_deg"])] for r in rows])
    except (TypeError, ValueError):
        raise InputError(f"{where}: time_s, commanded_deg and measured_deg must be numbers on every row") from None
    values = values.reshape(-1, 3)
    log = ServoLog(values[:, 0], values[:, 1], values[:, 2], source=str(path))
    check_log(log, where)
    return log


def write_log(path: str | Path, log: ServoLog) -> Path:
    path = Path(path)
    lines = ["time_s,commanded_deg,measured_deg"]
    lines += [f"{t:.6f},{c:.4f},{m:.4f}" for t, c, m in zip(log.time_s, log.commanded_deg, log.measured_deg)]
    path.write_text("\n".join(lines) + "\n")
    return path


def servo_toml(result: SysidResult) -> str:
    """servo.toml text: [servo] with the ServoParams field names and delay_s, [fit] for the record."""
    p = result.params
    lines = ["# Servo model identified by `gaitopt sysid` (gaitopt.hardware.sysid); read by",
             "# gaitopt.hardware.sysid.load_servo_override. Fields are ServoParams names.",
             "[servo]"]
    for name in FIT_FIELDS:
        lines.append(f"{name} = {getattr(p, name):.6g}")
    lines.append(f"delay_s = {result.delay_s:.4f}")
    lines += ["", "[fit]",
              f"rms_deg = {result.rms_deg:.4f}",
              f"samples = {result.samples}",
              f"load_inertia_kgm2 = {result.load_inertia_kgm2:.6g}",
              f"torque_limit_nm = {p.torque_limit_nm:.6g}  # fixed, not fitted",
              ]
    for name, s in result.relative_sigma.items():
        lines.append(f"relative_sigma_{name} = {s:.3g}")
    return "\n".join(lines) + "\n"


def write_servo_toml(path: str | Path, result: SysidResult) -> Path:
    path = Path(path)
    try:
        path.write_text(servo_toml(result))
    except OSError as exc:
        raise InputError(f"output: cannot write '{path}': {exc.strerror}") from None
    return path


def load_servo_override(path: str | Path) -> tuple[ServoParams, float]:
    """Read servo.toml: (ServoParams with the given fields over the defaults, delay_s).

    Table [servo] with any of kp_nm_per_rad, kv_nms_per_rad, armature_kgm2, frictionloss_nm
    and delay_s; fields left out keep ServoParams' defaults (delay 0). Table [fit] is ignored.
    Every value is checked against OVERRIDE_RANGES; a bad one is a one-line InputError.
    """
    path = Path(path)
    data = read_user_toml(path, "servo")
    unknown = set(data) - {"servo", "fit"}
    if unknown:
        raise InputError(f"servo: '{path}' has unknown table '{sorted(unknown)[0]}' (allowed: servo, fit)")
    table = data.get("servo")
    if not isinstance(table, dict):
        raise InputError(f"servo: '{path}' needs a [servo] table")
    unknown = set(table) - set(OVERRIDE_RANGES)
    if unknown:
        raise InputError(f"servo: unknown field servo.{sorted(unknown)[0]} in '{path}' "
                         f"(allowed: {', '.join(OVERRIDE_RANGES)})")
    values = {name: check_number(f"servo '{path}': servo.{name}", value, *OVERRIDE_RANGES[name])
              for name, value in table.items()}
    delay = values.pop("delay_s", 0.0)
    return replace(ServoParams(), **values), delay


def result_table(result: SysidResult, truth: ServoParams | None = None, true_delay_s: float | None = None) -> str:
    """Plain-text table of the identified values (and the true ones, when known)."""
    rows = [(f, getattr(result.params, f), None if truth is None else getattr(truth, f)) for f in FIT_FIELDS]
    rows.append(("delay_s", result.delay_s, true_delay_s))
    out = [f"{'parameter':18s} {'identified':>12s}" + ("" if truth is None else f" {'true':>12s} {'error':>8s}")]
    for name, got, true in rows:
        line = f"{name:18s} {got:12.5g}"
        if true is not None:
            line += f" {true:12.5g} {100 * (got - true) / true:+7.1f}%"
        out.append(line)
    out.append(f"rms residual {result.rms_deg:.4f} deg over {result.samples} samples, {result.evaluations} simulations")
    return "\n".join(out)


__all__ = [
    "ServoLog", "ServoRig", "SysidResult", "excitation", "fit_servo", "load_servo_override", "read_log",
    "result_table", "servo_toml", "simulate_log", "write_log", "write_servo_toml",
]
