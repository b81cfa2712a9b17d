"""A tiny dataset in BEHAVE's layout, written from world-frame geometry the way the toolkit reads it (independent of
hoi.data.behave's conversion): sequences with per-Kinect colour images, masks, OpenPose keypoints, SMPL+H and
object fits, the Kinect calibration, a split file and an object mesh; plus the SMPL+H model file it was posed
with (a small 52-joint model in the MANO v1.2 layout, written here)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import cv2
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation
from test_body import SMPLH_PARENTS_52, _write_tiny_smpl

from hoi.data.behave import BODY25_TO_SMPL22

OBJECT = "boxsmall"
#: Kinect id -> (camera centre in the world, yaw of its view about the world's vertical); the world is Kinect 1's
#: colour camera (identity pose), y down as the Kinects' frames
KINECTS = {1: (np.zeros(3), 0.0), 0: (np.array([3.0, 0.0, 1.2]), -np.radians(55))}
FX = FY = 95.0
CX, CY = 47.5, 35.5  # OpenCV / Azure Kinect convention: pixel centres at integers
WIDTH, HEIGHT = 96, 72


def _dump(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=2)


def _world_to_camera(kinect: int) -> tuple[np.ndarray, np.ndarray]:
    centre, yaw = KINECTS[kinect]
    R = Rotation.from_euler("y", yaw).as_matrix()  # camera axes in the world: turned about y
    return R.T, -R.T @ centre


def write_behave_fixture(
    root: Path,
    model_path: Path,
    sequences: dict[str, str] | None = None,
    n_frames: int = 4,
    seed: int = 0,
) -> dict:
    """Write the fixture under ``root`` and the SMPL+H model at ``model_path``; returns what an independent check
    needs: ``{(seq, frame_id, kinect): {"joints_px", "object_px", "obj_R", "obj_t", ...}}`` in OpenCV pixels."""
    from hoi.body import build_body_model
    from hoi.render import rasterize, shade

    sequences = sequences or {"Date01_Sub01_boxsmall_hand": "train", "Date02_Sub02_boxsmall_lift": "test"}
    rng = np.random.default_rng(seed)
    _write_tiny_smpl(model_path, seed=2, parents=SMPLH_PARENTS_52, hands=True)
    body = build_body_model("smplh", model_path=model_path)
    faces_b = body.faces.numpy()
    box = trimesh.creation.box(extents=[0.42, 0.3, 0.24]).subdivide().subdivide()
    offset = np.array([0.05, -0.1, 0.2])  # the scan is not centred: the reader centres it at its vertex mean
    mesh_path = root / "objects" / OBJECT / f"{OBJECT}_f1000.ply"
    mesh_path.parent.mkdir(parents=True)
    trimesh.Trimesh(box.vertices + offset, box.faces, process=False).export(mesh_path)
    Vo = np.asarray(box.vertices) - np.asarray(box.vertices).mean(0)
    Fo = np.asarray(box.faces)
    for k in KINECTS:
        cal = {
            "color": {
                "fx": FX,
                "fy": FY,
                "cx": CX,
                "cy": CY,
                "width": WIDTH,
                "height": HEIGHT,
                "opencv": [CX, CY, FX, FY, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
            },
            "depth": {"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 32.0, "width": 64, "height": 64, "opencv": [0] * 14},
        }
        (root / "calibs/intrinsics" / str(k)).mkdir(parents=True)
        (root / "calibs/intrinsics" / str(k) / "calibration.json").write_text(json.dumps(cal))
        R_w2c, t_w2c = _world_to_camera(k)
        cfg = {"rotation": R_w2c.T.reshape(-1).tolist(), "translation": (-R_w2c.T @ t_w2c).tolist()}
        (root / "calibs/Date01/config" / str(k)).mkdir(parents=True)
        (root / "calibs/Date01/config" / str(k) / "config.json").write_text(json.dumps(cfg))
    expected = {}
    for seq in sequences:
        folder = root / "sequences" / seq
        folder.mkdir(parents=True)
        info = {
            "config": "../../calibs/Date01/config",
            "intrinsic": "../../calibs/intrinsics",
            "cat": OBJECT,
            "gender": "male",
            "empty": None,
            "kinects": sorted(KINECTS),
            "beta": None,
        }
        (folder / "info.json").write_text(json.dumps(info))
        betas = 0.5 * rng.standard_normal(10)
        for t in range(1, n_frames + 1):
            frame = folder / f"t{t:04d}.000"
            body_pose = 0.2 * rng.standard_normal((21, 3))
            R_go = Rotation.from_euler("x", np.pi) * Rotation.from_euler("y", rng.uniform(-0.6, 0.6))  # upright, y down
            trans = np.array([0.0, 0.0, 4.0]) + 0.1 * rng.standard_normal(3)
            pose = np.concatenate([R_go.as_rotvec(), body_pose.reshape(-1), 0.1 * rng.standard_normal(90)])
            _dump(frame / "person/fit02/person_fit.pkl", {"pose": pose, "betas": betas, "trans": trans})
            import torch

            with torch.no_grad():
                out = body(torch.as_tensor(betas[None], dtype=torch.float32), torch.as_tensor(body_pose[None]).float())
            Xb = out.vertices[0].double().numpy() @ R_go.as_matrix().T + trans
            Jb = out.joints[0].double().numpy() @ R_go.as_matrix().T + trans
            R_o = Rotation.from_rotvec(0.4 * rng.standard_normal(3)).as_matrix()
            t_o = Jb[21] + np.array([0.25, -0.3, -0.1]) + 0.03 * rng.standard_normal(3)
            _dump(
                frame / OBJECT / "fit01" / f"{OBJECT}_fit.pkl",
                {"angle": Rotation.from_matrix(R_o).as_rotvec(), "trans": t_o},
            )
            Xo = Vo @ R_o.T + t_o
            for k in KINECTS:
                R_w2c, t_w2c = _world_to_camera(k)
                b, o = Xb @ R_w2c.T + t_w2c, Xo @ R_w2c.T + t_w2c
                frag = rasterize([(b, faces_b), (o, Fo)], FX, FY, CX + 0.5, CY + 0.5, WIDTH, HEIGHT)
                rgb = shade(frag, [(b, faces_b), (o, Fo)], [(0.8, 0.6, 0.5), (0.2, 0.4, 0.9)], background=(40, 60, 50))
                cv2.imwrite(str(frame / f"k{k}.color.jpg"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                cv2.imwrite(str(frame / f"k{k}.person_mask.jpg"), (frag.mask(0) * 255).astype(np.uint8))
                cv2.imwrite(str(frame / f"k{k}.obj_rend_mask.jpg"), (frag.mask(1) * 255).astype(np.uint8))
                j = Jb @ R_w2c.T + t_w2c
                px = np.stack([FX * j[:, 0] / j[:, 2] + CX, FY * j[:, 1] / j[:, 2] + CY], 1)
                op = np.zeros((25, 3))
                for s, i in BODY25_TO_SMPL22.items():
                    op[i] = (*px[s], 0.9)
                (frame / f"k{k}.color.json").write_text(json.dumps({"body_joints": op.reshape(-1).tolist()}))
                expected[(seq, 30 * t, k)] = {
                    "joints_px": px,
                    "object_vertices_cam": o,
                    "obj_R_world": R_o,
                    "obj_t_world": t_o,
                    "R_go": R_go.as_matrix(),
                    "trans": trans,
                }
    split = {s: [q for q, sp in sequences.items() if sp == s] for s in ("train", "test")}
    (root / "split.json").write_text(json.dumps(split))
    return expected
