"""A straight ZMP walk of the KHR-3HV planned with placo, joints solved at the servo frame rate.

The conventional method the paper compares itself with, built from the field's own tool:

1. footsteps: placo's repetitive footstep planner, `steps` steps of `step_length_mm`, left foot first;
2. CoM: placo's walk pattern generator, a linear inverted pendulum (LIPM) at `com_height_mm` whose
   ZMP is kept `zmp_margin_mm` inside the support polygon (one foot's rigid plate in single
   support, the hull of both in double support), previewed over the whole walk;
3. joints: placo's whole-body kinematics solver on the robot's URDF (robot.urdf) tracks the feet
   (swing foot raised `foot_lift_mm`), the CoM and an upright trunk, one frame every
   `FRAME_S` = 20 ms (a KHR-3HV controller's frame), with the joint and servo-speed limits as
   constraints; arms, head and toes are held at the walk's fixed pose.

Frames and units: the plan's world is MuJoCo's at the `home` keyframe (x forward, y left, z up,
soles on z = 0), so planned ZMP and measured CoP compare directly; lengths in m inside, mm in the
names that say so; angles in deg in `joints_deg`.

The time line of the 4.8 s walk (commands.py turns it into servo commands), as the paper's schedule:
crouch from the straight `home` pose to the plan's first pose on [0, 0.3] s, the plan from 0.3 s,
ending by 3.3 s when it can (`WALK_END_S`), stand straight again over 0.3 s, then stand still
until 4.8 s. With `steps = 0` the walk takes as many steps as fit in that window.

Why these defaults (`ZmpParams`): the cycle is the paper's 1.2 s (so the Eq. 1 fit of the walk is a
design of the paper's space); a step of 30 mm is a quarter of the 123 mm foot (the trig gaits of
this robot move 35-180 mm in 4.8 s); the CoM at 215 mm is 15 mm below standing (about 50 deg of
knee: far from the straight-knee singularity the IK cannot leave, within the 1.373 N*m servos); a
20 mm foot lift is what a 130 mm leg can give at that height (small-humanoid engines lift 35-60 mm
with legs twice as long); the ZMP margin of 10 mm keeps the ZMP 10 mm inside a 78 mm wide sole;
20 % double support is the field's usual share (working small-humanoid engines use 0-20 % of the cycle).
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np
from scipy.spatial import ConvexHull

from ..errors import InputError, check_number
from ..gait.functions import LEG_COMMAND_NAMES
from ..robot.mjcf import fixed_pose_deg
from ..robot.model import load_model, robot_params as default_robot_params
from ..robot.parameters import SIDES, RobotParams, servo_joint_names
from ..robot.urdf import FOOT_FRAMES, support_rectangle_m, urdf_xml
from ._placo import require_placo

#: Servo frame period: the joints are solved once per frame, s.
FRAME_S = 0.02
#: Plan start in the walk (the end of the crouch from `home`), s: the paper's first via point.
START_S = 0.3
#: Latest end of the plan when `steps` is 0 (as many steps as fit), s: the paper's last via point.
WALK_END_S = 3.3
#: Latest end of the plan for an explicit `steps`, s (the rise still ends 0.9 s before 4.8 s).
LATEST_END_S = 3.6
#: Double support at the walk's start and end, s (the CoM moves over the first support).
START_END_DOUBLE_SUPPORT_S = 0.2
#: Time steps of the pattern generator per single support (its own discretisation, not the frames).
PLAN_TIMESTEPS_PER_SUPPORT = 12
#: IK iterations per frame (each a QP step of the whole body).
IK_ITERATIONS = 2
#: placo's footstep planner counts two feet as overlapping when their rectangles, each grown by
#: 10 mm (a fixed margin in its code), touch, and then shortens the step to nothing; the KHR-3HV's
#: soles are 9.4 mm apart. So the planning rectangle is narrowed until the grown rectangles clear:
#: the feet spacing less this, m (67 mm of the 78 mm sole; conservative, the ZMP stays nearer the
#: sole's middle).
PLANNER_OVERLAP_MARGIN_M = 0.0205
#: Leg pose the whole-body IK starts from, deg (hip pitch, knee pitch, ankle pitch, both legs): the crouch
#: the walk's CoM height needs, roughly. From straight legs (a singularity) placo's initial-pose solve
#: adds noise drawn from the C library's rand(), and in about 7 % of rand() states it settled on a wrong
#: branch (knee at its -5 deg stop, or a shallower crouch), so a walk depended on what ran before it.
IK_START_LEG_DEG = {"hip_pitch": 30.0, "knee_pitch": 60.0, "ankle_pitch": 30.0}
GRAVITY_M_S2 = 9.81
#: Seed of the C library's rand() before every plan: placo's initial-pose solve draws from it (see
#: IK_START_LEG_DEG), which moved a plan's joints by up to 1e-12 deg with what ran before it; seeded,
#: the same parameters give the same frames to the bit in any process (`gaitopt zmp` and zmp.space alike).
PLAN_RAND_SEED = 1


def _seed_c_rand(seed: int = PLAN_RAND_SEED) -> None:
    """srand(seed) of the C library placo links against (nothing where ctypes cannot reach it)."""
    import ctypes

    try:
        ctypes.CDLL(None).srand(int(seed))
    except (OSError, AttributeError, TypeError):  # no C library by that name (Windows): plans stay as placo makes them
        pass


@dataclass(frozen=True)
class ZmpParams:
    """The choices a user makes for a ZMP walk (see the module docstring for the defaults)."""

    #: Forward step length (each foot lands this far ahead of the other), mm.
    step_length_mm: float = 30.0
    #: Gait cycle (two steps), s.
    cycle_s: float = 1.2
    #: CoM height of the pendulum while walking, mm (standing straight: 229.6 mm).
    com_height_mm: float = 215.0
    #: Swing foot lift, mm.
    foot_lift_mm: float = 20.0
    #: ZMP margin inside the support polygon, mm.
    zmp_margin_mm: float = 10.0
    #: Share of each step in double support.
    double_support_share: float = 0.2
    #: Number of steps; 0: as many as fit in the walk.
    steps: int = 0
    #: Trunk pitch while walking, deg (forward positive).
    trunk_pitch_deg: float = 0.0

    #: Allowed range of each field (low, high), in its unit.
    RANGES = {
        "step_length_mm": (0.0, 60.0, "mm"), "cycle_s": (0.6, 2.4, "s"), "com_height_mm": (180.0, 225.0, "mm"),
        "foot_lift_mm": (0.0, 40.0, "mm"), "zmp_margin_mm": (0.0, 30.0, "mm"),
        "double_support_share": (0.05, 0.6, ""), "steps": (0, 20, ""), "trunk_pitch_deg": (-15.0, 30.0, "deg"),
    }

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            low, high, unit = self.RANGES[f.name]
            check_number(f.name, value, low, high, integer=f.name == "steps", unit=unit)

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return asdict(self)


@dataclass
class ZmpWalk:
    """A planned ZMP walk: servo frames every `FRAME_S` from `start_s` in the walk, and what placo planned."""

    params: ZmpParams
    foot: str
    #: Walk time of the plan's first frame, s.
    start_s: float
    #: Frame times from the plan's start, s (n,).
    times_s: np.ndarray
    #: The 17 servo joints in actuator order.
    joint_names: tuple
    #: Joint angles of every frame, deg (n, 17).
    joints_deg: np.ndarray
    #: Planned CoM (n, 3), m; the CoM the IK reached (n, 3), m.
    com_m: np.ndarray
    com_ik_m: np.ndarray
    #: Planned foot-frame positions (n, 2, 3), m: left, right.
    feet_m: np.ndarray
    #: Planned ZMP (n, 2), m, and its signed distance inside the planned support polygon (n,), mm.
    zmp_m: np.ndarray
    zmp_inside_mm: np.ndarray
    #: Whether each frame is in double support (n,).
    double_support: np.ndarray
    #: Support polygon of each frame, (k, 2) arrays, m.
    support_polygons: list
    #: Footsteps: (side, x m, y m), in order, the two initial feet first.
    footsteps: list
    #: Single-support intervals of the plan (start, end), s from the plan's start.
    single_supports: list
    #: Largest error of the IK's foot tasks over the walk, mm; and of its CoM task, mm.
    ik_foot_error_mm: float
    ik_com_error_mm: float
    #: The sole rectangle the planner used: length, width, mm.
    planning_foot_mm: tuple = field(default=(0.0, 0.0))
    #: Wall time of the plan (footsteps, pattern and IK), s.
    plan_s: float = 0.0

    @property
    def duration_s(self) -> float:
        """Length of the plan, s."""
        return float(self.times_s[-1])

    @property
    def end_s(self) -> float:
        """Walk time of the plan's last frame, s."""
        return self.start_s + self.duration_s

    @property
    def steps(self) -> int:
        """Steps taken (single supports)."""
        return len(self.single_supports)

    @property
    def leg_deg(self) -> np.ndarray:
        """The 10 leg joints of every frame, deg (n, 10), in gait.LEG_COMMAND_NAMES order."""
        columns = [self.joint_names.index(name) for name in LEG_COMMAND_NAMES]
        return self.joints_deg[:, columns]

    @property
    def planned_forward_mm(self) -> float:
        """Planned CoM travel along x from the first frame to the last, mm."""
        return float((self.com_m[-1, 0] - self.com_m[0, 0]) * 1e3)

    def summary(self) -> dict:
        """The plan's facts, for JSON (mm, deg, s)."""
        legs = self.leg_deg
        step_deg = np.abs(np.diff(self.joints_deg, axis=0)).max() if len(self.joints_deg) > 1 else 0.0
        return {
            "params": self.params.as_dict(), "foot": self.foot, "frame_s": FRAME_S, "start_s": self.start_s,
            "duration_s": self.duration_s, "end_s": self.end_s, "steps": self.steps, "frames": len(self.times_s),
            "planned_forward_mm": self.planned_forward_mm,
            "zmp_inside_min_mm": float(self.zmp_inside_mm.min()),
            "double_support_share": float(self.double_support.mean()),
            "ik_foot_error_mm": self.ik_foot_error_mm, "ik_com_error_mm": self.ik_com_error_mm,
            "leg_range_deg": {name: [float(legs[:, k].min()), float(legs[:, k].max())]
                              for k, name in enumerate(LEG_COMMAND_NAMES)},
            "largest_frame_step_deg": float(step_deg),
            "planning_foot_mm": list(self.planning_foot_mm),
            "footsteps_mm": [[side, x * 1e3, y * 1e3] for side, x, y in self.footsteps],
        }


def inside_distance_m(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distance of 2-D points inside the convex hull of `polygon` (positive inside), m."""
    hull = ConvexHull(np.asarray(polygon, dtype=float))
    normals, offsets = hull.equations[:, :2], hull.equations[:, 2]
    return -(np.atleast_2d(points) @ normals.T + offsets).max(axis=1)


@contextlib.contextmanager
def _quiet_stderr():
    """Silence placo's C++ warnings on stderr (frames this robot does not have: hip yaw, camera)."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _plan_duration_s(n_steps: int, single_s: float, double_s: float) -> float:
    return 2 * START_END_DOUBLE_SUPPORT_S + n_steps * single_s + (n_steps - 1) * double_s


def _home_feet_m(params: RobotParams, foot: str) -> dict:
    """Foot-frame positions in the `home` pose (MuJoCo's world), m: side -> (x, y)."""
    import mujoco

    model = load_model(foot, params=params, scene=False)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    rect = support_rectangle_m(params)
    out = {}
    for side in FOOT_FRAMES:
        site = model.site(f"{side}_sole").id
        out[side] = data.site_xpos[site, :2] + np.array([rect.centre_from_ankle_m, 0.0])
    return out


def plan_walk(zp: ZmpParams | None = None, foot: str = "toed", params: RobotParams | None = None) -> ZmpWalk:
    """Plan a straight ZMP walk with placo and solve its joints every 20 ms (see the module docstring)."""
    placo = require_placo()
    started = time.perf_counter()
    _seed_c_rand()
    zp = zp or ZmpParams()
    params = params or default_robot_params(foot)
    step_s = zp.cycle_s / 2.0
    single_s = step_s * (1.0 - zp.double_support_share)
    double_s = step_s * zp.double_support_share
    if zp.steps:
        n_steps = int(zp.steps)
        if START_S + _plan_duration_s(n_steps, single_s, double_s) > LATEST_END_S + 1e-9:
            fit = int((LATEST_END_S - START_S - 2 * START_END_DOUBLE_SUPPORT_S + double_s) // step_s)
            raise InputError(f"steps: {n_steps} steps of {step_s:g} s do not fit in the 4.8 s walk "
                             f"(at most {fit} at a cycle of {zp.cycle_s:g} s)")
    else:
        n_steps = int((WALK_END_S - START_S - 2 * START_END_DOUBLE_SUPPORT_S + double_s + 1e-9) // step_s)
        if n_steps < 1:
            raise InputError(f"cycle_s: {zp.cycle_s:g} s leaves no whole step in the walk")

    rect = support_rectangle_m(params)
    feet = _home_feet_m(params, foot)
    spacing_m = float(feet["left"][1] - feet["right"][1])
    margin_m = zp.zmp_margin_mm * 1e-3
    planning_width = min(rect.width_m, spacing_m - PLANNER_OVERLAP_MARGIN_M)
    if margin_m >= 0.5 * min(rect.length_m, planning_width) - 0.005:
        raise InputError(f"zmp_margin_mm: {zp.zmp_margin_mm:g} mm leaves under 10 mm of a "
                         f"{planning_width * 1e3:.0f} mm wide sole for the ZMP")

    with _quiet_stderr():
        robot = placo.HumanoidRobot("", placo.Flags.ignore_collisions, urdf_xml(params))
    hp = placo.HumanoidParameters()
    hp.single_support_duration = single_s
    hp.single_support_timesteps = PLAN_TIMESTEPS_PER_SUPPORT
    hp.double_support_ratio = double_s / single_s
    hp.startend_double_support_ratio = START_END_DOUBLE_SUPPORT_S / single_s
    hp.planned_timesteps = 10 * PLAN_TIMESTEPS_PER_SUPPORT * (n_steps + 2)
    hp.walk_com_height = zp.com_height_mm * 1e-3
    hp.walk_foot_height = zp.foot_lift_mm * 1e-3
    hp.walk_trunk_pitch = math.radians(zp.trunk_pitch_deg)
    hp.foot_length = rect.length_m
    hp.foot_width = planning_width
    hp.feet_spacing = spacing_m
    hp.zmp_margin = margin_m
    hp.foot_zmp_target_x = 0.0
    hp.foot_zmp_target_y = 0.0
    hp.walk_max_dx_forward = max(zp.step_length_mm * 1e-3 * 1.01, 1e-3)
    hp.walk_max_dx_backward = 0.02
    hp.walk_max_dy = 0.02
    hp.walk_max_dtheta = 0.2

    solver = placo.KinematicsSolver(robot)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    solver.dt = FRAME_S
    tasks = placo.WalkTasks()
    tasks.initialize_tasks(solver, robot)
    # Arms, head and toes hold the walk's fixed pose (arms as in every gaitopt walk, toes straight).
    fixed = {name: math.radians(a) for name, a in fixed_pose_deg(params).items()}
    fixed.update({name: 0.0 for name in robot.joint_names() if "_toe" in name})
    hold = solver.add_joints_task()
    hold.set_joints(fixed)
    hold.configure("fixed_pose", "hard", 1.0)

    for side in SIDES:
        for joint, angle_deg in IK_START_LEG_DEG.items():
            robot.set_joint(f"{side}_{joint}", math.radians(angle_deg))
    robot.update_kinematics()
    T_left = np.eye(4)
    T_left[:2, 3] = feet["left"]
    tasks.reach_initial_pose(T_left, spacing_m, hp.walk_com_height, hp.walk_trunk_pitch)
    planner = placo.FootstepsPlannerRepetitive(hp)
    planner.configure(zp.step_length_mm * 1e-3, 0.0, 0.0, n_steps)
    T_world_left = placo.flatten_on_floor(robot.get_T_world_left())
    T_world_right = placo.flatten_on_floor(robot.get_T_world_right())
    footsteps = planner.plan(placo.HumanoidRobot_Side.left, T_world_left, T_world_right)
    supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, hp.has_double_support(), True)
    wpg = placo.WalkPatternGenerator(robot, hp)
    trajectory = wpg.plan(supports, robot.com_world(), 0.0)

    omega = math.sqrt(GRAVITY_M_S2 / hp.walk_com_height)
    n_frames = int(math.floor(trajectory.t_end / FRAME_S + 1e-9)) + 1
    names = servo_joint_names()
    joints, com, com_ik, zmp, inside, both, polygons, feet_m = [], [], [], [], [], [], [], []
    foot_err = com_err = 0.0
    for k in range(n_frames):
        t = k * FRAME_S
        tasks.update_tasks_from_trajectory(trajectory, t)
        for _ in range(IK_ITERATIONS):
            robot.update_kinematics()
            solver.solve(True)
        robot.update_kinematics()
        joints.append([math.degrees(robot.get_joint(n)) for n in names])
        com.append(np.array(trajectory.get_p_world_CoM(t)))
        com_ik.append(np.array(robot.com_world()))
        for side, target in (("left", trajectory.get_T_world_left(t)), ("right", trajectory.get_T_world_right(t))):
            reached = robot.get_T_world_frame(FOOT_FRAMES[side])
            foot_err = max(foot_err, float(np.abs(reached[:3, 3] - target[:3, 3]).max()))
        com_err = max(com_err, float(np.abs(com_ik[-1] - com[-1]).max()))
        feet_m.append([trajectory.get_T_world_left(t)[:3, 3], trajectory.get_T_world_right(t)[:3, 3]])
        p = np.array(trajectory.get_p_world_ZMP(t, omega))[:2]
        # At a support switch the ZMP may jump (it is the previous part's at the switch instant), and
        # both supports touch the floor: the ZMP counts as inside if it is inside either.
        candidates = []
        for support in (trajectory.get_support(t), trajectory.get_support(max(t - 1e-6, 0.0))):
            polygon = np.array([np.asarray(v)[:2] for v in support.support_polygon()])
            candidates.append((float(inside_distance_m(p, polygon)[0]) * 1e3, polygon, bool(support.is_both())))
        distance, polygon, is_both = max(candidates, key=lambda c: c[0])
        zmp.append(p)
        polygons.append(polygon)
        inside.append(distance)
        both.append(is_both)
    singles = [(float(s.t_start), float(s.t_start + single_s)) for s in trajectory.get_supports() if not s.is_both()]
    steps_xy = [(("left" if "left" in str(f.side).lower() else "right"), float(f.frame[0, 3]), float(f.frame[1, 3]))
                for f in footsteps]
    return ZmpWalk(
        params=zp, foot=foot, start_s=START_S, times_s=np.arange(n_frames) * FRAME_S, joint_names=names,
        joints_deg=np.array(joints), com_m=np.array(com), com_ik_m=np.array(com_ik), feet_m=np.array(feet_m),
        zmp_m=np.array(zmp),
        zmp_inside_mm=np.array(inside), double_support=np.array(both), support_polygons=polygons,
        footsteps=steps_xy, single_supports=singles, ik_foot_error_mm=foot_err * 1e3, ik_com_error_mm=com_err * 1e3,
        planning_foot_mm=(rect.length_m * 1e3, planning_width * 1e3), plan_s=time.perf_counter() - started,
    )
