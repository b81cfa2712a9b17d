"""Benchmark of hoi.render: 512x512 frames of a ~14k-vertex body + 2.5k-vertex object.

Run: ``python benchmarks/bench_render.py [--frames N] [--size 512]``.

Prints the mean ms per frame of ``rasterize`` for each backend of hoi.render and
for the peer, trimesh's Embree ray caster (``trimesh.ray.ray_pyembree``: scene
built per frame, one first-hit ray per pixel with return_locations, the usual way
to get a depth/face-id map out of trimesh), all measured in this process, with
the ratios against the default backend. The scene cost of the Embree paths is
reported separately too.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

from hoi.render import rasterize, shade


def _ellipsoid(a, b, radius, subdivisions):
    """Ellipsoid (a subdivided icosphere) spanning the segment a-b with the given radius."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    h = float(np.linalg.norm(b - a))
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    m.vertices *= [radius, radius, 0.5 * h + radius]
    m.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], (b - a) / h))
    m.apply_translation(0.5 * (a + b))
    return m


def body_mesh() -> trimesh.Trimesh:
    """A ~14k-vertex, ~27k-face stick-figure body (y up, metres) made of ellipsoids.

    Like a body-model mesh its triangles are small and fairly uniform (a few
    pixels each at 512x512).
    """
    parts = [
        _ellipsoid([0, 0.2, 0], [0, 0.55, 0], 0.17, 4),  # chest
        _ellipsoid([0, -0.05, 0], [0, 0.25, 0], 0.15, 4),  # belly / pelvis
        _ellipsoid([0, 0.72, 0], [0, 0.84, 0], 0.1, 4),  # head
    ]
    for s in (-1, 1):
        parts += [
            _ellipsoid([0.2 * s, 0.5, 0], [0.45 * s, 0.25, 0.1], 0.05, 3),  # upper arm
            _ellipsoid([0.45 * s, 0.25, 0.1], [0.5 * s, 0.0, 0.3], 0.045, 3),  # forearm
            _ellipsoid([0.1 * s, -0.05, 0], [0.12 * s, -0.48, 0.05], 0.075, 3),  # thigh
            _ellipsoid([0.12 * s, -0.48, 0.05], [0.13 * s, -0.9, -0.02], 0.06, 3),  # shin
            _ellipsoid([0.5 * s, -0.02, 0.32], [0.51 * s, -0.1, 0.36], 0.04, 2),  # hand
            _ellipsoid([0.13 * s, -0.93, 0.0], [0.14 * s, -0.94, 0.15], 0.04, 2),  # foot
        ]
    return trimesh.util.concatenate(parts)


def _capsule(a, b, radius, count):
    """Capsule mesh between points a and b (trimesh's: a long-strip cylinder part)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    h = float(np.linalg.norm(b - a))
    m = trimesh.creation.capsule(height=h, radius=radius, count=count)
    zc = 0.5 * (m.vertices[:, 2].max() + m.vertices[:, 2].min())
    m.apply_translation([0, 0, -zc])
    m.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], (b - a) / h))
    m.apply_translation(0.5 * (a + b))
    return m


def object_mesh() -> trimesh.Trimesh:
    """A ~2.5k-vertex object (a bat-like capsule) held in front of the body."""
    return _capsule([0.45, 0.0, 0.35], [0.1, 0.6, 0.55], 0.04, (50, 50))


def scene(size: int, distance: float = 3.0):
    body = body_mesh()
    obj = object_mesh()
    # camera `distance` m in front of the body, looking at it; body y up -> camera y down
    R = np.diag([1.0, -1.0, -1.0])
    T = np.array([0.0, 0.0, distance])
    meshes = [(body.vertices @ R.T + T, body.faces), (obj.vertices @ R.T + T, obj.faces)]
    f = 1.2 * size
    return meshes, (f, f, size / 2, size / 2, size, size)


def time_it(fn, frames: int, warmup: int = 2) -> tuple[float, float]:
    """(mean, median) ms per call over `frames` timed calls."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(frames):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.mean(ts) * 1e3), float(np.median(ts) * 1e3)


def trimesh_peer(meshes, cam):
    """trimesh + Embree: scene built per frame, one first-hit ray per pixel."""
    fx, fy, cx, cy, w, h = cam
    mesh = trimesh.util.concatenate([trimesh.Trimesh(v, f, process=False) for v, f in meshes])
    inter = trimesh.ray.ray_pyembree.RayMeshIntersector(mesh)
    jj, ii = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    d = np.stack([(jj - cx) / fx, (ii - cy) / fy, np.ones_like(jj)], -1).reshape(-1, 3)
    o = np.zeros_like(d)
    tri, ray, loc = inter.intersects_id(o, d, multiple_hits=False, return_locations=True)
    depth = np.full(w * h, np.inf)
    depth[ray] = loc[:, 2]
    return tri, ray, depth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--distance", type=float, default=3.0, help="camera distance in m (smaller: close-up)")
    args = ap.parse_args()
    meshes, cam = scene(args.size, args.distance)
    nv = [len(v) for v, _ in meshes]
    nf = [len(f) for _, f in meshes]
    print(
        f"scene: body {nv[0]} vertices / {nf[0]} faces, object {nv[1]} vertices / {nf[1]} faces, "
        f"{args.size}x{args.size}, camera at {args.distance} m, {args.frames} frames"
    )
    fr = rasterize(meshes, *cam)
    print(f"coverage: {fr.covered.mean() * 100:.1f}% of the pixels")

    # sanity: the peer sees the same faces
    tri_p, ray_p, _ = trimesh_peer(meshes, cam)
    offset = np.where(fr.instance_id == 1, len(meshes[0][1]), 0)
    ours = np.where(fr.covered, fr.face_id + offset, -1).ravel()
    peer = np.full(ours.shape, -1)
    peer[ray_p] = tri_p
    either = (ours >= 0) | (peer >= 0)
    print(f"face-id agreement with the peer: {(ours == peer)[either].mean() * 100:.2f}% of covered pixels")

    res = {}
    res["hoi zbuffer (default)"] = time_it(lambda: rasterize(meshes, *cam, backend="zbuffer"), args.frames)
    res["hoi embree"] = time_it(lambda: rasterize(meshes, *cam, backend="embree"), args.frames)
    res["peer: trimesh ray_pyembree"] = time_it(lambda: trimesh_peer(meshes, cam), max(5, args.frames // 3))

    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    tri = np.concatenate([v[f] for v, f in meshes]).astype(np.float32)

    def build():
        s = rtcore_scene.EmbreeScene()
        TriangleMesh(s, tri.reshape(-1, 3), np.arange(len(tri) * 3, dtype=np.int32).reshape(-1, 3))
        s.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))  # forces the commit

    build_ms = time_it(build, args.frames)[0]
    shade_ms = time_it(lambda: shade(fr, meshes, [(0.8, 0.6, 0.5), (0.3, 0.5, 0.9)]), args.frames)[0]

    base = res["hoi zbuffer (default)"][0]
    print(f"{'rasterize':32s} {'mean ms':>8s} {'median':>8s} {'mean vs default':>16s}")
    for k, (mean, med) in res.items():
        print(f"{k:32s} {mean:8.1f} {med:8.1f} {mean / base:15.2f}x")
    print(f"(embree scene build + commit alone: {build_ms:.1f} ms/frame; shade() of one frame: {shade_ms:.1f} ms)")


if __name__ == "__main__":
    main()
