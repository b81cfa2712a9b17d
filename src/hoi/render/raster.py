"""Rasterisation of several triangle meshes at once (see the package docstring)."""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _embree, _zbuffer

DEFAULT_NEAR = 1e-3
BACKENDS = ("auto", "zbuffer", "embree")
_PIX_BLOCK = 8192


@dataclass(frozen=True, eq=False)
class Fragments:
    """Per-pixel result of :func:`rasterize` for an image of ``height x width``.

    Attributes
    ----------
    depth : (H, W) float32
        Camera-frame ``z`` of the visible surface; ``+inf`` where nothing is hit.
    face_id : (H, W) int64
        Index of the visible face *within its own mesh*; ``-1`` where empty.
    instance_id : (H, W) int64
        Index of the visible mesh in the list given to :func:`rasterize`; ``-1``
        where empty.
    bary : (H, W, 3) float32
        Perspective-correct barycentric coordinates of the hit point with respect to
        the three vertices ``faces[face_id]`` of the visible face (sum 1, in [0, 1]);
        zeros where empty.
    faces : tuple of (F_k, 3) int64
        The faces of every mesh (kept for :func:`interpolate`).
    num_vertices : tuple of int
        ``V_k`` of every mesh.
    """

    depth: np.ndarray
    face_id: np.ndarray
    instance_id: np.ndarray
    bary: np.ndarray
    faces: tuple = field(repr=False)
    num_vertices: tuple = field(repr=False)

    @property
    def height(self) -> int:
        return int(self.depth.shape[0])

    @property
    def width(self) -> int:
        return int(self.depth.shape[1])

    @property
    def num_meshes(self) -> int:
        return len(self.faces)

    @property
    def covered(self) -> np.ndarray:
        """(H, W) bool: pixels where any mesh is visible."""
        return self.instance_id >= 0

    def mask(self, k: int) -> np.ndarray:
        """(H, W) bool visible silhouette of mesh ``k`` (occluded parts excluded)."""
        k = _check_index(k, self.num_meshes)
        return self.instance_id == k

    def visible_faces(self, k: int) -> np.ndarray:
        """Sorted unique indices of the faces of mesh ``k`` visible in at least one pixel."""
        k = _check_index(k, self.num_meshes)
        return np.unique(self.face_id[self.instance_id == k])


def _check_index(k, n) -> int:
    if isinstance(k, (bool, np.bool_)) or not isinstance(k, numbers.Integral):
        raise ValueError(f"mesh index must be an integer, got {k!r}")
    k = int(k)
    if not 0 <= k < n:
        raise ValueError(f"mesh index {k} out of range for {n} meshes")
    return k


def _as_mesh(m: Any, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices float64 (V, 3), faces int64 (F, 3)) from a pair or a mesh-like object."""
    if hasattr(m, "vertices") and hasattr(m, "faces"):
        verts, faces = m.vertices, m.faces
    else:
        try:
            verts, faces = m
        except (TypeError, ValueError):
            raise ValueError(
                f"mesh {k}: expected a (vertices, faces) pair or an object with "
                f".vertices and .faces, got {type(m).__name__}"
            ) from None
    verts = np.asarray(verts)
    faces = np.asarray(faces)
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise ValueError(f"mesh {k}: vertices must have shape (V, 3), got {verts.shape}")
    if not (np.issubdtype(verts.dtype, np.floating) or np.issubdtype(verts.dtype, np.integer)):
        raise ValueError(f"mesh {k}: vertices must be numeric, got dtype {verts.dtype}")
    verts = verts.astype(np.float64, copy=False)
    if not np.isfinite(verts).all():
        raise ValueError(f"mesh {k}: vertices contain NaN or infinite values")
    if faces.size == 0:
        faces = faces.reshape(0, 3)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"mesh {k}: faces must have shape (F, 3), got {faces.shape}")
    if not np.issubdtype(faces.dtype, np.integer):
        if faces.size and np.issubdtype(faces.dtype, np.floating) and np.all(faces == np.round(faces)):
            pass
        else:
            raise ValueError(f"mesh {k}: faces must be integer indices, got dtype {faces.dtype}")
    faces = faces.astype(np.int64, copy=False)
    if faces.size and (faces.min() < 0 or faces.max() >= len(verts)):
        raise ValueError(
            f"mesh {k}: face indices out of range [0, {len(verts)}): min {int(faces.min())}, max {int(faces.max())}"
        )
    return verts, faces


def _check_camera(fx, fy, cx, cy, width, height) -> tuple[float, float, float, float, int, int]:
    for name, val in (("width", width), ("height", height)):
        if isinstance(val, (bool, np.bool_)) or not isinstance(val, numbers.Integral):
            if not (isinstance(val, numbers.Real) and float(val).is_integer()):
                raise ValueError(f"{name} must be a positive integer, got {val!r}")
        if int(val) <= 0:
            raise ValueError(f"{name} must be a positive integer, got {val!r}")
    out = []
    for name, val in (("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)):
        try:
            f = float(val)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a real number, got {val!r}") from None
        if not np.isfinite(f):
            raise ValueError(f"{name} must be finite, got {val!r}")
        if name in ("fx", "fy") and f <= 0:
            raise ValueError(f"{name} must be positive, got {val!r}")
        out.append(f)
    return out[0], out[1], out[2], out[3], int(width), int(height)


def _gather(meshes: Sequence) -> tuple[list, list]:
    if hasattr(meshes, "vertices") or isinstance(meshes, (np.ndarray, str, bytes)):
        raise ValueError("meshes must be a sequence of (vertices, faces) meshes")
    try:
        meshes = list(meshes)
    except TypeError:
        raise ValueError("meshes must be a sequence of (vertices, faces) meshes") from None
    pairs = [_as_mesh(m, k) for k, m in enumerate(meshes)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def _clip_near(tri: np.ndarray, near: float) -> tuple[np.ndarray, np.ndarray]:
    """Clip triangles against the plane ``z = near``; keep the part with ``z >= near``.

    ``tri`` is (3, 3, M): ``tri[k, c]`` is coordinate c (x, y, z) of vertex k of
    every triangle. Triangles fully in front are kept unchanged, triangles fully
    behind are dropped, a triangle with one vertex behind becomes two triangles
    (a quad) and one with two vertices behind becomes one smaller triangle.
    Returns (clipped (3, 3, M'), source index (M',) into the input).
    """
    behind = tri[:, 2] < near  # (3, M)
    nb = behind[0].astype(np.int8) + behind[1] + behind[2]
    if not nb.any():
        return tri, np.arange(tri.shape[2])
    keep = np.flatnonzero(nb == 0)
    out = [tri[:, :, keep]]
    src = [keep]
    for count in (1, 2):
        sel = np.flatnonzero(nb == count)
        if len(sel) == 0:
            continue
        t = tri[:, :, sel].transpose(2, 0, 1)  # (n, 3 vertices, 3 coords)
        b = behind[:, sel].T
        # rotate each triangle so that the odd vertex (the lone behind one for
        # count 1, the lone front one for count 2) comes first; keeps the winding
        odd = np.argmax(b if count == 1 else ~b, axis=1)
        roll = (odd[:, None] + np.arange(3)[None, :]) % 3
        t = np.take_along_axis(t, roll[..., None], axis=1)
        a, bb, c = t[:, 0], t[:, 1], t[:, 2]

        def cut(p, q):
            s = (near - p[:, 2]) / (q[:, 2] - p[:, 2])
            r = p + s[:, None] * (q - p)
            r[:, 2] = near
            return r

        ab = cut(a, bb)
        ac = cut(a, c)
        if count == 1:  # a behind: polygon ab, b, c, ac
            new = [np.stack([ab, bb, c], axis=1), np.stack([ab, c, ac], axis=1)]
            src += [sel, sel]
        else:  # only a in front
            new = [np.stack([a, ab, ac], axis=1)]
            src.append(sel)
        out += [t_.transpose(1, 2, 0) for t_ in new]
    return np.ascontiguousarray(np.concatenate(out, axis=2)), np.concatenate(src)


def _hit_barycentrics(x, y, z, dx, dy):
    """Barycentrics and depth of the hits of the rays ``(dx, dy, 1)`` from the
    origin with triangles given as (3, N) vertex coordinates, in float64
    (Moeller-Trumbore written out per component; the pixel is known to be covered).
    """
    ax, ay, az = x[0], y[0], z[0]
    e1x, e1y, e1z = x[1] - ax, y[1] - ay, z[1] - az
    e2x, e2y, e2z = x[2] - ax, y[2] - ay, z[2] - az
    # pv = d x e2 with d = (dx, dy, 1)
    pvx = dy * e2z - e2y
    pvy = e2x - dx * e2z
    pvz = dx * e2y - dy * e2x
    det = e1x * pvx + e1y * pvy + e1z * pvz
    det[det == 0] = np.finfo(np.float64).tiny
    inv = 1.0 / det
    # s = origin - a = -a ; qv = s x e1
    b1 = -(ax * pvx + ay * pvy + az * pvz) * inv
    qvx = az * e1y - ay * e1z
    qvy = ax * e1z - az * e1x
    qvz = ay * e1x - ax * e1y
    b2 = (dx * qvx + dy * qvy + qvz) * inv
    b0 = 1.0 - b1 - b2
    # centres within rounding of an edge: clamp and renormalise
    np.maximum(b0, 0.0, out=b0)
    np.maximum(b1, 0.0, out=b1)
    np.maximum(b2, 0.0, out=b2)
    ssum = b0 + b1 + b2
    b0 /= ssum
    b1 /= ssum
    b2 /= ssum
    depth = b0 * z[0] + b1 * z[1] + b2 * z[2]
    return b0, b1, b2, depth


def _choose_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "embree" and not _embree.available():
        raise ValueError("backend 'embree' requested but embreex is not importable")
    if backend == "auto":
        return "zbuffer"  # measured fastest (benchmarks/bench_render.py)
    return backend


def rasterize(
    meshes: Sequence,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    *,
    near: float = DEFAULT_NEAR,
    backend: str = "auto",
) -> Fragments:
    """Rasterise several meshes (camera frame) into one :class:`Fragments`.

    Parameters
    ----------
    meshes : sequence of (vertices (V_k, 3), faces (F_k, 3)) pairs, or of objects with
        ``.vertices`` / ``.faces`` (e.g. ``trimesh.Trimesh``). Vertices are in the
        OpenCV camera frame (x right, y down, z forward), in metres.
    fx, fy, cx, cy : pinhole intrinsics in pixels (see the package docstring for
        the pixel-centre convention).
    width, height : image size in pixels.
    near : near plane; geometry with ``z < near`` is clipped away (triangles that
        cross the plane are cut, not dropped).
    backend : ``"auto"`` (= ``"zbuffer"``), ``"zbuffer"`` (vectorised numpy) or
        ``"embree"`` (Embree primary rays). Both give the same visibility up to
        ties on shared edges; depth and barycentrics are recomputed identically.

    Both faces of a triangle are rendered (no back-face culling).
    """
    fx, fy, cx, cy, width, height = _check_camera(fx, fy, cx, cy, width, height)
    try:
        near = float(near)
    except (TypeError, ValueError):
        raise ValueError(f"near must be a positive number, got {near!r}") from None
    if not (np.isfinite(near) and near > 0):
        raise ValueError(f"near must be a positive finite number, got {near!r}")
    backend = _choose_backend(backend)
    verts, faces = _gather(meshes)

    nface = np.array([len(f) for f in faces], dtype=np.int64)
    m = int(nface.sum())
    # structure of arrays: tri[k, c] = coordinate c of vertex k of every face
    tri = np.empty((3, 3, m), dtype=np.float64)
    o = 0
    for v, f in zip(verts, faces):  # loop over meshes, not faces
        if len(f):
            vt = np.ascontiguousarray(v.T)
            for k in range(3):
                fk = np.ascontiguousarray(f[:, k])
                for c in range(3):
                    tri[k, c, o : o + len(f)] = vt[c].take(fk)
            o += len(f)
    inst_of = np.repeat(np.arange(len(faces), dtype=np.int64), nface)
    local_of = np.arange(m, dtype=np.int64) - np.repeat(np.cumsum(nface) - nface, nface)

    ctri, src = _clip_near(tri, near)
    x, y, z = ctri[:, 0], ctri[:, 1], ctri[:, 2]
    u = fx * x / z + cx
    v = fy * y / z + cy
    if backend == "zbuffer":
        pix, hit = _zbuffer.zbuffer(u, v, z, width, height)
    else:
        pix, hit = _embree.raycast(x, y, z, u, v, fx, fy, cx, cy, width, height)

    depth = np.full(height * width, np.inf, dtype=np.float32)
    face_id = np.full(height * width, -1, dtype=np.int64)
    instance_id = np.full(height * width, -1, dtype=np.int64)
    bary = np.zeros((height * width, 3), dtype=np.float32)
    # exact hit of each covered pixel's ray with its (unclipped) face, in blocks
    # of pixels to keep the temporaries small
    for a in range(0, len(pix), _PIX_BLOCK):
        p = pix[a : a + _PIX_BLOCK]
        ii, jj = np.divmod(p, width)
        g = src.take(hit[a : a + _PIX_BLOCK])  # global (unclipped) face index
        gx, gy, gz = (tri[:, c].take(g, axis=1) for c in range(3))
        b0, b1, b2, zh = _hit_barycentrics(gx, gy, gz, (jj + 0.5 - cx) / fx, (ii + 0.5 - cy) / fy)
        depth[p] = zh
        face_id[p] = local_of.take(g)
        instance_id[p] = inst_of.take(g)
        bary[p, 0] = b0
        bary[p, 1] = b1
        bary[p, 2] = b2
    return Fragments(
        depth=depth.reshape(height, width),
        face_id=face_id.reshape(height, width),
        instance_id=instance_id.reshape(height, width),
        bary=bary.reshape(height, width, 3),
        faces=tuple(faces),
        num_vertices=tuple(len(v) for v in verts),
    )


def interpolate(fragments: Fragments, k: int, vertex_attr, fill: float = 0.0) -> np.ndarray:
    """Interpolate a per-vertex attribute of mesh ``k`` over its visible pixels.

    ``vertex_attr`` is (V_k, C) (or (V_k,), giving (H, W, 1)); returns (H, W, C) in
    float32 (float64 if the attribute is float64), barycentric (perspective-
    correct) interpolation where mesh ``k`` is visible and ``fill`` elsewhere.
    Examples: object-template coordinates (correspondence maps), vertex normals,
    vertex colours, camera-frame positions.
    """
    if not isinstance(fragments, Fragments):
        raise ValueError(f"fragments must be a Fragments, got {type(fragments).__name__}")
    k = _check_index(k, fragments.num_meshes)
    attr = np.asarray(vertex_attr)
    if attr.ndim == 1:
        attr = attr[:, None]
    nv = fragments.num_vertices[k]
    if attr.ndim != 2 or attr.shape[0] != nv:
        raise ValueError(f"vertex_attr must have shape ({nv}, C) for mesh {k}, got {np.asarray(vertex_attr).shape}")
    if not (np.issubdtype(attr.dtype, np.floating) or np.issubdtype(attr.dtype, np.integer)):
        raise ValueError(f"vertex_attr must be numeric, got dtype {attr.dtype}")
    dtype = np.float64 if attr.dtype == np.float64 else np.float32
    out = np.full((fragments.height, fragments.width, attr.shape[1]), fill, dtype=dtype)
    m = fragments.instance_id == k
    if m.any():
        f = fragments.faces[k][fragments.face_id[m]]  # (N, 3)
        b = fragments.bary[m].astype(dtype)
        a = attr.astype(dtype, copy=False)
        out[m] = (a[f[:, 0]] * b[:, 0:1]) + (a[f[:, 1]] * b[:, 1:2]) + (a[f[:, 2]] * b[:, 2:3])
    return out
