"""Closed triangle-mesh primitives in their own local frames (pure numpy + manifold3d).

Every generator returns ``(vertices (N, 3) float64, faces (M, 3) int64)`` describing a
closed, outward-oriented, 2-manifold surface in the primitive's *local* frame. The
conventions, relied on by the category specs, are:

- axial primitives (``cylinder``, ``capsule``, ``lathe``, ``torus``, ``annulus``) have
  their axis along local **+Y**, centred on the origin (lathe: the profile's own ``y``);
- ``box`` is centred on the origin with edge lengths ``size = (sx, sy, sz)``;
- ``sphere`` is an icosphere of the given radius centred on the origin;
- ``extrusion`` extrudes a polygon given in local XY along local **Z**, centred (z in
  ``[-depth/2, depth/2]``);
- ``sweep`` sweeps a circular or rectangular section along a polyline path (given in
  local 3D coordinates), closed or open.

Placement (scale, axis alignment, rotation, translation, mirroring, repetition) is
applied by the builder (:mod:`hoi.objects.builder`), not here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "box",
    "cylinder",
    "capsule",
    "sphere",
    "torus",
    "annulus",
    "lathe",
    "extrusion",
    "sweep",
    "catmull_rom",
    "subdivide_polyline",
    "ellipse_points",
    "orient_outward",
]


# ----------------------------------------------------------------------------- helpers
def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed mesh ``vertices (N, 3)``, ``faces (M, 3)`` (divergence theorem)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def orient_outward(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flip the winding of ``faces (M, 3)`` if the closed mesh has negative signed volume."""
    if signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1].copy()
    return vertices, faces


def catmull_rom(points: np.ndarray, samples_per_span: int, closed: bool) -> np.ndarray:
    """Uniform Catmull-Rom spline through ``points (N, D)``.

    Returns ``(M, D)``: the original points plus ``samples_per_span - 1`` interpolated
    points per span; open curves keep both end points, closed curves do not repeat the
    first point.
    """
    pts = np.asarray(points, dtype=np.float64)
    k = int(samples_per_span)
    if k <= 1 or len(pts) < 3:
        return pts.copy()
    n = len(pts)
    if closed:
        ext = np.concatenate([pts[-1:], pts, pts[:2]], axis=0)
        spans = n
    else:
        ext = np.concatenate([2 * pts[:1] - pts[1:2], pts, 2 * pts[-1:] - pts[-2:-1]], axis=0)
        spans = n - 1
    t = np.arange(k, dtype=np.float64) / k
    t2, t3 = t * t, t * t * t
    out = []
    for i in range(spans):
        p0, p1, p2, p3 = ext[i], ext[i + 1], ext[i + 2], ext[i + 3]
        seg = 0.5 * (
            (2 * p1)[None]
            + (-p0 + p2)[None] * t[:, None]
            + (2 * p0 - 5 * p1 + 4 * p2 - p3)[None] * t2[:, None]
            + (-p0 + 3 * p1 - 3 * p2 + p3)[None] * t3[:, None]
        )
        out.append(seg)
    if not closed:
        out.append(pts[-1:])
    return np.concatenate(out, axis=0)


def subdivide_polyline(points: np.ndarray, max_edge: float | None, closed: bool) -> np.ndarray:
    """Insert points so no segment of ``points (N, D)`` is longer than ``max_edge``; ``(M, D)``."""
    pts = np.asarray(points, dtype=np.float64)
    if not max_edge or max_edge <= 0 or len(pts) < 2:
        return pts.copy()
    nxt = np.roll(pts, -1, axis=0) if closed else pts[1:]
    cur = pts if closed else pts[:-1]
    out = []
    for p, q in zip(cur, nxt):
        n = max(1, int(np.ceil(np.linalg.norm(q - p) / max_edge - 1e-9)))
        t = np.arange(n, dtype=np.float64) / n
        out.append(p[None] + (q - p)[None] * t[:, None])
    if not closed:
        out.append(pts[-1:])
    return np.concatenate(out, axis=0)


def ellipse_points(semi_axes: tuple[float, float], segments: int) -> np.ndarray:
    """``(segments, 2)`` CCW points of the ellipse with semi-axes ``(a, b)`` starting at ``(a, 0)``."""
    a, b = float(semi_axes[0]), float(semi_axes[1])
    th = 2.0 * np.pi * np.arange(int(segments)) / int(segments)
    return np.stack([a * np.cos(th), b * np.sin(th)], axis=1)


def _polygon_area(pts2: np.ndarray) -> float:
    x, y = pts2[:, 0], pts2[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


# ----------------------------------------------------------------------------- primitives
def box(size) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box with edge lengths ``size (3,)``, centred; 8 vertices, 12 faces."""
    sx, sy, sz = (0.5 * float(s) for s in size)
    v = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)], dtype=np.float64)
    # vertex index = 4*ix + 2*iy + iz
    f = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],  # -x
            [4, 6, 7],
            [4, 7, 5],  # +x
            [0, 4, 5],
            [0, 5, 1],  # -y
            [2, 3, 7],
            [2, 7, 6],  # +y
            [0, 2, 6],
            [0, 6, 4],  # -z
            [1, 5, 7],
            [1, 7, 3],  # +z
        ],
        dtype=np.int64,
    )
    return orient_outward(v, f)


def lathe(profile, segments: int, closed: bool = False, phase: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution of ``profile (P, 2)`` rows ``(r, y)`` about local +Y.

    Open profiles run from one end to the other; an end point with ``r == 0`` becomes a
    pole, an end with ``r > 0`` is closed by a flat cap (a centre vertex). Interior
    points must have ``r > 0``. ``closed=True`` treats the profile as a loop (a torus-like
    solid; all ``r > 0``). Each ring has ``segments`` points, point ``k`` at
    ``(r cos a, y, r sin a)`` with ``a = phase + 2 pi k / segments``.
    """
    prof = np.asarray(profile, dtype=np.float64)
    n = int(segments)
    if n < 3:
        raise ValueError("lathe needs at least 3 segments")
    ang = phase + 2.0 * np.pi * np.arange(n) / n
    ca, sa = np.cos(ang), np.sin(ang)
    verts: list[np.ndarray] = []
    faces: list[list[int]] = []

    def ring(r, y):
        return np.stack([r * ca, np.full(n, y), r * sa], axis=1)

    if closed:
        if np.any(prof[:, 0] <= 0):
            raise ValueError("closed lathe profile needs r > 0 everywhere")
        P = len(prof)
        for r, y in prof:
            verts.append(ring(r, y))
        for i in range(P):
            j = (i + 1) % P
            for k in range(n):
                k2 = (k + 1) % n
                a, b, c, d = i * n + k, i * n + k2, j * n + k, j * n + k2
                faces += [[a, c, d], [a, d, b]]
        V = np.concatenate(verts, axis=0)
        return orient_outward(V, np.asarray(faces, dtype=np.int64))

    eps = 1e-12
    if np.any(prof[1:-1, 0] <= eps):
        raise ValueError("lathe profile interior points need r > 0")
    ring_rows = [i for i in range(len(prof)) if prof[i, 0] > eps]
    if not ring_rows:
        raise ValueError("lathe profile has no ring")
    for i in ring_rows:
        verts.append(ring(prof[i, 0], prof[i, 1]))
    nr = len(ring_rows)
    for ri in range(nr - 1):
        for k in range(n):
            k2 = (k + 1) % n
            a, b, c, d = ri * n + k, ri * n + k2, (ri + 1) * n + k, (ri + 1) * n + k2
            faces += [[a, c, d], [a, d, b]]
    base = nr * n
    extra = []
    # bottom end (first profile point): pole or cap centre
    y0 = prof[0, 1]
    extra.append([0.0, y0, 0.0])
    c0 = base
    for k in range(n):
        faces.append([c0, k, (k + 1) % n])
    # top end
    y1 = prof[-1, 1]
    extra.append([0.0, y1, 0.0])
    c1 = base + 1
    top = (nr - 1) * n
    for k in range(n):
        faces.append([c1, top + (k + 1) % n, top + k])
    V = np.concatenate(verts + [np.asarray(extra)], axis=0)
    return orient_outward(V, np.asarray(faces, dtype=np.int64))


def cylinder(
    radius: float,
    height: float,
    segments: int = 16,
    radius_top: float | None = None,
    length_segments: int = 1,
    phase: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Capped cylinder (cone frustum if ``radius_top`` given) along local +Y, ``y in [-h/2, h/2]``.

    ``length_segments`` rings along the length (for vertex density in contact regions).
    """
    rt = radius if radius_top is None else radius_top
    m = max(1, int(length_segments))
    t = np.linspace(0.0, 1.0, m + 1)
    prof = np.stack([radius + (rt - radius) * t, -0.5 * height + height * t], axis=1)
    return lathe(prof, segments, phase=phase)


def capsule(
    radius: float,
    height: float,
    segments: int = 16,
    rings: int = 4,
    length_segments: int = 1,
    phase: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Capsule along local +Y: a cylinder of length ``height`` with hemispherical caps
    (total length ``height + 2 radius``); ``rings`` latitude rings per hemisphere."""
    rings = max(1, int(rings))
    h = 0.5 * height
    th = np.linspace(-0.5 * np.pi, 0.0, rings + 1)
    bottom = np.stack([radius * np.cos(th), -h + radius * np.sin(th)], axis=1)
    m = max(1, int(length_segments))
    mid_y = np.linspace(-h, h, m + 1)[1:-1]
    mid = np.stack([np.full_like(mid_y, radius), mid_y], axis=1)
    top = np.stack([radius * np.cos(-th[::-1]), h + radius * np.sin(-th[::-1])], axis=1)
    prof = np.concatenate([bottom, mid, top], axis=0)
    prof[0, 0] = 0.0
    prof[-1, 0] = 0.0
    return lathe(prof, segments, phase=phase)


def sphere(radius: float, subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Icosphere: 10 * 4**s + 2 vertices (s=2: 162, s=3: 642)."""
    t = (1.0 + 5.0**0.5) / 2.0
    v = np.array(
        [
            [-1, t, 0],
            [1, t, 0],
            [-1, -t, 0],
            [1, -t, 0],
            [0, -1, t],
            [0, 1, t],
            [0, -1, -t],
            [0, 1, -t],
            [t, 0, -1],
            [t, 0, 1],
            [-t, 0, -1],
            [-t, 0, 1],
        ],
        dtype=np.float64,
    )
    f = np.array(
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ],
        dtype=np.int64,
    )
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    verts = [tuple(x) for x in v]
    for _ in range(int(subdivisions)):
        cache: dict[tuple[int, int], int] = {}
        new_f = []

        def mid(i, j):
            key = (i, j) if i < j else (j, i)
            if key not in cache:
                p = np.add(verts[i], verts[j])
                p = p / np.linalg.norm(p)
                cache[key] = len(verts)
                verts.append(tuple(p))
            return cache[key]

        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_f += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = np.asarray(new_f, dtype=np.int64)
    V = np.asarray(verts, dtype=np.float64) * float(radius)
    return orient_outward(V, f)


def torus(
    major_radius: float, minor_radius: float, segments: int = 32, tube_segments: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Ring torus about local +Y (the ring lies in the local XZ plane)."""
    th = 2.0 * np.pi * np.arange(int(tube_segments)) / int(tube_segments)
    prof = np.stack([major_radius + minor_radius * np.cos(th), minor_radius * np.sin(th)], axis=1)
    return lathe(prof, segments, closed=True)


def annulus(
    inner_radius: float, outer_radius: float, height: float, segments: int = 32
) -> tuple[np.ndarray, np.ndarray]:
    """Thick washer (tube) about local +Y, ``y in [-h/2, h/2]``."""
    if not 0 < inner_radius < outer_radius:
        raise ValueError("annulus needs 0 < inner_radius < outer_radius")
    h = 0.5 * height
    prof = np.array([[inner_radius, -h], [outer_radius, -h], [outer_radius, h], [inner_radius, h]])
    return lathe(prof, segments, closed=True)


def extrusion(outline2d, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """Extrude the simple polygon ``outline2d (P, 2)`` (local XY) along local Z, centred.

    The caps are triangulated by manifold3d's ear clipper (any simple polygon, convex or
    not); the polygon orientation is fixed to counter-clockwise automatically.
    """
    import manifold3d

    pts = np.asarray(outline2d, dtype=np.float64)
    if _polygon_area(pts) < 0:
        pts = pts[::-1].copy()
    n = len(pts)
    tris = np.asarray(manifold3d.triangulate([pts]), dtype=np.int64).reshape(-1, 3)
    if len(tris) != n - 2:
        raise ValueError("extrusion outline is not a simple polygon")
    h = 0.5 * float(depth)
    bottom = np.concatenate([pts, np.full((n, 1), -h)], axis=1)
    top = np.concatenate([pts, np.full((n, 1), h)], axis=1)
    V = np.concatenate([bottom, top], axis=0)
    faces = [tris[:, ::-1], tris + n]
    i = np.arange(n)
    j = (i + 1) % n
    faces.append(np.stack([i, j, j + n], axis=1))
    faces.append(np.stack([i, j + n, i + n], axis=1))
    return orient_outward(V, np.concatenate(faces, axis=0).astype(np.int64))


def sweep(
    path,
    closed: bool,
    section: dict,
    up=(0.0, 0.0, 1.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Sweep a cross-section along ``path (P, 3)``.

    ``section`` is ``{"circle": r, "segments": n}`` or ``{"rect": [w, h]}``, where ``w`` is
    measured along ``tangent x up`` (in the plane of a planar path lying perpendicular to
    ``up``) and ``h`` along ``up``. Open paths get flat caps (a centre vertex each).
    """
    P = np.asarray(path, dtype=np.float64)
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    if "circle" in section:
        r = float(section["circle"])
        m = int(section.get("segments", 8))
        a = 2.0 * np.pi * np.arange(m) / m
        sec = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    else:
        w, h = (0.5 * float(x) for x in section["rect"])
        sec = np.array([[w, h], [-w, h], [-w, -h], [w, -h]])
    m = len(sec)
    n = len(P)
    if closed:
        tang = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
    else:
        tang = np.gradient(P, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    side = np.cross(tang, up)
    sn = np.linalg.norm(side, axis=1, keepdims=True)
    if np.any(sn < 1e-9):
        raise ValueError("sweep path is parallel to its 'up' vector somewhere")
    side /= sn
    upv = np.cross(side, tang)
    V = P[:, None, :] + sec[None, :, 0:1] * side[:, None, :] + sec[None, :, 1:2] * upv[:, None, :]
    V = V.reshape(-1, 3)
    faces = []
    rows = n if closed else n - 1
    for i in range(rows):
        j = (i + 1) % n
        for k in range(m):
            k2 = (k + 1) % m
            a, b, c, d = i * m + k, i * m + k2, j * m + k, j * m + k2
            faces += [[a, c, d], [a, d, b]]
    if not closed:
        c0, c1 = len(V), len(V) + 1
        V = np.concatenate([V, P[:1], P[-1:]], axis=0)
        last = (n - 1) * m
        for k in range(m):
            faces.append([c0, k, (k + 1) % m])
            faces.append([c1, last + (k + 1) % m, last + k])
    return orient_outward(V, np.asarray(faces, dtype=np.int64))
