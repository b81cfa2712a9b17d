"""SMPL, SMPL+H and SMPL-X bodies through the ``smplx`` package, for users who own the licensed model files.

SMPL+H (``kind="smplh"``, BEHAVE's body; the MANO v1.2 ``SMPLH_*.pkl`` or ``.npz`` files) is used with flat
hands: the hand joints stay at zero rotation (``flat_hand_mean``), since the pipeline estimates and scores the 22
body joints only. BEHAVE's fits carry hand poses; the truth meshes of :mod:`hoi.data.behave` drop them, a small
difference at the fingers.

Model files are read without running arbitrary pickle code: ``.pkl`` files go through
:func:`hoi.io.safe_pickle.safe_load_pickle` (numpy, scipy sparse and chumpy arrays only), ``.npz`` files through
``numpy.load(allow_pickle=False)``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import torch

from hoi.body.base import BodyModel, parts_from_weights
from hoi.io.safe_pickle import safe_load_pickle
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

REQUIRED_KEYS = ("v_template", "shapedirs", "posedirs", "J_regressor", "kintree_table", "weights", "f")
#: what SMPL+H adds (the hand PCA, unused with flat hands but read by ``smplx``)
SMPLH_KEYS = ("hands_componentsl", "hands_componentsr", "hands_meanl", "hands_meanr")
KINDS = ("smpl", "smplh", "smplx")


def load_model_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read an SMPL/SMPL-X model file (``.pkl`` or ``.npz``) into numpy arrays, safely.

    Raises:
        FileNotFoundError: no such file (the message says where to put the licensed file).
        ValueError: a required array is missing or the format is unknown.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"SMPL/SMPL-X model file not found: {path} (download it from the SMPL or "
            "SMPL-X website after accepting its licence, and set body.model_path)"
        )
    if path.suffix == ".pkl":
        data = safe_load_pickle(path)
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected a dict of arrays, got {type(data).__name__}")
    elif path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except ValueError as e:
            raise ValueError(f"{path}: holds pickled objects, refusing to load them ({e})") from None
    else:
        raise ValueError(f"{path}: unknown model format {path.suffix!r} (expected .pkl or .npz)")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"{path}: not an SMPL-family model file, missing {missing}")
    out = {}
    for k, v in data.items():
        if hasattr(v, "toarray"):  # scipy sparse J_regressor
            v = v.toarray()
        out[k] = np.asarray(v) if not isinstance(v, str) else v
    return out


class _KinematicJointsOnly(torch.nn.Module):
    def forward(self, vertices: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
        return joints.clone()  # a copy: smplx adds transl to it in place, which must not touch its autograd inputs


class SMPLBody(BodyModel):
    """SMPL (``kind="smpl"``), SMPL+H (``"smplh"``) or SMPL-X (``"smplx"``) body through ``smplx``, in the body
    frame.

    Args:
        model_path: the ``.pkl``/``.npz`` model file.
        kind: ``"smpl"``, ``"smplh"`` or ``"smplx"``.
        num_betas: shape parameters used (10 by default).
    """

    def __init__(self, model_path: str | os.PathLike, kind: str = "smpl", num_betas: int = 10):
        super().__init__()
        import smplx

        if kind not in KINDS:
            raise ValueError(f"unknown SMPL-family kind {kind!r}; expected one of {KINDS}")
        self.kind, self.num_betas, self.model_path = kind, int(num_betas), Path(model_path)
        arrays = load_model_arrays(model_path)
        if kind == "smplh" and (missing := [k for k in SMPLH_KEYS if k not in arrays]):
            raise ValueError(f"{model_path}: not an SMPL+H model file, missing {missing}")
        n_shape = arrays["shapedirs"].shape[-1]
        if kind == "smplx":
            n_shape = min(n_shape, 300)
        if self.num_betas > n_shape:
            raise ValueError(f"{model_path}: num_betas={num_betas} but the model has {n_shape} shape components")
        common = dict(
            num_betas=self.num_betas,
            create_betas=False,
            create_global_orient=False,
            create_body_pose=False,
            create_transl=False,
        )
        if kind == "smpl":
            self.smpl = smplx.SMPL(
                model_path=str(Path(model_path).parent), data_struct=smplx.utils.Struct(**arrays), **common
            )
        elif kind == "smplh":
            self.smpl = smplx.SMPLH(
                model_path=str(Path(model_path).parent),
                data_struct=smplx.utils.Struct(**arrays),
                use_pca=False,
                flat_hand_mean=True,
                create_left_hand_pose=False,
                create_right_hand_pose=False,
                **common,
            )
        else:
            with tempfile.TemporaryDirectory() as tmp:  # hand smplx a pickle-free npz of the safe arrays
                npz = Path(tmp) / "SMPLX_NEUTRAL.npz"
                np.savez(npz, **{k: v for k, v in arrays.items() if isinstance(v, np.ndarray) and v.dtype != object})
                self.smpl = smplx.SMPLX(
                    model_path=str(npz),
                    use_pca=False,
                    create_left_hand_pose=False,
                    create_right_hand_pose=False,
                    create_expression=False,
                    create_jaw_pose=False,
                    create_leye_pose=False,
                    create_reye_pose=False,
                    num_expression_coeffs=10,
                    **common,
                )
        # Only the 22 kinematic body joints are used: skip smplx's extra vertex-picked keypoints (nose, toes...).
        self.smpl.vertex_joint_selector = _KinematicJointsOnly()
        self.register_buffer("faces", torch.as_tensor(np.asarray(arrays["f"], dtype=np.int64)), persistent=False)
        with torch.no_grad():
            self.register_buffer("v_template_rest", torch.zeros(self.smpl.v_template.shape), persistent=False)
            v, j = self._forward_local(torch.zeros(1, self.num_betas), torch.zeros(1, NUM_BODY_POSE, 3))
            self.v_template_rest.copy_(v[0])
            self.register_buffer("j_template_rest", j[0].clone(), persistent=False)
        parents = np.asarray(arrays["kintree_table"][0]).astype(np.int64)
        parents[0] = -1
        dominant = np.asarray(arrays["weights"]).argmax(1)
        for _ in range(len(parents)):  # hands/face joints -> their first ancestor among the 22 body joints
            dominant = np.where(dominant >= NUM_JOINTS, parents[dominant], dominant)
        self.parts = parts_from_weights(
            torch.as_tensor(dominant), self.v_template_rest, self.faces, self.j_template_rest[0]
        )

    def _forward_local(
        self,
        betas: torch.Tensor,
        body_pose: torch.Tensor,
        with_vertices: bool = True,
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        B = betas.shape[0]
        pose = body_pose.reshape(B, -1)
        if self.kind == "smpl":  # SMPL has 23 body joints: the two hand joints stay at rest
            pose = torch.cat([pose, pose.new_zeros(B, 6)], 1)
        extra = {}
        if self.kind == "smplh":
            extra = dict(left_hand_pose=pose.new_zeros(B, 45), right_hand_pose=pose.new_zeros(B, 45))
        if self.kind == "smplx":
            z = pose.new_zeros(B, 3)
            extra = dict(
                jaw_pose=z,
                leye_pose=z,
                reye_pose=z,
                left_hand_pose=pose.new_zeros(B, 45),
                right_hand_pose=pose.new_zeros(B, 45),
                expression=pose.new_zeros(B, 10),
            )
        out = self.smpl(
            betas=betas, body_pose=pose, global_orient=pose.new_zeros(B, 3), transl=pose.new_zeros(B, 3), **extra
        )
        joints = out.joints[:, :NUM_JOINTS]
        pelvis = joints[:, :1]
        return out.vertices - pelvis, joints - pelvis
