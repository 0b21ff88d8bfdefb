"""A foot's model fields on a compiled model of the same structure: a co-designed foot without recompiling.

`FootFields(model, params)` looks up the foot's bodies, geoms and toe joints once (by the names of
mjcf.foot_layout); `fields(foot)` gives every MjModel array that the foot's parameters set, whole
arrays by field name, as a model compiled from `RobotParams(foot=foot)` has them:

- set by the MJCF: body_pos, body_ipos, body_mass, body_inertia, geom_pos, geom_size, jnt_stiffness;
- derived by the compiler from those: geom_aabb, geom_rbound (a geom's bounding box and sphere) and
  bvh_aabb (each foot body's bounding box in its inertial frame, over its colliding geom);
- derived by mj_setConst (the caller runs it after writing these): body_subtreemass, the invweights,
  dof_M0, actuator_acc0, stat.meaninertia and the cameras' and lights' reference positions.

The numbers pass through `mjcf.quantize` as the MJCF's text does, so they equal a compiled model's to
rounding. What only the viewer reads (stat.extent, center, meansize, meanmass) stays the nominal
model's. A foot of another structure (another number of toes or segments, flat against toed) needs
a model of its own: `fields` raises.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from .mjcf import box_inertia, foot_layout, quantize
from .parameters import SIDES, FootParams, RobotParams

#: The MjModel fields `FootFields.fields` gives, in the order a batch expands them.
FOOT_MODEL_FIELDS = ("body_pos", "body_ipos", "body_mass", "body_inertia", "geom_pos", "geom_size", "geom_aabb",
                     "geom_rbound", "bvh_aabb", "jnt_stiffness")


def _q(values) -> np.ndarray:
    return np.array([quantize(v) for v in values], dtype=float)


def _structure(foot: FootParams) -> tuple:
    return (foot.has_toes, len(foot.toe_widths_m) if foot.has_toes else 0, foot.joints_per_toe if foot.has_toes else 0)


class FootFields:
    """The foot's bodies, geoms and toe joints of a compiled model, and their fields for any foot of its structure."""

    def __init__(self, model: mujoco.MjModel, params: RobotParams):
        self.model = model
        self.params = params
        self.structure = _structure(params.foot)
        self.nominal = {name: getattr(model, name).copy() for name in FOOT_MODEL_FIELDS}
        self._bodies = []
        for side in SIDES:
            for b in foot_layout(params, side):
                body = model.body(b.name).id
                geoms = list(range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body]))
                if len(geoms) != len(b.geoms):
                    raise ValueError(f"foot: body {b.name} has {len(geoms)} geoms in the model, {len(b.geoms)} in its layout")
                colliding = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
                if model.body_bvhnum[body] != 1 or len(colliding) != 1:
                    raise ValueError(f"foot: body {b.name} must have one colliding geom and a one-node bounding volume")
                joint = model.joint(b.toe_joint[0]).id if b.toe_joint else None
                self._bodies.append((body, geoms, colliding[0], joint))

    def fields(self, foot: FootParams) -> dict[str, np.ndarray]:
        """Every array of FOOT_MODEL_FIELDS for this foot (copies of the whole nominal arrays, the foot's rows written)."""
        if _structure(foot) != self.structure:
            raise ValueError(f"foot: {_structure(foot)} (toes?, toes, segments) is not the model's {self.structure}; "
                             "a foot of another structure needs a model of its own")
        m = self.model
        out = {name: value.copy() for name, value in self.nominal.items()}
        layout = [b for side in SIDES for b in foot_layout(replace(self.params, foot=foot), side)]
        for b, (body, geoms, colliding, joint) in zip(layout, self._bodies):
            out["body_pos"][body] = _q(b.pos)
            out["body_ipos"][body] = _q(b.ipos)
            out["body_mass"][body] = quantize(b.mass_kg)
            out["body_inertia"][body] = _q(box_inertia(b.mass_kg, *b.inertia_half))
            if joint is not None:
                out["jnt_stiffness"][joint] = quantize(b.toe_joint[1])
            for g, spec in zip(geoms, b.geoms):
                if spec.fromto:  # a capsule: MuJoCo keeps its centre and half-length, along the fixed axis
                    ends = _q(spec.fromto).reshape(2, 3)
                    radius, half_length = quantize(spec.radius), 0.5 * float(np.linalg.norm(ends[1] - ends[0]))
                    out["geom_pos"][g] = 0.5 * (ends[0] + ends[1])
                    out["geom_size"][g, :2] = (radius, half_length)
                    out["geom_aabb"][g] = (0, 0, 0, radius, radius, radius + half_length)
                    out["geom_rbound"][g] = radius + half_length
                else:
                    half = _q(spec.half)
                    out["geom_pos"][g] = _q(spec.pos)
                    out["geom_size"][g] = half
                    out["geom_aabb"][g] = (0, 0, 0, *half)
                    out["geom_rbound"][g] = math.sqrt(half[0] * half[0] + half[1] * half[1] + half[2] * half[2])
            out["bvh_aabb"][m.body_bvhadr[body]] = self._body_box(body, colliding, out)
        return out

    def _body_box(self, body: int, geom: int, out: dict) -> np.ndarray:
        """The body's bounding box over its one colliding geom, in the body's inertial frame: centre, half-sizes."""
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, self.model.geom_quat[geom])
        irot = np.empty(9)
        mujoco.mju_quat2Mat(irot, self.model.body_iquat[body])
        to_inertial = irot.reshape(3, 3).T @ rot.reshape(3, 3)
        aabb = out["geom_aabb"][geom]
        centre = irot.reshape(3, 3).T @ (out["geom_pos"][geom] - out["body_ipos"][body]) + to_inertial @ aabb[:3]
        half = np.abs(to_inertial) @ aabb[3:]
        return np.concatenate([centre, half])

    def apply(self, model: mujoco.MjModel, foot: FootParams) -> mujoco.MjModel:
        """Write the foot's fields into `model` (of this structure) and run mj_setConst; returns it."""
        for name, value in self.fields(foot).items():
            getattr(model, name)[...] = value
        mujoco.mj_setConst(model, mujoco.MjData(model))
        return model
