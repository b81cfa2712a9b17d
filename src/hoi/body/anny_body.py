"""The embedded default body: Anny (Apache-2.0, MakeHuman data) with its Mixamo rig, in SMPL conventions.

Anny's Mixamo rig has bones named like SMPL's 22 body joints. This module maps SMPL-style axis-angle poses
onto those bones so that the same pose parameters mean the same thing here and on SMPL:

* axes: Anny is z-up with the body facing -y; SMPL is y-up facing +z. Rotations are conjugated by the fixed
  change of axes ``C`` (``x_smpl = C @ x_anny``) and outputs are returned in the SMPL axes.
* rest pose: Anny rests in an A-pose, SMPL in a T-pose. A constant correction ``Q`` (the rotation taking the
  rest arm direction to horizontal) is applied at each shoulder, ``D_shoulder = R_shoulder Q``, and conjugated
  into the arm's descendants, ``D = Q^T R Q``, so that zero pose is a T-pose and posed arm segments point where
  SMPL's would.
* shape: ``betas (B, 6)`` are Anny's phenotypes (gender, age, muscle, weight, height, proportions) through a
  sigmoid, so ``betas = 0`` is Anny's average adult and the map is smooth and bounded.

Anny's "local-ref" pose parameterisation composes world-aligned local rotations, ``G_c = G_parent D_c``, which is
exactly SMPL's kinematic chain for world-aligned rest frames.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
from pathlib import Path

import torch

from hoi.body.base import BodyModel, _placed, parts_from_weights
from hoi.geometry import axis_angle_to_matrix
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

#: Mixamo bone for each SMPL joint, in SMPL order.
MIXAMO_BONES: tuple[str, ...] = (
    "Hips",
    "LeftUpLeg",
    "RightUpLeg",
    "Spine",
    "LeftLeg",
    "RightLeg",
    "Spine1",
    "LeftFoot",
    "RightFoot",
    "Spine2",
    "LeftToeBase",
    "RightToeBase",
    "Neck",
    "LeftShoulder",
    "RightShoulder",
    "Head",
    "LeftArm",
    "RightArm",
    "LeftForeArm",
    "RightForeArm",
    "LeftHand",
    "RightHand",
)
#: ``x_smpl = AXES @ x_anny``: Anny (x left, y back, z up) -> SMPL (x left, y up, z forward).
AXES = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: (limb root joint, limb end joint, SMPL rest direction of root -> end): Anny's A-pose limbs -> SMPL's T-pose.
REST_CORRECTIONS: tuple[tuple[int, int, tuple[float, float, float]], ...] = (
    (16, 20, (1.0, 0.0, 0.0)),  # left arm horizontal
    (17, 21, (-1.0, 0.0, 0.0)),  # right arm horizontal
    (1, 7, (0.0, -1.0, 0.0)),  # left leg vertical
    (2, 8, (0.0, -1.0, 0.0)),  # right leg vertical
)

_LOCK = threading.Lock()
_ANNY_CORE: dict[tuple[str, str], torch.nn.Module] = {}


def default_cache_dir() -> Path:
    """``$ANNY_CACHE_DIR``, else ``$XDG_CACHE_HOME/hoi/anny`` (``~/.cache/hoi/anny``)."""
    if os.environ.get("ANNY_CACHE_DIR"):
        return Path(os.environ["ANNY_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hoi" / "anny"


#: what warp's native code prints on stderr where no CUDA driver is installed (a CPU machine: nothing is wrong)
_NO_CUDA_DRIVER = "Could not find or load the NVIDIA CUDA driver"


def init_warp(kernel_cache_dir: Path) -> None:
    """Initialise warp (Anny's skinning imports it) quietly: no banner on stdout, its kernel cache under
    ``kernel_cache_dir`` rather than ``~/.cache``, and on a machine without a CUDA driver none of the warning its
    native code prints to stderr then (every other line it prints still reaches stderr). Idempotent."""
    import warp  # only where Anny is built: warp is Anny's dependency, not the package's

    warp.config.log_level = getattr(warp, "LOG_WARNING", 30)
    warp.config.quiet = True
    warp.config.kernel_cache_dir = str(kernel_cache_dir)
    if torch.cuda.is_available():  # a GPU machine: warp's messages, if any, are worth reading
        warp.init()
        return
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as captured:
        os.dup2(captured.fileno(), 2)  # the native fprintf writes to fd 2, below Python's sys.stderr
        try:
            warp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        kept = [ln for ln in captured.read().decode(errors="replace").splitlines(True) if _NO_CUDA_DRIVER not in ln]
    if kept:
        sys.stderr.write("".join(kept))


def _anny_core(cache_dir: Path, rig: str = "mixamo") -> torch.nn.Module:
    """Build Anny once per process and cache dir (the first build ever takes ~45 s and fills the cache)."""
    key = (str(cache_dir), rig)
    with _LOCK:
        if key not in _ANNY_CORE:
            cache_dir.mkdir(parents=True, exist_ok=True)
            init_warp(cache_dir / "warp")
            import anny
            import anny.paths

            anny.paths.set_anny_cache_path(cache_dir)
            model = anny.Anny(rig=rig).to(dtype=torch.float32)
            model.eval()
            for p in model.parameters():
                p.requires_grad_(False)
            _ANNY_CORE[key] = model
        return _ANNY_CORE[key]


def _rest_bone_poses(core: torch.nn.Module, coeffs: torch.Tensor) -> torch.Tensor:
    """Anny's rest bone poses ``(B, bones, 4, 4)`` for blend-shape coefficients ``coeffs (B, C)``.

    The same as ``core.get_rest_model(coeffs)["rest_bone_poses"]`` (Anny's "blender" bone orientation: poses
    from the blended bone heads and tails) without blending the 13,718 rest vertices, which the skeleton does not
    use; other orientations go through Anny itself."""
    if core.bone_orientation != "blender":
        return core.get_rest_model(coeffs)["rest_bone_poses"]
    from anny.skinning.skinning import apply_linear_blendshape
    from anny.utils.kinematics import get_bone_poses

    heads = apply_linear_blendshape(core.template_bone_heads, core.bone_heads_blendshapes, coeffs)
    tails = apply_linear_blendshape(core.template_bone_tails, core.bone_tails_blendshapes, coeffs)
    poses = get_bone_poses(
        heads, tails, core.bone_rolls_rotmat, y_axis=core.y_axis, degenerate_rotation=core.degenerate_rotation
    )
    if core.root_identity_orientation:
        poses[:, 0, :3, :3] = torch.eye(3, dtype=poses.dtype, device=poses.device)
    return poses


def _rest_skeleton_of_videos(core: torch.nn.Module, phen: list[torch.Tensor]) -> torch.Tensor:
    """The rest bone poses of several videos, ``(sum T_v, bones, 4, 4)`` for phenotypes ``phen``: ``V`` float32
    tensors ``(T_v, 6)``; each video's rows bit for bit those of its own call of ``AnnyBody._rest_skeleton``.

    The phenotype weights are computed on all rows at once (row by row); the two matrix products with the blend
    shapes, whose rounding follows the number of rows, video by video; the bone poses on all rows, their ``atan2``
    video by video (:func:`_bone_poses_of_videos`)."""
    from anny.models.phenotype import phenotype_blendshape_weights
    from anny.skinning.skinning import apply_linear_blendshape

    if core.bone_orientation != "blender" or core.local_change_labels or core.facial_action_labels:
        raise NotImplementedError("a batched rest skeleton needs Anny's blender bones, no local changes or faces")
    n = [int(p.shape[0]) for p in phen]
    weights = phenotype_blendshape_weights(
        torch.cat(phen),
        core.phenotype_labels,
        core.anchors,
        core.stacked_phenotype_blend_shapes_mask,
        extrapolate=core.extrapolate_phenotypes,
    )
    proj = core.phenotype_blendshape_projection
    coeffs = [torch.cat([w if proj is None else w @ proj], dim=1) for w in torch.split(weights, n)]
    heads = torch.cat(
        [apply_linear_blendshape(core.template_bone_heads, core.bone_heads_blendshapes, c) for c in coeffs]
    )
    tails = torch.cat(
        [apply_linear_blendshape(core.template_bone_tails, core.bone_tails_blendshapes, c) for c in coeffs]
    )
    poses = _bone_poses_of_videos(core, heads, tails, n)
    if core.root_identity_orientation:
        poses[:, 0, :3, :3] = torch.eye(3, dtype=poses.dtype, device=poses.device)
    return poses


def _bone_poses_of_videos(
    core: torch.nn.Module, heads: torch.Tensor, tails: torch.Tensor, n: list[int]
) -> torch.Tensor:
    """Anny's blender-oriented rest bone poses ``(N, bones, 4, 4)`` of bone ends ``heads``, ``tails (N, bones, 3)``,
    the rows of ``len(n)`` videos in turn: the operations of ``anny.utils.kinematics.get_bone_poses`` in its
    order, so that each video's rows are bit for bit its own call's, but for the bone angle's ``atan2`` (whose SIMD
    kernel rounds by an element's position), which is taken video by video. Each bone's rotation is the smallest
    one taking the rest y axis to the head-to-tail direction (a 180-degree turn where the two are opposite), then
    the bone's roll."""
    import roma

    y_axis, eps = core.y_axis, 0.1
    d = tails - heads
    y = d / torch.linalg.norm(d, dim=-1, keepdim=True)
    cross = torch.linalg.cross(y, y_axis[None, None, :])
    dot = torch.sum(y * y_axis, dim=-1)
    sin_angle = torch.linalg.norm(cross, dim=-1)
    angle = torch.cat([torch.atan2(a, b) for a, b in zip(torch.split(sin_angle, n), torch.split(dot, n))])
    with torch.no_grad():
        has_axis = sin_angle > 0
    axis = (cross / torch.where(has_axis, sin_angle, torch.ones_like(sin_angle)).unsqueeze(-1)).clone()
    R = roma.rotvec_to_rotmat(-angle.unsqueeze(-1) * axis)
    with torch.no_grad():
        unit = (torch.abs(torch.sum(torch.square(axis), dim=-1) - 1) < eps)[..., None, None].expand_as(R)
    R = torch.where(unit, R, core.degenerate_rotation[None, None, :, :].expand_as(R)) @ core.bone_rolls_rotmat
    H = torch.empty(R.shape[:-2] + (4, 4), device=R.device, dtype=R.dtype)
    H[..., :3, :3] = R
    H[..., :3, 3] = heads
    H[..., 3, :3] = 0.0
    H[..., 3, 3] = 1.0
    return H


def _rotation_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Smallest rotation taking unit vector ``a (3,)`` to unit vector ``b (3,)``: ``(3, 3)``."""
    a, b = torch.nn.functional.normalize(a, dim=0), torch.nn.functional.normalize(b, dim=0)
    axis = torch.linalg.cross(a, b, dim=0)
    s, c = torch.linalg.norm(axis), torch.dot(a, b)
    if s < 1e-9:
        return torch.eye(3, dtype=a.dtype)
    return axis_angle_to_matrix(axis / s * torch.atan2(s, c))


class AnnyBody(BodyModel):
    """Anny in SMPL conventions (see module docstring). ``betas (B, 6)``; 13,718 vertices."""

    kind = "anny"
    BETA_NAMES = ("gender", "age", "muscle", "weight", "height", "proportions")
    num_betas = len(BETA_NAMES)

    def __init__(self, cache_dir: str | os.PathLike | None = None):
        super().__init__()
        self.cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
        core = _anny_core(self.cache_dir)
        object.__setattr__(self, "_core", core)  # shared, not a registered submodule (not saved, not moved twice)
        labels = list(core.bone_labels)
        missing = [b for b in MIXAMO_BONES if f"mixamorig:{b}" not in labels]
        if missing:
            raise RuntimeError(f"the installed anny's mixamo rig lacks bones {missing}")
        bone_of_joint = torch.tensor([labels.index(f"mixamorig:{b}") for b in MIXAMO_BONES])
        self.register_buffer("bone_of_joint", bone_of_joint, persistent=False)
        self.register_buffer("axes", AXES.clone(), persistent=False)
        self.register_buffer("faces", core.faces.long().clone(), persistent=False)

        # Rest pose at average shape, SMPL axes.
        with torch.no_grad():
            eye = torch.eye(4).expand(1, core.bone_count, 4, 4)
            out = core(pose_parameters=eye, phenotype_kwargs=torch.full((1, 6), 0.5))
            rest_v = out["vertices"][0] @ AXES.T
            rest_j = out["bone_poses"][0, bone_of_joint, :3, 3] @ AXES.T
        # A-pose -> T-pose correction per limb (arms horizontal, legs vertical), and the bones it is conjugated into.
        parents = list(core.bone_parents)
        corr = torch.eye(3).repeat(core.bone_count, 1, 1)
        chain = torch.zeros(core.bone_count, dtype=torch.long)  # 1 + index of the limb a bone descends from
        for side, (root, end, target) in enumerate(REST_CORRECTIONS):
            Q = _rotation_between(rest_j[end] - rest_j[root], torch.tensor(target))
            root_bone = int(bone_of_joint[root])
            corr[root_bone] = AXES.T @ Q @ AXES  # in Anny axes
            for b in range(core.bone_count):
                a = b
                while a >= 0 and a != root_bone:
                    a = parents[a] if a > 0 else -1
                if a >= 0:
                    chain[b] = side + 1
        self.register_buffer("rest_correction", corr, persistent=False)
        self.register_buffer("chain_of_bone", chain, persistent=False)
        self.register_buffer(
            "chain_roots", bone_of_joint[[r for r, _, _ in REST_CORRECTIONS]].clone(), persistent=False
        )
        # Corrected rest (T-pose) vertices and joints.
        self.register_buffer("v_template_rest", torch.zeros_like(rest_v), persistent=False)
        with torch.no_grad():
            v, j = self._forward_local(torch.zeros(1, 6), torch.zeros(1, NUM_BODY_POSE, 3))
        self.v_template_rest.copy_(v[0])
        self.register_buffer("j_template_rest", j[0].clone(), persistent=False)

        # Parts: the SMPL joint whose bones dominate each vertex's skinning weights.
        joint_of_bone = torch.full((core.bone_count,), -1, dtype=torch.long)
        joint_of_bone[bone_of_joint] = torch.arange(NUM_JOINTS)
        for b in range(core.bone_count):
            a = b
            while joint_of_bone[a] < 0:
                a = parents[a]
            joint_of_bone[b] = joint_of_bone[a]
        idx, w = core.vertex_bone_indices.long(), core.vertex_bone_weights
        score = torch.zeros(idx.shape[0], NUM_JOINTS).scatter_add_(1, joint_of_bone[idx], w.float())
        self.parts = parts_from_weights(score.argmax(1), self.v_template_rest, self.faces, self.j_template_rest[0])

    def sample_betas(self, rng, n: int, scale: float):
        """Adults only: Anny's age phenotype spans newborns to elders, so its beta is kept in [-0.2, 1.2]."""
        b = rng.normal(0.0, scale, (n, self.num_betas))
        b[:, 0] = rng.normal(0.0, 2.0, n)  # gender: both ends well represented
        b[:, 1] = rng.uniform(-0.2, 1.2, n)  # age
        return b

    def _forward_local(
        self,
        betas: torch.Tensor,
        body_pose: torch.Tensor,
        with_vertices: bool = True,
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        pose = self._bone_rotations(body_pose)
        phen = torch.sigmoid(betas).to(torch.float32)
        if with_vertices:
            out = self._core(pose_parameters=pose, phenotype_kwargs=phen)
            bone_poses = out["bone_poses"]
            verts = out["vertices"] @ self.axes.to(body_pose.dtype).T  # rows: x_smpl^T = x_anny^T C^T
        else:  # forward kinematics only: the rest skeleton from the blend shapes, no skinning
            bone_poses = self._posed_bones(pose, self._rest_skeleton(phen))
            verts = None
        return verts, self._joints_of_bones(bone_poses, body_pose.dtype)

    def _rest_skeleton(self, phen: torch.Tensor) -> torch.Tensor:
        """The rest bone poses ``(B, bones, 4, 4)`` of Anny phenotypes ``phen (B, 6)`` (float32)."""
        none = phen.new_zeros(phen.shape[0], 0)
        return _rest_bone_poses(self._core, self._core._get_phenotype_blendshape_coefficients(phen, none, none))

    def _bone_rotations(self, body_pose: torch.Tensor) -> torch.Tensor:
        """Anny's pose parameters ``(B, bones, 4, 4)`` of SMPL axis-angle ``body_pose (B, 21, 3)``."""
        core = self._core
        B = body_pose.shape[0]
        C = self.axes.to(body_pose.dtype)
        R = axis_angle_to_matrix(body_pose)  # (B, 21, 3, 3), SMPL axes
        R = C.T @ R @ C  # Anny axes
        nb = core.bone_count
        D = torch.eye(3, dtype=R.dtype, device=R.device).repeat(B, nb, 1, 1)
        D = D.index_copy(1, self.bone_of_joint[1:], R)
        # Limb roots: D Q; their descendants: Q^T D Q, with Q the correction stored on the limb's root bone.
        Q = self.rest_correction.to(R.dtype)
        in_chain = self.chain_of_bone > 0
        limb_root = torch.cat([torch.arange(nb, device=R.device)[:, None], self.chain_roots[None].expand(nb, -1)], 1)
        Qc = Q[limb_root.gather(1, self.chain_of_bone[:, None])[:, 0]][None]  # (1, nb, 3, 3)
        is_root = torch.zeros(nb, dtype=torch.bool, device=R.device)
        is_root[self.chain_roots] = True
        D = torch.where(
            is_root[None, :, None, None],
            D @ Qc,
            torch.where(in_chain[None, :, None, None], Qc.transpose(-1, -2) @ D @ Qc, D),
        )
        pose = torch.zeros(B, nb, 4, 4, dtype=R.dtype, device=R.device)
        pose[:, :, :3, :3] = D
        pose[:, :, 3, 3] = 1.0
        return pose

    def _posed_bones(self, pose: torch.Tensor, rest_bone_poses: torch.Tensor) -> torch.Tensor:
        """Forward kinematics: the posed bones ``(B, bones, 4, 4)`` of ``pose`` on the rest skeleton."""
        return self._core.get_bone_transforms(pose, rest_bone_poses)[1]

    def _joints_of_bones(self, bone_poses: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
        """The 22 joints ``(B, 22, 3)`` in SMPL axes: the heads of their bones."""
        return bone_poses[:, self.bone_of_joint, :3, 3] @ self.axes.to(dtype).T

    batches_videos_exactly = True

    def joints_of_videos(self, betas: torch.Tensor, body_pose: torch.Tensor, frames: list[int]) -> torch.Tensor:
        """:meth:`BodyModel.joints_of_videos` in one batch, bit for bit one video at a time.

        What rounds differently in a batch of another size is in the rest skeleton: its matrix products with the
        blend shapes, its ``sigmoid`` and ``atan2`` (whose SIMD kernels round by an element's position). Those run
        on each video's own ``T_v`` rows, as one video's forward runs them (:func:`_rest_skeleton_of_videos`). The
        rest of the skeleton, the pose's rotations and the forward kinematics round the same in any batch
        (elementwise products and sums, ``sin`` and ``cos``), so they run once on all ``N`` frames."""
        self._check_videos(betas, body_pose, frames)
        dtype = self.dtype
        phen = [torch.sigmoid(betas[v].to(dtype)[None].expand(t, -1)).to(torch.float32) for v, t in enumerate(frames)]
        rest = _rest_skeleton_of_videos(self._core, phen)
        joints = self._joints_of_bones(self._posed_bones(self._bone_rotations(body_pose.to(dtype)), rest), dtype)
        zero = torch.zeros(joints.shape[0], 3, dtype=dtype, device=joints.device)
        return _placed(joints, axis_angle_to_matrix(zero), zero)
