"""Interaction archetypes: per category, as data (``archetypes/<category>.yaml``), one generic interpreter.

An archetype places the object in the body frame (SMPL axes: x = the body's left, y = up, z = forward; pelvis
at the origin) and poses the body around it:

* ``pose``: SMPL-order axis-angle rotations per named joint (spine lean, head, legs...);
* ``object``: ``rotation`` (axis-angle of ``R_rel``, or ``{y: dir, z: dir}``: where two object axes point) and a
  placement: the object-frame ``point`` (coordinates
  or a keypoint name) goes to the body-frame position ``at``; optional ``articulation`` (bicycle ``steer``);
* ``reach``: limb ends (``l_wrist``, ``r_wrist``, ``l_ankle``, ``r_ankle``) put on object points
  (``{object: [x, y, z] | keypoint}``) or body-frame points (``{body: [x, y, z]}``) by analytic two-bone IK,
  with optional ``poles`` (elbow/knee bend directions), so hands hold handles whatever the actor's shape;
* ``motion``: one periodic signal (``sin`` or the bouncing ``abs_sin``) scaling offsets of joint rotations, of
  the object's position and of its rotation (a swing, a dribble, a toss);
* ``contact: false`` marks archetypes where the object is not touched (a ball in the air).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from hoi.body import SMPL_JOINT_NAMES
from hoi.objects import CATEGORIES
from hoi.synth.ik import LIMBS, solve_limbs
from hoi.tables.joints import NUM_BODY_POSE

MOTION_SHAPES = ("sin", "abs_sin", "none")


class ArchetypeError(ValueError):
    """An archetype file is malformed (the message names the file and the field)."""


@dataclass(frozen=True)
class Motion:
    """Periodic signal ``shape(2 pi t / period + phase)`` in ``[-1, 1]`` (``abs_sin``: ``[0, 1]``)."""

    period_s: float = 2.0
    shape: str = "sin"

    def factor(self, t: float, phase: float) -> float:
        x = 2 * math.pi * t / self.period_s + phase
        if self.shape == "sin":
            return math.sin(x)
        if self.shape == "abs_sin":
            return abs(math.sin(x / 2))
        return 0.0


@dataclass(frozen=True)
class Target:
    """A reach target: an object point (``(3,)`` or a keypoint name) or a body-frame point."""

    frame: str  # "object" | "body"
    point: np.ndarray | str


@dataclass(frozen=True)
class Archetype:
    """One interaction archetype of a category (see the module docstring)."""

    category: str
    name: str
    contact: bool
    pose: np.ndarray  # (21, 3)
    motion: Motion
    pose_motion: np.ndarray  # (21, 3)
    rotation: np.ndarray  # (3,)
    point: np.ndarray | str  # object-frame placement point or keypoint name
    at: np.ndarray  # (3,) body frame
    object_offset_motion: np.ndarray
    object_rotation_motion: np.ndarray
    reach: dict = field(default_factory=dict)  # limb end -> Target
    poles: dict = field(default_factory=dict)  # limb end -> (3,)
    articulation: dict = field(default_factory=dict)
    weight: float = 1.0

    def object_point(self, template, point) -> np.ndarray:
        if isinstance(point, str):
            names = list(template.keypoint_names)
            if point not in names:
                raise ArchetypeError(f"{self.category}/{self.name}: keypoint {point!r} not in {names}")
            return template.keypoints_at(**self.articulation)[names.index(point)]
        return np.asarray(point, dtype=np.float64)

    def object_pose_at(
        self,
        t: float,
        phase: float,
        template,
        scale: float,
        rot_jitter=None,
        transl_jitter=None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(R_rel (3, 3), t_rel (3,))`` of the object at time ``t``: ``X = s V R^T + t`` in the body frame."""
        f = self.motion.factor(t, phase)
        R = Rotation.from_rotvec(self.rotation + f * self.object_rotation_motion).as_matrix()
        if rot_jitter is not None:
            R = Rotation.from_rotvec(rot_jitter).as_matrix() @ R
        at = self.at + f * self.object_offset_motion
        if transl_jitter is not None:
            at = at + transl_jitter
        return R, at - scale * (R @ self.object_point(template, self.point))

    def body_pose_at(
        self,
        t: float,
        phase: float,
        rest_joints: np.ndarray,
        R_rel: np.ndarray,
        t_rel: np.ndarray,
        scale: float,
        template,
        jitter: np.ndarray | None = None,
        grip_offsets: dict | None = None,
    ) -> np.ndarray:
        """``(21, 3)`` body pose at ``t``: the base pose with motion and jitter, limbs solved onto the targets
        (an object target moved by ``grip_offsets[end]``, ``(3,)`` metres in the object frame, when given)."""
        pose = self.pose + self.motion.factor(t, phase) * self.pose_motion
        if jitter is not None:
            pose = pose + jitter
        targets = {}
        for end, tgt in self.reach.items():
            if tgt.frame == "object":
                targets[end] = scale * (R_rel @ self.object_point(template, tgt.point)) + t_rel
                if grip_offsets and end in grip_offsets:
                    targets[end] = targets[end] + R_rel @ np.asarray(grip_offsets[end])
            else:
                targets[end] = np.asarray(tgt.point, dtype=np.float64)
        return solve_limbs(rest_joints, pose, targets, self.poles) if targets else pose


def _vec(x, where: str, n: int = 3) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,) or not np.isfinite(a).all():
        raise ArchetypeError(f"{where}: expected {n} finite numbers, got {x!r}")
    return a


#: The stance every archetype starts from (arms down); its ``pose`` entries and the IK override it.
BASE_STANCE = {"l_shoulder": (0.0, 0.0, -1.25), "r_shoulder": (0.0, 0.0, 1.25)}


def _joint_table(d: dict | None, where: str, base: dict | None = None) -> np.ndarray:
    out = np.zeros((NUM_BODY_POSE, 3))
    for name, v in (base or {}).items():
        out[SMPL_JOINT_NAMES.index(name) - 1] = v
    for name, v in (d or {}).items():
        if name not in SMPL_JOINT_NAMES[1:]:
            raise ArchetypeError(f"{where}: unknown joint {name!r} (valid: {list(SMPL_JOINT_NAMES[1:])})")
        out[SMPL_JOINT_NAMES.index(name) - 1] = _vec(v, f"{where}.{name}")
    return out


def _rotation(x, where: str) -> np.ndarray:
    """Axis-angle ``[x, y, z]``, or ``{y: dir, z: dir}`` (any two of x, y, z): where the object's axes point in
    the body frame (the second is orthogonalised against the first). Returns an axis-angle ``(3,)``."""
    if not isinstance(x, dict):
        return _vec(x, where)
    keys = [k for k in ("x", "y", "z") if k in x]
    if len(keys) != 2 or len(x) != 2:
        raise ArchetypeError(f"{where}: give exactly two of x, y, z, got {sorted(x)}")
    a, b = (_vec(x[k], f"{where}.{k}") for k in keys)
    a = a / np.linalg.norm(a)
    b = b - np.dot(b, a) * a
    if np.linalg.norm(b) < 1e-6:
        raise ArchetypeError(f"{where}: the two axes are parallel")
    b = b / np.linalg.norm(b)
    i, j = ("x", "y", "z").index(keys[0]), ("x", "y", "z").index(keys[1])
    cols = [None, None, None]
    cols[i], cols[j] = a, b
    k = 3 - i - j
    cols[k] = np.cross(cols[(k + 1) % 3], cols[(k + 2) % 3])
    return Rotation.from_matrix(np.stack(cols, 1)).as_rotvec()


def _point(x, where: str):
    return x if isinstance(x, str) else _vec(x, where)


def parse_archetypes(spec: dict, where: str) -> tuple[Archetype, ...]:
    """Archetypes from a parsed YAML document; ``where`` names the file in errors."""
    if not isinstance(spec, dict) or "category" not in spec or "archetypes" not in spec:
        raise ArchetypeError(f"{where}: needs 'category' and 'archetypes'")
    out = []
    for i, a in enumerate(spec["archetypes"] or []):
        for key in ("name", "object"):
            if key not in a:
                raise ArchetypeError(f"{where}: archetypes[{i}]: missing field {key!r}")
        w = f"{where}: {a['name']}"
        obj = a["object"]
        for key in ("point", "at"):
            if key not in obj:
                raise ArchetypeError(f"{w}.object: missing field {key!r}")
        motion = a.get("motion") or {}
        shape = motion.get("shape", "sin" if motion else "none")
        if shape not in MOTION_SHAPES:
            raise ArchetypeError(f"{w}.motion.shape: {shape!r} not one of {MOTION_SHAPES}")
        period = float(motion.get("period_s", 2.0))
        if not period > 0:
            raise ArchetypeError(f"{w}.motion.period_s must be > 0")
        reach = {}
        for end, tgt in (a.get("reach") or {}).items():
            if end not in LIMBS:
                raise ArchetypeError(f"{w}.reach: {end!r} is not a limb end {sorted(LIMBS)}")
            if not isinstance(tgt, dict) or len(tgt) != 1 or next(iter(tgt)) not in ("object", "body"):
                raise ArchetypeError(f"{w}.reach.{end}: expected {{object: point}} or {{body: [x, y, z]}}")
            frame, p = next(iter(tgt.items()))
            reach[end] = Target(
                frame, _point(p, f"{w}.reach.{end}") if frame == "object" else _vec(p, f"{w}.reach.{end}")
            )
        out.append(
            Archetype(
                category=spec["category"],
                name=str(a["name"]),
                contact=bool(a.get("contact", True)),
                pose=_joint_table(a.get("pose"), f"{w}.pose", BASE_STANCE),
                motion=Motion(period, shape),
                pose_motion=_joint_table(motion.get("joints"), f"{w}.motion.joints"),
                rotation=_rotation(obj.get("rotation", [0, 0, 0]), f"{w}.object.rotation"),
                point=_point(obj["point"], f"{w}.object.point"),
                at=_vec(obj["at"], f"{w}.object.at"),
                object_offset_motion=_vec(motion.get("object_offset", [0, 0, 0]), f"{w}.motion.object_offset"),
                object_rotation_motion=_vec(motion.get("object_rotation", [0, 0, 0]), f"{w}.motion.object_rotation"),
                reach=reach,
                poles={k: _vec(v, f"{w}.poles.{k}") for k, v in (a.get("poles") or {}).items()},
                articulation={str(k): float(v) for k, v in (obj.get("articulation") or {}).items()},
                weight=float(a.get("weight", 1.0)),
            )
        )
    if not out:
        raise ArchetypeError(f"{where}: no archetypes")
    return tuple(out)


def load_archetype_file(path: str | Path) -> tuple[Archetype, ...]:
    with open(path) as f:
        return parse_archetypes(yaml.safe_load(f), str(path))


@cache
def load_archetypes(category: str) -> tuple[Archetype, ...]:
    """The packaged archetypes of ``category``."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown object category {category!r}; valid categories: {list(CATEGORIES)}")
    res = resources.files(__package__).joinpath("archetypes", f"{category}.yaml")
    with resources.as_file(res) as p:
        arch = load_archetype_file(p)
    if any(a.category != category for a in arch):
        raise ArchetypeError(f"{p}: category field does not match the file name")
    return arch
