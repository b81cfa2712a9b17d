"""Software renderer for meshes in the camera frame: silhouettes, depth, face ids,
barycentrics, correspondence maps and Lambertian-shaded RGB frames.

Camera and pixel convention (OpenCV pinhole)
--------------------------------------------
* Camera frame: x right, y down, z forward (looking along +z), metres.
* A camera-frame point ``(X, Y, Z)`` with ``Z > 0`` projects to continuous image
  coordinates ``u = fx * X / Z + cx`` (horizontal, to the right) and
  ``v = fy * Y / Z + cy`` (vertical, down).
* Pixel ``(row i, col j)`` covers the square ``j <= u < j + 1``, ``i <= v < i + 1``
  and is sampled at its centre ``(u, v) = (j + 0.5, i + 0.5)``. So the image spans
  ``u in [0, width]``, ``v in [0, height]``; the optical axis hits ``(cx, cy)``
  (``cx = width / 2`` puts it on the boundary between the two middle columns).
  A projected point ``(u, v)`` lies in pixel ``(int(floor(v)), int(floor(u)))``.
  Arrays are indexed ``[i, j]`` = ``[row, col]`` = ``[v, u]``.
* A pixel is covered by a triangle when its centre lies in the closed projected
  triangle. The z-buffer computes the crossing of an edge shared by two triangles
  bit-identically for both, so meshes have no cracks; a centre exactly on a
  shared edge is covered by both and the depth test (then the lower face index)
  picks one. Both sides of a triangle are rendered (no back-face culling).
* The pixel ray of ``(i, j)`` is ``t * ((j + 0.5 - cx)/fx, (i + 0.5 - cy)/fy, 1)``;
  ``depth`` is the camera-frame ``z`` of the hit (not the distance along the ray).
* Near plane: geometry with ``z < near`` (default 1e-3 m) is clipped away;
  triangles crossing the plane are cut along it (not dropped), triangles entirely
  behind it are dropped. There is no far plane.

API
---
``rasterize(meshes, fx, fy, cx, cy, width, height, *, near=1e-3, backend="auto")``
    -> :class:`Fragments` (``depth``, ``face_id``, ``instance_id``, ``bary``,
    ``mask(k)``, ``covered``, ``visible_faces(k)``).
``interpolate(fragments, k, vertex_attr, fill=0.0)`` -> (H, W, C) per-pixel
    attribute of mesh ``k`` (e.g. object coordinates = correspondence map).
``shade(fragments, meshes, colors, light_dir=..., ambient=..., background=None)``
    -> (H, W, 3) uint8 RGB.
``render(meshes, colors, fx, fy, cx, cy, width, height, *, supersample=1, ...)``
    -> rasterise + shade (optionally anti-aliased by supersampling).

Backends: ``"zbuffer"`` (default; a vectorised numpy scanline z-buffer, ~19 ms for
a 512x512 frame of a 14k-vertex body and a 2.5k-vertex object on 2 CPU cores) and
``"embree"`` (one Embree primary ray per pixel, ~3.5x slower mostly because the
scene is rebuilt per call; see benchmarks/bench_render.py). They agree on
visibility up to ties on edges; the depth and barycentrics of the winning face are
recomputed the same way (float64 ray / triangle intersection) for both, so
``depth`` is exact to float32 and ``bary`` reproduces the hit point.
"""

from .raster import BACKENDS, DEFAULT_NEAR, Fragments, interpolate, rasterize
from .shading import DEFAULT_AMBIENT, DEFAULT_LIGHT_DIR, render, shade, vertex_normals

__all__ = [
    "BACKENDS",
    "DEFAULT_AMBIENT",
    "DEFAULT_LIGHT_DIR",
    "DEFAULT_NEAR",
    "Fragments",
    "interpolate",
    "rasterize",
    "render",
    "shade",
    "vertex_normals",
]
