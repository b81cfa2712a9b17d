"""Benchmark of hoi.occlusion.occlusion_bits: a ~14k-vertex Anny body in a random pose and a ~2.4k-vertex
object (the bicycle template, beside and partly in front of the body) at 256x256 and 512x512.

Run: ``python benchmarks/bench_occlusion.py [--frames 6] [--repeats 3] [--sizes 256 512]``.

Measured in this process, on the same frames, best of ``--repeats`` passes (the cores may be shared):

* ``occlusion_bits`` (default ``visibility="pixel"``: two rasterisations + vectorised per-vertex lookups);
* ``occlusion_bits(visibility="ray")`` (the same silhouettes, exact per-vertex Embree visibility rays);
* the peer: the naive per-vertex ray-cast reference written with trimesh's Embree ray caster
  (``trimesh.ray.ray_pyembree.RayMeshIntersector``; scenes built per frame since the meshes move): for every
  vertex the pixel-centre ray of its pixel against the body and against the object (silhouette membership and
  the own mesh's first-hit depth), then the same front/back and mask rules -- the usual way to get these bits
  without a rasteriser;
* for the design choice "amodal silhouettes": the cost of the two single-mesh rasterisations used, against one
  joint rasterisation (instance ids) that would still need both of them for the amodal silhouettes.

Prints frames/s and the ratios, and how often the bits of the fast path agree with the peer's and with the
exact-visibility variant.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from hoi.body import build_body_model
from hoi.objects import load_template
from hoi.occlusion import occlusion_bits
from hoi.render import rasterize

torch.set_num_threads(1)


def frames(n: int, size: int, seed: int = 0):
    """n frames: (body verts cam, body faces, object verts cam, object faces, K, person mask, object mask)."""
    rng = np.random.default_rng(seed)
    body = build_body_model("anny")
    bf = body.faces.numpy()
    tmpl = load_template("bicycle")
    of = np.asarray(tmpl.faces)
    out = []
    for _ in range(n):
        pose = torch.tensor(0.3 * rng.standard_normal((1, 21, 3)), dtype=torch.float32)
        with torch.no_grad():
            bv = body(None, pose).vertices[0].double().numpy()
        a = np.pi / 2 + rng.normal(0, 0.3)  # bicycle length roughly along the body's x axis
        Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        ov = np.asarray(tmpl.vertices) @ Ry.T
        ov = ov + np.array([0.45, -0.95 - ov[:, 1].min(), 0.25]) + rng.normal(0, 0.05, 3)
        az = rng.uniform(-0.7, 0.7)
        Rc = np.diag([1.0, -1.0, -1.0]) @ np.array(
            [[np.cos(az), 0, -np.sin(az)], [0, 1, 0], [np.sin(az), 0, np.cos(az)]]
        )
        T = np.array([0.0, 0.0, 3.2])
        bvc, ovc = bv @ Rc.T + T, ov @ Rc.T + T
        f = 1.1 * size
        K = (f, f, size / 2, size / 2)
        fr = rasterize([(bvc, bf), (ovc, of)], *K, size, size)
        pm, om = fr.mask(0), fr.mask(1)
        flip = rng.random(pm.shape) < 0.05  # detector noise
        out.append((bvc, bf, ovc, of, K, pm ^ flip, om ^ (rng.random(om.shape) < 0.05)))
    return out


def trimesh_reference(bv, bf, ov, of, K, size, pm, om, tol=0.01):
    """The peer: per-vertex pixel-centre rays with trimesh + Embree, same rules as visibility="pixel"."""
    import trimesh
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    fx, fy, cx, cy = K
    inter = [RayMeshIntersector(trimesh.Trimesh(v, f, process=False)) for v, f in ((bv, bf), (ov, of))]
    res = []
    for k, (v, mask) in enumerate(((bv, pm), (ov, om))):
        z = v[:, 2]
        u, w = fx * v[:, 0] / z + cx, fy * v[:, 1] / z + cy
        inside = np.flatnonzero((z > 1e-3) & (u >= 0) & (u < size) & (w >= 0) & (w < size))
        col, row = np.floor(u[inside]).astype(int), np.floor(w[inside]).astype(int)
        d = np.stack([(col + 0.5 - cx) / fx, (row + 0.5 - cy) / fy, np.ones(len(inside))], 1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.zeros_like(d)
        first = []
        for it in inter:
            loc, ri, _ = it.intersects_location(o, d, multiple_hits=False)
            zz = np.full(len(d), np.inf)
            zz[ri] = loc[:, 2]
            first.append(zz)
        overlap = np.isfinite(first[0]) & np.isfinite(first[1])
        front = z[inside] <= first[k] + tol
        bits = np.zeros(len(v), bool)
        bits[inside] = overlap & (front != mask[row, col])
        res.append(bits)
    return tuple(res)


def timed(fn, data, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = [fn(*x) for x in data]
        best = min(best, time.perf_counter() - t0)
    return len(data) / best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512])
    args = ap.parse_args()
    for size in args.sizes:
        data = frames(args.frames, size)
        nb, no = len(data[0][0]), len(data[0][2])
        print(
            f"\n== {size}x{size}: body {nb} vertices / {len(data[0][1])} faces, object {no} vertices / "
            f"{len(data[0][3])} faces, {args.frames} frames, best of {args.repeats}"
        )

        def fast(bv, bf, ov, of, K, pm, om):
            return occlusion_bits(bv, bf, ov, of, K, size, size, pm, om)

        def ray(bv, bf, ov, of, K, pm, om):
            return occlusion_bits(bv, bf, ov, of, K, size, size, pm, om, visibility="ray")

        def peer(bv, bf, ov, of, K, pm, om):
            return trimesh_reference(bv, bf, ov, of, K, size, pm, om)

        def two_renders(bv, bf, ov, of, K, pm, om):
            rasterize([(bv, bf)], *K, size, size)
            rasterize([(ov, of)], *K, size, size)

        def joint_render(bv, bf, ov, of, K, pm, om):
            rasterize([(bv, bf), (ov, of)], *K, size, size)

        fps_fast, out_fast = timed(fast, data, args.repeats)
        fps_ray, out_ray = timed(ray, data, args.repeats)
        fps_peer, out_peer = timed(peer, data, args.repeats)
        fps_two, _ = timed(two_renders, data, args.repeats)
        fps_joint, _ = timed(joint_render, data, args.repeats)

        def agreement(a, b):
            body = np.mean([np.mean(x[0] == y[0]) for x, y in zip(a, b)])
            obj = np.mean([np.mean(x[1] == y[1]) for x, y in zip(a, b)])
            return body, obj

        nbits = np.mean([x[0].sum() + x[1].sum() for x in out_fast])
        print(
            f"occlusion_bits (pixel)        {fps_fast:7.1f} frames/s  ({1e3 / fps_fast:6.1f} ms/frame; "
            f"{nbits:.0f} bits set per frame)"
        )
        print(f"occlusion_bits (ray)          {fps_ray:7.1f} frames/s  ({1e3 / fps_ray:6.1f} ms/frame)")
        print(f"peer: trimesh/Embree per-vertex rays {fps_peer:7.1f} frames/s  ({1e3 / fps_peer:6.1f} ms/frame)")
        print(f"ratio pixel / peer: {fps_fast / fps_peer:.2f}x   ray / peer: {fps_ray / fps_peer:.2f}x")
        print(
            f"  of which rasterisation: 2 single-mesh renders {1e3 / fps_two:.1f} ms vs one joint render "
            f"{1e3 / fps_joint:.1f} ms (the joint one would be a third render: amodal silhouettes need both)"
        )
        ab, ao = agreement(out_fast, out_peer)
        print(f"agreement pixel vs peer (same rules): body {100 * ab:.3f}%  object {100 * ao:.3f}%")
        ab, ao = agreement(out_fast, out_ray)
        print(f"agreement pixel vs exact-visibility (ray): body {100 * ab:.3f}%  object {100 * ao:.3f}%")


if __name__ == "__main__":
    main()
