"""Annotation throughput: frames/s of the per-video body refit, against the same refit posing the full mesh.

The refit only needs the 22 joints, so it runs Anny's forward kinematics without skinning; the peer is the
naive version that skins all 13,718 vertices at every step (what calling the body model as-is would do).
Run: ``python benchmarks/bench_annotate.py [--frames 9] [--steps 80]``.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

import numpy as np
import torch

from hoi.annotate.body_fit import refit_body
from hoi.annotate.pipeline import annotation_intrinsics
from hoi.body import build_body_model
from hoi.geometry import look_at


def synthetic_video(body, T: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    K = annotation_intrinsics(256, 256, 55)
    betas = rng.normal(0, 0.7, 6)
    pose = rng.normal(0, 0.25, (1, 21, 3)).repeat(T, 0)
    eye = np.array([1.5, 0.4, 4.5])
    R = np.repeat(look_at(torch.as_tensor(eye), torch.zeros(3, dtype=torch.float64)).numpy()[None], T, 0)
    cam_T = -np.einsum("tij,j->ti", R, eye)
    with torch.no_grad():
        j = (
            body(
                torch.as_tensor(np.repeat(betas[None], T, 0), dtype=torch.float32),
                torch.as_tensor(pose, dtype=torch.float32),
            )
            .joints.double()
            .numpy()
        )
    jc = j @ R.transpose(0, 2, 1) + cam_T[:, None]
    kp = jc[..., :2] / jc[..., 2:] * K[:2] + K[2:] + rng.normal(0, 1.0, (T, 22, 2))
    return dict(
        keypoints=kp,
        conf=np.full((T, 22), 0.9),
        K=K,
        init_betas=betas + rng.normal(0, 0.3, (T, 6)),
        init_pose=pose + rng.normal(0, 0.12, pose.shape),
        init_cam_R=R,
        init_cam_T=cam_T * [1, 1, 1.15],
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=9)
    ap.add_argument("--steps", type=int, default=80)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(2)
    body = build_body_model("anny")
    video = synthetic_video(body, args.frames)

    def run():
        t = time.perf_counter()
        for _ in range(args.repeats):
            fit = refit_body(body, steps=args.steps, **video)
        return (time.perf_counter() - t) / args.repeats, fit

    t_fast, fit = run()
    original = body.forward
    with mock.patch.object(body, "forward", lambda *a, with_vertices=True, **k: original(*a, **k)):
        t_peer, _ = run()  # the same refit, skinning every vertex at every step
    fps, fps_peer = args.frames / t_fast, args.frames / t_peer
    print(f"body refit, {args.frames} frames x {args.steps} Adam steps, {torch.get_num_threads()} threads:")
    print(
        f"  joints-only forward kinematics: {fps:7.1f} frames/s ({t_fast:.2f} s per video), "
        f"2D error {fit.residual_px_init.mean():.1f} -> {fit.residual_px.mean():.1f} px"
    )
    print(f"  full mesh every step (peer):    {fps_peer:7.1f} frames/s ({t_peer:.2f} s per video)")
    print(f"  ratio: {fps / fps_peer:.2f}x")


if __name__ == "__main__":
    main()
