"""The body-model interface shared by the embedded Anny body and the licensed SMPL/SMPL-X bodies.

Every implementation is a differentiable ``torch.nn.Module`` mapping shape parameters ``betas (B, num_betas)``,
a body pose ``(B, 21, 3)`` (SMPL-order axis-angle rotations of joints 1..21 relative to their parents, in the
SMPL axes: x = the body's left, y = up, z = forward), and optional ``global_orient (B, 3)`` and ``transl (B, 3)``
to vertices and the 22 SMPL-order joints, in the body frame of docs/conventions.md: with zero global orientation
and zero translation, the pelvis joint is at the origin; ``global_orient`` rotates about the pelvis, then
``transl`` shifts.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from hoi.geometry import axis_angle_to_matrix
from hoi.tables.joints import NUM_BODY_POSE, SMPL_JOINT_NAMES

#: Contact/annotation regions as sets of joints whose skinning weight dominates a vertex, with an optional
#: condition on the rest-pose normal (dot with a direction in the SMPL axes) and height relative to the pelvis.
PART_RULES: dict[str, dict] = {
    "left_hand": {"joints": ("l_wrist",)},
    "right_hand": {"joints": ("r_wrist",)},
    "left_foot": {"joints": ("l_ankle", "l_foot")},
    "right_foot": {"joints": ("r_ankle", "r_foot")},
    "head": {"joints": ("head",)},
    "back": {"joints": ("spine1", "spine2", "spine3"), "normal": (0.0, 0.0, -1.0), "min_dot": 0.5},
    "butt": {
        "joints": ("pelvis", "l_hip", "r_hip"),
        "normal": (0.0, 0.0, -1.0),
        "min_dot": 0.3,
        "height": (-0.25, 0.05),
    },
    "front": {"joints": ("spine1", "spine2", "spine3"), "normal": (0.0, 0.0, 1.0), "min_dot": 0.5},
    "left_forearm": {"joints": ("l_elbow",)},
    "right_forearm": {"joints": ("r_elbow",)},
    "left_shoulder": {"joints": ("l_collar", "l_shoulder"), "normal": (0.0, 1.0, 0.0), "min_dot": 0.3},
    "right_shoulder": {"joints": ("r_collar", "r_shoulder"), "normal": (0.0, 1.0, 0.0), "min_dot": 0.3},
    "neck": {"joints": ("neck",)},
}


@dataclass
class BodyOutput:
    """Posed body in the body frame.

    Attributes:
        vertices: ``(B, V, 3)`` metres.
        joints: ``(B, 22, 3)`` SMPL-order joints.
    """

    vertices: torch.Tensor | None
    joints: torch.Tensor


def vertex_normals(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Area-weighted vertex normals: ``(V, 3), (F, 3) -> (V, 3)`` unit vectors."""
    tri = vertices[faces]
    fn = torch.linalg.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], dim=-1)
    vn = torch.zeros_like(vertices).index_add_(0, faces.reshape(-1), fn.repeat_interleave(3, 0))
    return torch.nn.functional.normalize(vn, dim=-1)


def parts_from_weights(
    dominant_joint: torch.Tensor, rest_vertices: torch.Tensor, faces: torch.Tensor, pelvis: torch.Tensor
) -> dict[str, torch.Tensor]:
    """Per-part vertex index sets from :data:`PART_RULES`.

    Args:
        dominant_joint: ``(V,)`` SMPL joint index with the largest skinning weight of each vertex.
        rest_vertices: ``(V, 3)`` rest-pose vertices (SMPL axes); faces: ``(F, 3)``; pelvis: ``(3,)``.
    Returns:
        name -> ``(n_part,)`` long tensor of vertex indices (sorted).
    """
    normals = vertex_normals(rest_vertices, faces)
    height = rest_vertices[:, 1] - pelvis[1]
    parts = {}
    for name, rule in PART_RULES.items():
        ids = torch.tensor([SMPL_JOINT_NAMES.index(j) for j in rule["joints"]])
        keep = torch.isin(dominant_joint, ids)
        if "normal" in rule:
            keep &= normals @ torch.tensor(rule["normal"], dtype=normals.dtype) >= rule["min_dot"]
        if "height" in rule:
            lo, hi = rule["height"]
            keep &= (height >= lo) & (height <= hi)
        parts[name] = torch.nonzero(keep).squeeze(1)
    return parts


class BodyModel(torch.nn.Module):
    """Interface of every body model (see the module docstring for frames and shapes).

    Subclasses implement :meth:`_forward_local` returning vertices and joints in the body frame for zero global
    orientation (pelvis at the origin); this class applies ``global_orient`` and ``transl`` and checks inputs.

    Attributes:
        num_betas: number of shape parameters.
        faces: ``(F, 3)`` long tensor.
        parts: name -> vertex indices (hands, feet, back, butt, ...) for contact regions.
    """

    num_betas: int
    kind: str

    def __init__(self):
        super().__init__()
        self.parts: dict[str, torch.Tensor] = {}

    @property
    def num_vertices(self) -> int:
        return int(self.v_template_rest.shape[0])

    def sample_betas(self, rng, n: int, scale: float):
        """``(n, num_betas)`` random plausible adult shapes: numpy ``N(0, scale)`` by default."""
        return rng.normal(0.0, scale, (n, self.num_betas))

    def part_vertices(self, name: str) -> torch.Tensor:
        """Vertex indices of a named part; unknown names raise ValueError listing the valid ones."""
        if name not in self.parts:
            raise ValueError(f"unknown body part {name!r}; valid parts: {sorted(self.parts)}")
        return self.parts[name]

    def forward(
        self, betas=None, body_pose=None, global_orient=None, transl=None, with_vertices: bool = True
    ) -> BodyOutput:
        """Pose the body.

        Args:
            betas: ``(B, num_betas)`` or None (zeros).
            body_pose: ``(B, 21, 3)`` or ``(B, 63)`` axis-angle, or None (zeros = rest pose).
            global_orient: ``(B, 3)`` axis-angle about the pelvis, or None.
            transl: ``(B, 3)`` or None.
            with_vertices: False skips skinning when only joints are needed (``vertices`` is then None).
        Returns:
            :class:`BodyOutput` with ``vertices (B, V, 3)`` and ``joints (B, 22, 3)``.
        """
        dtype = self.dtype
        batch = _batch_size(betas, body_pose, global_orient, transl)
        betas = self._checked(betas, (batch, self.num_betas), "betas")
        if body_pose is not None and body_pose.ndim == 2:
            body_pose = (
                body_pose.reshape(body_pose.shape[0], NUM_BODY_POSE, 3) if body_pose.shape[1] == 63 else body_pose
            )
        body_pose = self._checked(body_pose, (batch, NUM_BODY_POSE, 3), "body_pose")
        global_orient = self._checked(global_orient, (batch, 3), "global_orient")
        transl = self._checked(transl, (batch, 3), "transl")
        verts, joints = self._forward_local(betas.to(dtype), body_pose.to(dtype), with_vertices)
        R = axis_angle_to_matrix(global_orient.to(dtype))
        return BodyOutput(
            vertices=None if verts is None else _placed(verts, R, transl.to(dtype)),
            joints=_placed(joints, R, transl.to(dtype)),
        )

    def joints_of_videos(self, betas: torch.Tensor, body_pose: torch.Tensor, frames: list[int]) -> torch.Tensor:
        """The joints of several videos, each with one shape for all its frames and no global pose.

        Args:
            betas: ``(V, num_betas)``, one shape per video.
            body_pose: ``(N, 21, 3)``, the videos' frames one video after another (``N = sum(frames)``).
            frames: ``V`` frame counts.
        Returns:
            ``(N, 22, 3)``: video ``v``'s rows are ``self(betas[v][None].expand(T_v, -1), body_pose[rows of v],
            with_vertices=False).joints``. Here they are computed one video at a time; a body whose
            :attr:`batches_videos_exactly` is True computes them in one batch, bit for bit the same, gradients
            included (``tests/test_body.py``).
        """
        self._check_videos(betas, body_pose, frames)
        rows = torch.split(body_pose, list(frames))
        return torch.cat(
            [self(betas[v][None].expand(len(p), -1), p, with_vertices=False).joints for v, p in enumerate(rows)]
        )

    def _check_videos(self, betas: torch.Tensor, body_pose: torch.Tensor, frames: list[int]) -> None:
        V = len(frames)
        if V == 0 or min(frames) < 1:
            raise ValueError(f"joints_of_videos: every video needs a frame, got frame counts {list(frames)}")
        self._checked(betas, (V, self.num_betas), "betas")
        self._checked(body_pose, (sum(frames), NUM_BODY_POSE, 3), "body_pose")

    #: whether :meth:`joints_of_videos` batches the videos (bit for bit what one video at a time computes)
    batches_videos_exactly: bool = False

    def _checked(self, x, shape: tuple[int, ...], name: str) -> torch.Tensor:
        if x is None:
            return torch.zeros(shape, dtype=self.dtype, device=self.device)
        if not isinstance(x, torch.Tensor):
            x = torch.as_tensor(x, dtype=self.dtype, device=self.device)
        if tuple(x.shape) != shape:
            raise ValueError(f"{name} must have shape {shape}, got {tuple(x.shape)}")
        if not bool(torch.isfinite(x).all()):
            raise ValueError(f"{name} holds NaN or infinite values")
        return x

    @property
    def dtype(self) -> torch.dtype:
        return self.v_template_rest.dtype

    @property
    def device(self) -> torch.device:
        return self.v_template_rest.device

    def _forward_local(
        self,
        betas: torch.Tensor,
        body_pose: torch.Tensor,
        with_vertices: bool = True,
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        raise NotImplementedError


def _placed(points: torch.Tensor, R: torch.Tensor, transl: torch.Tensor) -> torch.Tensor:
    """``points (B, P, 3)`` rotated by ``R (B, 3, 3)`` about the pelvis and shifted by ``transl (B, 3)``."""
    return points @ R.transpose(1, 2) + transl[:, None, :]


def _batch_size(*xs) -> int:
    sizes = {int(x.shape[0]) for x in xs if x is not None and hasattr(x, "shape") and len(x.shape) > 0}
    if len(sizes) > 1:
        raise ValueError(f"inputs disagree on the batch size: {sorted(sizes)}")
    return sizes.pop() if sizes else 1
