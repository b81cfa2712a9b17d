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


def raycast(x, y, z, u, v, fx, fy, cx, cy, width: int, height: int):
    """Nearest triangle per pixel, same contract as ``_zbuffer.zbuffer``.

    x, y, z: (3, M) camera-frame vertex coordinates of the (near-clipped)
    triangles; u, v: (3, M) their screen coordinates (for the ray bounding box).
    """
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    empty = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    m = x.shape[1]
    if m == 0:
        return empty
    j0 = int(max(0, np.floor(u.min() - 0.5)))
    j1 = int(min(width - 1, np.ceil(u.max() - 0.5)))
    i0 = int(max(0, np.floor(v.min() - 0.5)))
    i1 = int(min(height - 1, np.ceil(v.max() - 0.5)))
    if j1 < j0 or i1 < i0:
        return empty
    verts = np.empty((m, 3, 3), dtype=np.float32)  # triangle soup
    for k in range(3):
        verts[:, k, 0] = x[k]
        verts[:, k, 1] = y[k]
        verts[:, k, 2] = z[k]
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, verts.reshape(-1, 3), np.arange(3 * m, dtype=np.int32).reshape(-1, 3))
    jj = (np.arange(j0, j1 + 1, dtype=np.float64) + 0.5 - cx) / fx
    ii = (np.arange(i0, i1 + 1, dtype=np.float64) + 0.5 - cy) / fy
    d = np.empty((len(ii), len(jj), 3), dtype=np.float32)
    d[..., 0] = jj[None, :]
    d[..., 1] = ii[:, None]
    d[..., 2] = 1.0
    prim = scene.run(np.zeros((d.shape[0] * d.shape[1], 3), np.float32), d.reshape(-1, 3))
    prim = prim.reshape(len(ii), len(jj))
    r, c = np.nonzero(prim >= 0)
    pix = (r + i0) * width + (c + j0)
    return pix.astype(np.int64), prim[r, c].astype(np.int64)
