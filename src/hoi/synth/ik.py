"""Forward kinematics and analytic two-bone IK in SMPL conventions (numpy), for posing synthetic actors.

SMPL's chain: joint ``j`` has global rotation ``G_j = G_parent(j) R_j`` and posed position
``P_j = P_parent + G_parent (J_j - J_parent)`` for rest joints ``J`` (T-pose, world-aligned rest frames).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hoi.body import SMPL_JOINT_NAMES, SMPL_PARENTS
from hoi.tables.joints import NUM_JOINTS

#: limb end -> (root, middle, rest bend direction of the middle joint, hand/foot extension in metres)
LIMBS = {
    "l_wrist": ("l_shoulder", "l_elbow", (0.0, 0.0, 1.0), 0.08),
    "r_wrist": ("r_shoulder", "r_elbow", (0.0, 0.0, 1.0), 0.08),
    "l_ankle": ("l_hip", "l_knee", (0.0, 0.0, -1.0), 0.0),
    "r_ankle": ("r_hip", "r_knee", (0.0, 0.0, -1.0), 0.0),
}
IDX = {n: i for i, n in enumerate(SMPL_JOINT_NAMES)}


def forward_kinematics(rest_joints: np.ndarray, local_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(22, 3)`` rest joints, ``(22, 3, 3)`` local rotations (index 0 = global) -> ``(G (22, 3, 3), P (22, 3))``."""
    G, P = np.empty((NUM_JOINTS, 3, 3)), np.empty((NUM_JOINTS, 3))
    for j in range(NUM_JOINTS):
        p = SMPL_PARENTS[j]
        if p < 0:
            G[j], P[j] = local_R[j], rest_joints[j]
        else:
            G[j] = G[p] @ local_R[j]
            P[j] = P[p] + G[p] @ (rest_joints[j] - rest_joints[p])
    return G, P


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 1e-12 else v


def _frame(a, b):
    """Orthonormal frame (columns) from a primary direction ``a`` and a secondary ``b``."""
    e1 = _unit(a)
    e2 = _unit(b - np.dot(b, e1) * e1)
    return np.stack([e1, e2, np.cross(e1, e2)], 1)


def _rotation_about(axis, a, b):
    """Rotation about ``axis`` taking direction ``a`` towards ``b`` (both unit, perpendicular to axis ideally)."""
    c = np.cross(a, b)
    s, co = np.linalg.norm(c), float(np.dot(a, b))
    if s < 1e-12:
        return np.eye(3)
    return Rotation.from_rotvec(c / s * np.arctan2(s, co)).as_matrix()


def solve_limbs(
    rest_joints: np.ndarray,
    body_pose: np.ndarray,
    targets: dict[str, np.ndarray],
    poles: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """Place limb ends on targets by rewriting the root and middle joint rotations of each limb.

    Args:
        rest_joints: ``(22, 3)`` the actor's T-pose joints (body frame).
        body_pose: ``(21, 3)`` axis-angle pose; its other joints (spine, collars, head, wrists) are kept.
        targets: limb end name (``l_wrist``, ``r_wrist``, ``l_ankle``, ``r_ankle``) -> ``(3,)`` where the hand
            centre (wrist + 8 cm along the forearm) or the ankle should be.
        poles: optional limb end -> ``(3,)`` direction the middle joint (elbow/knee) should bend towards.
    Returns:
        ``(21, 3)`` the new body pose. Unreachable targets are approached with the limb stretched.
    """
    poles = poles or {}
    R = np.concatenate([np.eye(3)[None], Rotation.from_rotvec(body_pose).as_matrix()])
    for end, target in targets.items():
        if end not in LIMBS:
            raise ValueError(f"can only reach with {sorted(LIMBS)}, not {end!r}")
        root, mid, bend_rest, ext = LIMBS[end]
        a, b, c = IDX[root], IDX[mid], IDX[end]
        G, P = forward_kinematics(rest_joints, R)
        pa = P[a]
        L1 = np.linalg.norm(rest_joints[b] - rest_joints[a])
        L2 = np.linalg.norm(rest_joints[c] - rest_joints[b]) + ext
        to = np.asarray(target, dtype=np.float64) - pa
        d = float(np.clip(np.linalg.norm(to), abs(L1 - L2) + 1e-4, L1 + L2 - 1e-4))
        u = _unit(to)
        pole = np.asarray(poles.get(end, G[SMPL_PARENTS[a]] @ np.asarray(bend_rest)), dtype=np.float64)
        w = _unit(pole - np.dot(pole, u) * u)
        if np.linalg.norm(w) < 1e-9:
            w = _unit(np.cross(u, [1.0, 0.0, 0.0])) if abs(u[0]) < 0.9 else _unit(np.cross(u, [0.0, 1.0, 0.0]))
        cos_a = (L1 * L1 + d * d - L2 * L2) / (2 * L1 * d)
        sin_a = np.sqrt(max(0.0, 1 - cos_a * cos_a))
        e1 = cos_a * u + sin_a * w  # upper segment direction
        elbow = pa + L1 * e1
        e2 = _unit(pa + d * u - elbow)  # lower segment direction
        r1 = _unit(rest_joints[b] - rest_joints[a])
        r2 = _unit(rest_joints[c] - rest_joints[b])
        # Upper segment: map the rest (segment, bend) frame onto the posed one, so the middle joint is a hinge.
        bend_posed = e2 - np.dot(e2, e1) * e1
        if np.linalg.norm(bend_posed) < 1e-6:
            bend_posed = -w if np.dot(bend_rest, [0, 0, 1.0]) < 0 else w
        rest_bend = np.asarray(bend_rest) - np.dot(bend_rest, r1) * r1
        Ga = _frame(e1, bend_posed) @ _frame(r1, rest_bend).T
        Gb = _rotation_about(np.cross(e1, e2), Ga @ r2, e2) @ Ga
        Gp = G[SMPL_PARENTS[a]]
        R[a] = Gp.T @ Ga
        R[b] = Ga.T @ Gb
    return Rotation.from_matrix(R[1:]).as_rotvec()
