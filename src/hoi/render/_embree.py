"""Embree backend: one primary ray per pixel through Intel Embree (``embreex``).

The scene is built once per call from the near-clipped triangles (one Embree
geometry holding all meshes). Rays are cast only for the pixels inside the
screen bounding box of the geometry. Each ray starts at the camera centre with
the direction ``((u - cx)/fx, (v - cy)/fy, 1)`` through the pixel centre, so that
the hit distance is the camera-frame depth ``z``. Embree works in float32; the
caller recomputes depth and barycentrics of the winning triangle in float64.
"""

from __future__ import annotations

import numpy as np


def available() -> bool:
    try:
        import embreex.mesh_construction  # noqa: F401
        import embreex.rtcore_scene  # noqa: F401
    except Exception:  # pragma: no cover - depends on the install
        return False
    return True


def raycast(tri: np.ndarray, p: np.ndarray, fx, fy, cx, cy, width: int, height: int) -> np.ndarray:
    """Nearest triangle per pixel, same contract as ``_zbuffer.zbuffer``.

    tri: (M, 3, 3) camera-frame triangles (already near-clipped);
    p: (M, 3, 2) their screen coordinates (for the ray bounding box).
    """
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    out = np.full((height, width), -1, dtype=np.int64)
    if len(tri) == 0:
        return out
    u = p[..., 0]
    v = p[..., 1]
    with np.errstate(invalid="ignore"):
        j0 = int(max(0, np.floor(np.nanmin(u) - 0.5)))
        j1 = int(min(width - 1, np.ceil(np.nanmax(u) - 0.5)))
        i0 = int(max(0, np.floor(np.nanmin(v) - 0.5)))
        i1 = int(min(height - 1, np.ceil(np.nanmax(v) - 0.5)))
    if j1 < j0 or i1 < i0:
        return out
    scene = rtcore_scene.EmbreeScene()
    verts = np.ascontiguousarray(tri.reshape(-1, 3), dtype=np.float32)
    faces = np.arange(len(verts), dtype=np.int32).reshape(-1, 3)
    TriangleMesh(scene, verts, faces)
    jj = (np.arange(j0, j1 + 1, dtype=np.float64) + 0.5 - cx) / fx
    ii = (np.arange(i0, i1 + 1, dtype=np.float64) + 0.5 - cy) / fy
    d = np.empty((len(ii), len(jj), 3), dtype=np.float32)
    d[..., 0] = jj[None, :]
    d[..., 1] = ii[:, None]
    d[..., 2] = 1.0
    d = d.reshape(-1, 3)
    o = np.zeros_like(d)
    prim = scene.run(o, d)
    out[i0 : i1 + 1, j0 : j1 + 1] = prim.reshape(len(ii), len(jj))
    return out
