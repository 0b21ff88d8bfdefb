"""Energy and naturalness of a walk (simulation.energy): known motions give known numbers."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.robot import load_model
from gaitopt.robot.parameters import ServoParams, toed_foot
from gaitopt.simulation import energy, walk_metrics
from gaitopt.simulation.metrics import MIN_AIR_S
from gaitopt.simulation.trajectory import CONTACT_FORCE_N

G = 9.81  # m/s^2, MuJoCo's default gravity


# -- a servo lifting a known mass ----------------------------------------------------------------
def _arm_xml(s: ServoParams, mass_kg: float, arm_m: float) -> str:
    """One servo (the walk model's DC-servo: clipped position loop, back-EMF damping, armature, friction)
    turning a light arm about y with a point mass at its end, hanging straight down at angle 0."""
    return f"""
<mujoco>
  <option timestep="0.001" integrator="RK4"/>
  <worldbody>
    <body name="arm">
      <joint name="servo" type="hinge" axis="0 -1 0" damping="{s.kv_nms_per_rad}" armature="{s.armature_kgm2}"
             frictionloss="{s.frictionloss_nm}"/>
      <geom type="capsule" fromto="0 0 0 0 0 -{arm_m}" size="0.004" mass="0.001"/>
      <body pos="0 0 -{arm_m}"><geom type="sphere" size="0.01" mass="{mass_kg}"/><site name="load"/></body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo" joint="servo" kp="{s.kp_nm_per_rad}" forcelimited="true"
              forcerange="-{s.torque_limit_nm} {s.torque_limit_nm}"/>
  </actuator>
  <sensor><actuatorfrc name="torque" actuator="servo"/></sensor>
</mujoco>"""


def _record(model, data, ctrl_rows):
    """qpos and sensordata as the walk's batch records them: row 0 after the reset's forward pass, then
    one row after every mj_step (sensordata from the step's start); and the site heights, m."""
    mujoco.mj_forward(model, data)
    qpos, sens, height = [data.qpos.copy()], [data.sensordata.copy()], [data.site_xpos[0, 2]]
    for c in ctrl_rows:
        data.ctrl[:] = c
        mujoco.mj_step(model, data)
        qpos.append(data.qpos.copy())
        sens.append(data.sensordata.copy())
        height.append(data.site_xpos[0, 2])
    return np.array(qpos), np.array(sens), np.array(height)


def _arm_motion(s, mass_kg, arm_m, ctrl_deg):
    model = mujoco.MjModel.from_xml_string(_arm_xml(s, mass_kg, arm_m))
    data = mujoco.MjData(model)
    ctrl = np.radians(np.asarray(ctrl_deg))[:, None]
    qpos, sens, height = _record(model, data, ctrl)
    ctrl_rows = np.vstack([ctrl, ctrl[-1:]])
    torque, velocity = energy.servo_motion(qpos, ctrl_rows, sens, model.opt.timestep, [s.kv_nms_per_rad],
                                           [s.torque_limit_nm])
    return model, qpos, sens, height, torque, velocity


def test_a_servo_lifting_a_known_mass_does_m_g_h_of_work():
    """0.8 kg lifted on a 0.1 m arm from hanging to level in 2 s: positive work = m g h + friction, within 2 %."""
    s = ServoParams()
    mass, arm = 0.8, 0.1
    t = np.arange(3000) * 0.001
    ctrl_deg = 90.0 * np.clip(t / 2.0, 0.0, 1.0)  # a ramp, then held level
    model, qpos, sens, height, torque, velocity = _arm_motion(s, mass, arm, ctrl_deg)
    dt = model.opt.timestep
    lift_j = (mass + 0.0005) * G * (height[-1] - height[0])  # the load, and half the arm's 1 g
    friction_j = s.frictionloss_nm * np.abs(np.diff(qpos[:, 0])).sum()
    work = energy.positive_work_j(torque, velocity, dt).sum()
    assert height[-1] - height[0] > 0.95 * arm  # it got there (the loop holds the load 2.3 deg low)
    assert work == pytest.approx(lift_j + friction_j, rel=0.02)
    assert work == pytest.approx(lift_j, rel=0.05)
    # The back-EMF term matters: the actuator's force alone would count the motor's own braking as work.
    naive = np.maximum(sens[1:, 0] * velocity[:, 0], 0.0).sum() * dt
    assert naive > 1.2 * lift_j


def test_holding_a_mass_still_costs_its_copper_loss_and_no_work():
    """A level arm held for 1 s: copper loss (m g L / k_t)^2 R t within 2 %, and no mechanical work."""
    s = ServoParams()
    mass, arm = 0.8, 0.1
    # Start at the held angle so the hold is static from the first step.
    model = mujoco.MjModel.from_xml_string(_arm_xml(s, mass, arm))
    data = mujoco.MjData(model)
    data.qpos[0] = math.radians(90.0) - (mass * G * arm) / s.kp_nm_per_rad  # where the loop balances the load
    ctrl = np.full((1000, 1), math.radians(90.0))
    qpos, sens, _ = _record(model, data, ctrl)
    torque, velocity = energy.servo_motion(qpos, np.vstack([ctrl, ctrl[-1:]]), sens, 0.001, [s.kv_nms_per_rad],
                                           [s.torque_limit_nm])
    held_nm = (mass + 0.0005) * G * arm * math.cos(math.radians(90.0) - qpos[-1, 0])
    expected = (held_nm / s.torque_constant_nm_per_a) ** 2 * s.winding_resistance_ohm * 1.0
    assert energy.copper_loss_j(torque, 0.001, s.torque_constant_nm_per_a, s.winding_resistance_ohm).sum() == \
        pytest.approx(expected, rel=0.02)
    assert energy.positive_work_j(torque, velocity, 0.001).sum() < 1e-3 * expected
    # The electrical figures are the datasheet's: stall torque at stall current, and kt^2 / R the back-EMF slope.
    assert s.torque_constant_nm_per_a * s.stall_current_a == pytest.approx(s.torque_limit_nm)
    assert s.supply_voltage_v / s.winding_resistance_ohm == pytest.approx(s.stall_current_a)
    assert s.torque_constant_nm_per_a ** 2 / s.winding_resistance_ohm == pytest.approx(s.kv_nms_per_rad, rel=1e-9)


def test_the_robot_rising_from_a_crouch_does_the_work_of_lifting_its_mass(toed_sim):
    """Knees bent 60 deg and straightened: the servos' positive work over the rise = M g dz_CoM + friction."""
    sim = toed_sim
    t = sim.step_times()
    deep = np.array([0, 30, 60, 30, 0] * 2, dtype=float)  # per leg: hip roll, hip, knee, ankle pitch, ankle roll

    def smooth(u):
        u = np.clip(u, 0.0, 1.0)
        return 3 * u * u - 2 * u**3

    traj = sim.simulate(sim.hold_controls((smooth(t - 0.5) - smooth(t - 2.5))[:, None] * deep))
    i0, i1 = traj.index_at(2.4), traj.index_at(3.7)  # still in the crouch, and standing again
    rise_j = traj.total_mass_kg * G * (traj.com_m[i1, 2] - traj.com_m[i0, 2])
    angle = traj.qpos[:, traj.index.actuator_qpos]
    friction_j = ServoParams().frictionloss_nm * np.abs(np.diff(angle, axis=0))[i0:i1].sum()
    work = np.maximum(traj.servo_power_w[i0:i1], 0.0).sum() * traj.dt_s
    assert rise_j > 0.15  # about 14 mm of CoM for 1.5 kg
    assert work == pytest.approx(rise_j + friction_j, rel=0.05)
    m = walk_metrics(traj)
    assert m["electrical_j"] > m["work_j"] >= work


def test_servo_torque_rows_pair_the_force_with_the_step_it_acted_over(toed_sim):
    """Row k of the servo torque: the position loop's force at row k (command k, angle k), less half a step of
    kp * dq, less the back-EMF slope times the step's mean velocity."""
    traj = toed_sim.walk(DEFAULT_GAIT)
    idx = traj.index
    q = traj.qpos[:, idx.actuator_qpos]
    k = np.arange(1000, 1010)
    force = np.clip(idx.kp_nm_per_rad * (traj.ctrl[k] - q[k]), -idx.torque_limit_nm, idx.torque_limit_nm)
    step = q[k + 1] - q[k]
    expected = force - 0.5 * idx.kp_nm_per_rad * step - idx.damping_nms_per_rad * step / traj.dt_s
    assert np.allclose(traj.servo_torque_nm[k], expected, atol=1e-6)


# -- cost of transport ---------------------------------------------------------------------------
def test_cost_of_transport_of_a_known_case():
    assert energy.cost_of_transport(1.5 * G * 2.0, 1.5, 1.0) == pytest.approx(2.0)
    assert energy.cost_of_transport(30.0, 1.5, 0.1) == pytest.approx(30.0 / (1.5 * G * 0.1))
    assert energy.cost_of_transport(1.0, 1.5, 0.0) == math.inf
    assert energy.cost_of_transport(1.0, 1.5, -0.02) == math.inf


def test_walk_metrics_report_energy_consistently(toed_sim, flat_sim):
    for sim in (toed_sim, flat_sim):
        m = walk_metrics(sim.walk(DEFAULT_GAIT))
        assert m["forward_mm"] > 0 and m["work_j"] > 0
        assert m["cost_of_transport"] == pytest.approx(
            m["electrical_j"] / (sim.total_mass_kg * G * m["forward_mm"] * 1e-3))
        assert m["mechanical_cost_of_transport"] < m["cost_of_transport"]
        for key in ("rollover_share", "heel_strike_share", "toe_off_share", "com_vertical_sine_r2"):
            assert key in m
    assert m["toe_spring_stored_j"] == 0.0 and m["toe_spring_returned_j"] == 0.0  # the flat foot has no springs


# -- toe springs ---------------------------------------------------------------------------------
def test_toe_spring_energy_is_half_k_theta_squared_as_mujoco_counts_it(toed_sim):
    """Every toe joint bent 10 deg and back: the springs store and return 1/2 k theta^2 each, the paper's
    0.52 and 0.26 N*mm/deg; the total matches MuJoCo's own spring potential."""
    hold = toed_sim.simulate(toed_sim.hold_controls())
    theta = math.radians(10.0)
    qpos = hold.qpos.copy()
    rows = len(qpos)
    profile = np.zeros(rows)
    profile[rows // 3 : 2 * rows // 3] = theta
    qpos[:, hold.index.toe_qpos.ravel()] = profile[:, None]
    traj = dataclasses.replace(hold, qpos=qpos)
    # by hand: per foot, a big toe (2 joints) at 0.52 and four lesser toes (8 joints) at 0.26 N*mm/deg
    big, lesser = 0.52e-3 * 180 / math.pi, 0.26e-3 * 180 / math.pi  # N*m/rad
    per_foot = 0.5 * theta**2 * (2 * big + 8 * lesser)
    assert traj.toe_spring_energy_j[rows // 2].sum() == pytest.approx(2 * per_foot, rel=1e-9)
    stored, returned = energy.stored_returned_j(traj.toe_spring_energy_j)
    assert stored == pytest.approx(2 * per_foot) and returned == pytest.approx(2 * per_foot)
    # MuJoCo's potential energy of the bent toes (gravity off): the springs' alone.
    model = load_model("toed")
    model.opt.gravity[:] = 0
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[rows // 2]
    mujoco.mj_forward(model, data)
    assert data.energy[0] == pytest.approx(2 * per_foot, rel=1e-6)
    # the trajectory's stiffness is the model's
    toe_dofs = [j for j in range(model.njnt) if "_toe" in model.joint(j).name]
    assert np.allclose(np.sort(traj.toe_stiffness_nm_per_rad.ravel()), np.sort(model.jnt_stiffness[toe_dofs]))


def test_spring_energy_function_and_its_cycle():
    k = np.array([2.0, 0.5])  # N*m/rad
    angle = np.array([[0.0, 0.0], [0.1, -0.2], [0.0, 0.1]])
    e = energy.spring_energy_j(k, angle)
    assert np.allclose(e[1], [0.01, 0.01]) and np.allclose(e[2], [0.0, 0.0025])
    stored, returned = energy.stored_returned_j(e)
    assert stored == pytest.approx(0.02) and returned == pytest.approx(0.0175)


# -- roll-over ------------------------------------------------------------------------------------
ROCK_S = 3.0


def _foot_rig_xml(foot) -> str:
    """A rigid sole of the robot foot's outline on a floor, its mass at the ankle point (where a leg loads it),
    moved through slides x, z and a pitch hinge by stiff position actuators, with the walk model's contact
    and sole sensors."""
    back, length, half_w, hz = foot.ankle_from_heel_back_m, foot.length_m, foot.width_m / 2, foot.sole_thickness_m / 2
    return f"""
<mujoco>
  <option timestep="0.001" integrator="RK4" cone="elliptic" impratio="10"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.05"/>
    <body name="foot">
      <joint name="x" type="slide" axis="1 0 0" armature="0.5" damping="100"/>
      <joint name="z" type="slide" axis="0 0 1" armature="0.5" damping="100"/>
      <joint name="pitch" type="hinge" axis="0 1 0" armature="0.1" damping="28"/>
      <inertial pos="0 0 {hz}" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
      <geom name="sole" type="box" pos="{-back + length / 2} 0 {hz}" size="{length / 2} {half_w} {hz}" density="0"/>
      <site name="sole" pos="0 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="x" kp="4000"/><position joint="z" kp="4000"/><position joint="pitch" kp="2000"/>
  </actuator>
  <sensor>
    <contact name="contact" subtree1="foot" geom2="floor" data="found force pos" num="1" reduce="netforce"/>
    <framepos name="pos" objtype="site" objname="sole"/>
    <framexaxis name="xaxis" objtype="site" objname="sole"/>
  </sensor>
</mujoco>"""


def _rock_pose(t, foot, rock_deg: float, press_m=0.001, lift_m=0.01):
    """(x, z, pitch) of the foot's origin at time t: lands on the heel tilted `rock_deg` toe-up, rolls over the
    heel to flat, over the toe to `rock_deg` heel-up, lifts off; rock_deg = 0: a flat stance."""
    back, front = foot.ankle_from_heel_back_m, foot.length_m - foot.ankle_from_heel_back_m
    beta0 = math.radians(rock_deg)
    if t < 0.5:  # descend onto the heel edge (toe up)
        beta, z_edge = -beta0, lift_m + (-press_m - lift_m) * t / 0.5
    elif t < ROCK_S - 0.5:
        u = (t - 0.5) / (ROCK_S - 1.0)
        beta, z_edge = beta0 * (2 * u - 1), -press_m
    else:  # lift off the toe edge
        beta, z_edge = beta0, -press_m + (lift_m + press_m) * (t - ROCK_S + 0.5) / 0.5
    if beta <= 0:  # on the heel edge at world x = 0
        return back * math.cos(beta), z_edge - back * math.sin(beta), beta
    toe_x = back + front
    return toe_x - front * math.cos(beta), z_edge + front * math.sin(beta), beta


def _rollover(rock_deg: float) -> dict:
    foot = toed_foot()
    model = mujoco.MjModel.from_xml_string(_foot_rig_xml(foot))
    data = mujoco.MjData(model)
    start = _rock_pose(0.0, foot, rock_deg)
    data.qpos[:] = start
    steps = int((ROCK_S + 0.3) / model.opt.timestep)
    ctrl = np.array([_rock_pose(min(k * model.opt.timestep, ROCK_S), foot, rock_deg) for k in range(steps)])
    _, sens, _ = _record(model, data, ctrl)
    contact = sens[:, 0:7]
    force = np.abs(contact[:, 3])
    touching = force > CONTACT_FORCE_N
    along = np.where(touching, energy.cop_along_foot_m(contact[:, 4:6], sens[:, 7:10], sens[:, 10:13],
                                                       foot.ankle_from_heel_back_m), np.nan)
    air = round(MIN_AIR_S / model.opt.timestep)
    stances = energy.stance_phases(touching, air)
    assert len(stances) == 1
    ends = energy.stance_ends_m(along, force, stances, round(energy.ROLLOVER_WINDOW_S / model.opt.timestep))
    return energy.rollover_summary(ends, foot.length_m)


def test_a_foot_rocked_from_heel_to_toe_rolls_over_its_whole_length():
    r = _rollover(20.0)
    assert r["rollover_share"] == pytest.approx(1.0, abs=0.05)
    assert r["heel_strike_share"] == 1.0 and r["toe_off_share"] == 1.0 and r["rollover_stances"] == 1


def test_a_flat_stance_does_not_roll_over():
    """Landed, held and lifted flat: the CoP stays within a tenth of the foot (a flat plate's load is shared by its
    corners as the contact model likes: it drifts a few mm between landing and lift-off, 6 % here)."""
    r = _rollover(0.0)
    assert abs(r["rollover_share"]) < 0.1
    assert r["heel_strike_share"] == 0.0 and r["toe_off_share"] == 0.0


def test_stances_count_only_between_a_landing_and_a_lift_off():
    contact = np.array([1] * 10 + [0] * 6 + [1] * 8 + [0] * 2 + [1] * 5 + [0] * 7 + [1] * 4, dtype=bool)
    # the first run began standing and the last never lifted; the 2-row gap is chatter, not a lift-off
    assert energy.stance_phases(contact, 5) == [slice(16, 31)]


# -- CoM height against a sinusoid ---------------------------------------------------------------
def test_sine_fit_is_exact_on_a_sinusoid_and_low_on_noise():
    t = np.arange(0.3, 3.3, 0.001)
    f = 2.0 / 1.2  # Hz: two steps a 1.2 s cycle
    y = 0.22 + 0.004 * t + 0.002 * np.sin(2 * np.pi * f * t + 0.7)  # m: a sinusoid on a slow drift
    r2, amp = energy.sine_fit(t, y, f)
    assert r2 == pytest.approx(1.0, abs=1e-9) and amp == pytest.approx(0.002, rel=1e-6)
    noise = 0.22 + 0.002 * np.random.default_rng(0).standard_normal(len(t))
    assert energy.sine_fit(t, noise, f)[0] < 0.01
    # a sinusoid at another frequency is not the step's
    assert energy.sine_fit(t, 0.22 + 0.002 * np.sin(2 * np.pi * 3.1 * f * t), f)[0] < 0.05
    assert energy.sine_fit(t, 0.22 + 0.01 * t, f)[0] == 0.0  # a straight line has no sinusoid in it
