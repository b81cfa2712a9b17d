"""Tests of hoi.render: rasterisation against a brute-force ray caster, closed-form
cases, occlusion, near-plane clipping, silhouettes, shading and input checks."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hoi.render import Fragments, _zbuffer, interpolate, rasterize, render, shade, vertex_normals

BACKENDS = ["zbuffer", "embree"]


# ----------------------------------------------------------------------------- helpers
def brute_force(meshes, fx, fy, cx, cy, width, height, near=1e-3):
    """Reference: every pixel ray against every triangle (Moeller-Trumbore, float64).

    Returns (depth, face_id, instance_id) with the same conventions as Fragments.
    """
    jj, ii = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    d = np.stack([(jj - cx) / fx, (ii - cy) / fy, np.ones_like(jj)], -1).reshape(-1, 1, 3)
    tris = np.concatenate([v[f] for v, f in meshes])  # (T, 3, 3)
    inst = np.concatenate([np.full(len(f), k) for k, (_, f) in enumerate(meshes)])
    local = np.concatenate([np.arange(len(f)) for _, f in meshes])
    a, b, c = tris[:, 0][None], tris[:, 1][None], tris[:, 2][None]
    e1, e2 = b - a, c - a
    pv = np.cross(d, e2)
    det = (e1 * pv).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = -a
        u = (s * pv).sum(-1) * inv
        qv = np.cross(s, e1)
        v = (d * qv).sum(-1) * inv
        t = (e2 * qv).sum(-1) * inv  # = z since d_z = 1
    ok = (np.abs(det) > 1e-15) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= near)
    t = np.where(ok, t, np.inf)
    best = np.argmin(t, axis=1)
    z = t[np.arange(len(t)), best]
    hit = np.isfinite(z)
    face = np.where(hit, local[best], -1).reshape(height, width)
    ins = np.where(hit, inst[best], -1).reshape(height, width)
    return z.reshape(height, width), face, ins


def random_mesh(rng, n, depth=(2.0, 6.0), size=(0.2, 1.0), spread=1.0):
    """n random triangles in front of the camera (a triangle soup)."""
    z = rng.uniform(*depth, size=n)
    centre = np.stack([rng.uniform(-spread, spread, n) * z * 0.4, rng.uniform(-spread, spread, n) * z * 0.3, z], 1)
    off = rng.normal(size=(n, 3, 3)) * rng.uniform(*size, size=(n, 1, 1))
    v = (centre[:, None, :] + off).reshape(-1, 3)
    v[:, 2] = np.maximum(v[:, 2], 0.5)
    return v, np.arange(3 * n).reshape(n, 3)


def quad(x0, x1, y0, y1, z):
    """Axis-aligned rectangle facing the camera at depth z (two triangles)."""
    v = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], float)
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def back_project(fx, fy, cx, cy, depth):
    h, w = depth.shape
    jj, ii = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return np.stack([(jj - cx) / fx * depth, (ii - cy) / fy * depth, depth], -1)


CAM = (80.0, 75.0, 32.3, 23.7, 64, 48)  # fx, fy, cx, cy, width, height


# ---------------------------------------------------------------- reference agreement
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_random_scenes(backend, seed):
    rng = np.random.default_rng(seed)
    meshes = [random_mesh(rng, 60), random_mesh(rng, 40, size=(0.1, 0.5))]
    fr = rasterize(meshes, *CAM, backend=backend)
    zr, fr_ref, ir = brute_force(meshes, *CAM)
    cov = ir >= 0
    assert cov.mean() > 0.3  # the scene is not trivially empty
    assert (fr.covered == cov).mean() > 0.995
    both = cov & fr.covered
    agree_face = ((fr.face_id == fr_ref) & (fr.instance_id == ir))[cov].mean()
    agree_inst = (fr.instance_id == ir)[cov].mean()
    assert agree_face > 0.99, agree_face
    assert agree_inst > 0.99, agree_inst
    same = both & (fr.face_id == fr_ref) & (fr.instance_id == ir)
    np.testing.assert_allclose(fr.depth[same], zr[same], rtol=1e-5)
    assert np.isinf(fr.depth[~fr.covered]).all()
    assert (fr.face_id[~fr.covered] == -1).all()


def test_backends_agree_on_dense_meshes():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    cap = trimesh.creation.capsule(height=1.0, radius=0.15, count=(24, 24))  # long thin strips
    rot = trimesh.transformations.rotation_matrix(0.7, [1, 0.3, 0])[:3, :3]
    meshes = [
        (sphere.vertices + [0.0, 0.0, 3.0], sphere.faces),
        (cap.vertices @ rot.T + [0.2, 0.1, 2.6], cap.faces),
    ]
    cam = (200.0, 200.0, 64.0, 64.0, 128, 128)
    a = rasterize(meshes, *cam, backend="zbuffer")
    b = rasterize(meshes, *cam, backend="embree")
    cov = b.covered
    assert (a.covered == cov).mean() > 0.999
    assert (a.instance_id == b.instance_id)[cov].mean() > 0.995
    assert ((a.face_id == b.face_id) & (a.instance_id == b.instance_id))[cov].mean() > 0.99
    same = cov & (a.face_id == b.face_id) & (a.instance_id == b.instance_id)
    np.testing.assert_allclose(a.depth[same], b.depth[same], rtol=1e-6)


# ------------------------------------------------------------------------ closed form
@pytest.mark.parametrize("backend", BACKENDS)
def test_quad_covers_expected_pixels_at_known_depth(backend):
    fx, fy, cx, cy, w, h = CAM
    z = 2.5
    # rectangle spanning u in [10.3, 20.7], v in [5.2, 30.9] (no centre on an edge)
    u0, u1, v0, v1 = 10.3, 20.7, 5.2, 30.9
    mesh = quad((u0 - cx) * z / fx, (u1 - cx) * z / fx, (v0 - cy) * z / fy, (v1 - cy) * z / fy, z)
    fr = rasterize([mesh], *CAM, backend=backend)
    expect = np.zeros((h, w), bool)
    expect[5:31, 10:21] = True  # centres j + 0.5 in [10.3, 20.7], i + 0.5 in [5.2, 30.9]
    np.testing.assert_array_equal(fr.mask(0), expect)
    np.testing.assert_allclose(fr.depth[expect], z, rtol=1e-6)
    assert set(np.unique(fr.face_id[expect])) == {0, 1}
    np.testing.assert_allclose(fr.bary[expect].sum(-1), 1.0, atol=1e-6)
    assert (fr.bary[expect] >= 0).all()
    np.testing.assert_array_equal(fr.instance_id[~expect], -1)
    # the barycentric interpolation of the vertices is the back-projected pixel
    pos = interpolate(fr, 0, mesh[0])
    np.testing.assert_allclose(pos[expect], back_project(fx, fy, cx, cy, fr.depth)[expect], atol=1e-5)


@pytest.mark.parametrize("backend", BACKENDS)
def test_barycentrics_are_perspective_correct_on_tilted_triangle(backend):
    fx, fy, cx, cy, w, h = CAM
    # strongly tilted in depth: screen-space (affine) barycentrics would be wrong
    v = np.array([[-1.0, -0.8, 1.5], [1.4, -0.5, 6.0], [-0.2, 1.0, 3.0]])
    f = np.array([[0, 1, 2]])
    fr = rasterize([(v, f)], *CAM, backend=backend)
    m = fr.mask(0)
    assert m.sum() > 200
    np.testing.assert_allclose(fr.bary[m].sum(-1), 1.0, atol=1e-6)
    hit = back_project(fx, fy, cx, cy, fr.depth)[m]
    pos = interpolate(fr, 0, v, fill=np.nan)
    assert np.isnan(pos[~m]).all()
    np.testing.assert_allclose(pos[m], hit, atol=2e-5)
    # the hit lies on the triangle's plane
    n = np.cross(v[1] - v[0], v[2] - v[0])
    np.testing.assert_allclose((hit - v[0]) @ n, 0.0, atol=1e-4)
    # and the result matches the brute-force reference
    zr, _, ir = brute_force([(v, f)], *CAM)
    assert (m == (ir >= 0)).mean() > 0.995
    np.testing.assert_allclose(fr.depth[m & (ir >= 0)], zr[m & (ir >= 0)], rtol=1e-5)


def test_pixel_centre_convention():
    """A point projecting to (u, v) lands in pixel (floor(v), floor(u))."""
    fx, fy, cx, cy = 100.0, 100.0, 50.0, 40.0
    z = 3.0
    for u, v in [(12.01, 7.99), (12.99, 7.01), (0.2, 0.7), (99.6, 79.4)]:
        # a 1-px square centred on (u, v) contains exactly one pixel centre
        sq = np.array([[u - 0.5, v - 0.5], [u + 0.5, v - 0.5], [u + 0.5, v + 0.5], [u - 0.5, v + 0.5]])
        verts = np.c_[(sq[:, 0] - cx) / fx * z, (sq[:, 1] - cy) / fy * z, np.full(4, z)]
        fr = rasterize([(verts, [[0, 1, 2], [0, 2, 3]])], fx, fy, cx, cy, 100, 80)
        ii, jj = np.nonzero(fr.mask(0))
        assert (ii.tolist(), jj.tolist()) == ([int(np.floor(v))], [int(np.floor(u))])


def test_shared_edges_are_watertight():
    """A tessellated plane whose vertices and edges sit exactly on pixel centres has no holes."""
    fx = fy = 64.0
    cx = cy = 32.0
    z = 2.0  # powers of two: the projection of the vertices below is exact
    # grid vertices at pixel centres u = j + 0.5: edges (incl. diagonals) through centres
    g = np.arange(4.5, 60.0, 3.0)
    uu, vv = np.meshgrid(g, g)
    verts = np.c_[((uu - cx) / fx * z).ravel(), ((vv - cy) / fy * z).ravel(), np.full(uu.size, z)]
    n = len(g)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.r_[np.c_[a, b, c], np.c_[a, c, d]]
    lo, hi = int(g[0]), int(g[-1])  # pixel index of the first / last grid centre
    # zbuffer: closed triangles, so the outer boundary (centres on edges) is in too
    fr = rasterize([(verts, faces)], fx, fy, cx, cy, 64, 64, backend="zbuffer")
    u = fx * verts[:, 0] / z + cx
    assert set(np.round(u, 9)) == set(g) and np.all(u == np.round(u * 2) / 2)  # exact
    inner = fr.mask(0)[lo : hi + 1, lo : hi + 1]
    assert inner.all(), np.argwhere(~inner)[:5]
    assert fr.mask(0).sum() == inner.size
    np.testing.assert_allclose(fr.depth[fr.covered], z, rtol=1e-6)
    # embree: the inner shared edges (incl. centres on diagonals) leave no hole
    fr = rasterize([(verts, faces)], fx, fy, cx, cy, 64, 64, backend="embree")
    assert fr.mask(0)[lo + 1 : hi, lo + 1 : hi].all()


# ------------------------------------------------------------------------- occlusion
@pytest.mark.parametrize("backend", BACKENDS)
def test_near_object_occludes_far_one(backend):
    near_q = quad(-0.3, 0.3, -0.3, 0.3, 2.0)
    far_q = quad(-0.2, 0.8, -0.2, 0.8, 4.0)
    for order in ([far_q, near_q], [near_q, far_q]):
        fr = rasterize(order, *CAM, backend=backend)
        k_near = 1 if order[0] is far_q else 0
        alone_near = rasterize([near_q], *CAM, backend=backend).mask(0)
        alone_far = rasterize([far_q], *CAM, backend=backend).mask(0)
        assert (alone_near & alone_far).sum() > 50  # they overlap on screen
        np.testing.assert_array_equal(fr.mask(k_near), alone_near)
        np.testing.assert_array_equal(fr.mask(1 - k_near), alone_far & ~alone_near)
        np.testing.assert_allclose(fr.depth[alone_near], 2.0, rtol=1e-6)
        np.testing.assert_allclose(fr.depth[alone_far & ~alone_near], 4.0, rtol=1e-6)
        assert set(np.unique(fr.instance_id)) == {-1, 0, 1}
        assert fr.visible_faces(k_near).tolist() == [0, 1]


def test_interpenetrating_meshes_resolved_per_pixel():
    # two planes crossing at x = 0: left half the first is nearer, right half the second
    a = (np.array([[-1.0, -1, 2.5], [1, -1, 3.5], [1, 1, 3.5], [-1, 1, 2.5]]), [[0, 1, 2], [0, 2, 3]])
    b = (np.array([[-1.0, -1, 3.5], [1, -1, 2.5], [1, 1, 2.5], [-1, 1, 3.5]]), [[0, 1, 2], [0, 2, 3]])
    fx, fy, cx, cy, w, h = 40.0, 40.0, 32.0, 32.0, 64, 64
    fr = rasterize([a, b], fx, fy, cx, cy, w, h)
    cols = np.arange(w) + 0.5 - cx
    row = fr.instance_id[32]
    covered = row >= 0
    assert (row[covered & (cols < -0.5)] == 0).all()
    assert (row[covered & (cols > 0.5)] == 1).all()


# ---------------------------------------------------------------------- near plane
@pytest.mark.parametrize("backend", BACKENDS)
def test_near_plane_clipping_of_a_floor(backend):
    # a floor (y = 0.5, below the camera) from z = -1 (behind) to z = 5
    floor = (np.array([[-1.0, 0.5, -1.0], [1.0, 0.5, -1.0], [1.0, 0.5, 5.0], [-1.0, 0.5, 5.0]]), [[0, 1, 2], [0, 2, 3]])
    fx, fy, cx, cy, w, h = 30.0, 30.0, 32.0, 24.0, 64, 48
    near = 0.1
    fr = rasterize([floor], fx, fy, cx, cy, w, h, near=near, backend=backend)
    # analytic: the ray of pixel (i, j) hits y = 0.5 at z = 0.5 / dy for dy > 0
    jj, ii = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    dx, dy = (jj - cx) / fx, (ii - cy) / fy
    with np.errstate(divide="ignore"):
        zt = np.where(dy > 0, 0.5 / dy, np.inf)
    expect = (dy > 0) & (zt >= near) & (zt <= 5.0) & (np.abs(dx * zt) <= 1.0)
    assert expect.sum() > 300
    assert (fr.mask(0) == expect).mean() > 0.99
    m = fr.mask(0) & expect
    np.testing.assert_allclose(fr.depth[m], zt[m], rtol=1e-5)
    assert (fr.depth[fr.covered] >= near * (1 - 1e-6)).all()
    assert np.isfinite(fr.bary).all() and (fr.bary >= 0).all()
    np.testing.assert_allclose(fr.bary[fr.covered].sum(-1), 1.0, atol=1e-6)
    # the reported face is one of the two original faces; bary reproduce the hit
    pos = interpolate(fr, 0, floor[0])
    np.testing.assert_allclose(pos[m], back_project(fx, fy, cx, cy, fr.depth)[m], atol=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_geometry_behind_camera_is_dropped(backend):
    behind = quad(-1, 1, -1, 1, -2.0)
    at_zero = (np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), [[0, 1, 2]])
    fr = rasterize([behind, at_zero], *CAM, backend=backend)
    assert not fr.covered.any()
    assert np.isinf(fr.depth).all()


@pytest.mark.parametrize("backend", BACKENDS)
def test_random_scene_straddling_the_near_plane_matches_brute_force(backend):
    rng = np.random.default_rng(11)
    v, f = random_mesh(rng, 80, depth=(0.3, 3.0), size=(0.3, 1.5))
    v[:, 2] = rng.uniform(-1.0, 4.0, len(v))  # many triangles cross z = near
    near = 1.0
    fr = rasterize([(v, f)], *CAM, near=near, backend=backend)
    zr, fref, ir = brute_force([(v, f)], *CAM, near=near)
    cov = ir >= 0
    assert cov.mean() > 0.2
    assert (fr.covered == cov).mean() > 0.995
    assert (fr.face_id == fref)[cov].mean() > 0.99
    same = cov & (fr.face_id == fref)
    np.testing.assert_allclose(fr.depth[same], zr[same], rtol=1e-5)
    assert (fr.depth[fr.covered] >= near * (1 - 1e-6)).all()
    np.testing.assert_allclose(fr.bary[fr.covered].sum(-1), 1.0, atol=1e-6)


def test_one_vertex_behind_is_clipped_not_dropped():
    # one vertex far behind the camera: the in-front part must still be drawn
    v = np.array([[-0.5, -0.5, 2.0], [0.5, -0.5, 2.0], [0.0, 0.4, -3.0]])
    fr = rasterize([(v, [[0, 1, 2]])], *CAM)
    zr, _, ir = brute_force([(v, [[0, 1, 2]])], *CAM)
    assert (ir >= 0).sum() > 100
    assert (fr.mask(0) == (ir >= 0)).mean() > 0.99
    both = fr.covered & (ir >= 0)
    np.testing.assert_allclose(fr.depth[both], zr[both], rtol=1e-5)


# ------------------------------------------------------------------------ silhouette
@pytest.mark.parametrize("backend", BACKENDS)
def test_sphere_silhouette_matches_projected_disc(backend):
    r, dist = 0.5, 3.0
    f = 300.0
    s = trimesh.creation.icosphere(subdivisions=4, radius=r)
    fr = rasterize([(s.vertices + [0, 0, dist], s.faces)], f, f, 128.0, 128.0, 256, 256, backend=backend)
    # a sphere centred on the optical axis projects to a disc of radius
    # f * tan(asin(r / d)) = f * r / sqrt(d^2 - r^2)
    radius = f * r / np.sqrt(dist**2 - r**2)
    area = np.pi * radius**2
    assert abs(fr.mask(0).sum() / area - 1) < 0.02
    # the nearest point is on the axis at dist - r
    assert abs(fr.depth.min() - (dist - r)) < 0.01


# ------------------------------------------------------------------- interpolation
def test_interpolate_correspondence_map():
    # an object template mapped to the camera by a similarity: the interpolated
    # template coordinates invert the mapping at every visible pixel
    t = trimesh.creation.box(extents=[0.6, 0.4, 0.3])
    t = t.subdivide().subdivide()
    rot = trimesh.transformations.rotation_matrix(0.6, [0.3, 1, 0.2])[:3, :3]
    scale, trans = 1.3, np.array([0.1, -0.05, 2.0])
    cam_v = scale * t.vertices @ rot.T + trans
    fx, fy, cx, cy, w, h = 150.0, 150.0, 64.0, 64.0, 128, 128
    fr = rasterize([(cam_v, t.faces)], fx, fy, cx, cy, w, h)
    corr = interpolate(fr, 0, t.vertices)
    m = fr.mask(0)
    assert corr.shape == (h, w, 3) and corr.dtype == np.float64
    pts = back_project(fx, fy, cx, cy, fr.depth)[m]
    expect = (pts - trans) @ rot / scale
    np.testing.assert_allclose(corr[m], expect, atol=1e-4)
    assert (corr[~m] == 0).all()
    # 1-D attributes give one channel; float32 attributes stay float32
    one = interpolate(fr, 0, np.ones(len(t.vertices), np.float32))
    assert one.shape == (h, w, 1) and one.dtype == np.float32
    np.testing.assert_allclose(one[m, 0], 1.0, atol=1e-6)


def _numpy_scan(tab, ny, width, buf):
    """Reference for :func:`hoi.render._zbuffer._scan`: steps 2 and 3 as the plain vectorised numpy
    expressions (the former ``_rows`` / ``_samples``, every row and sample in one go, ``np.minimum.at``)."""
    Z = _zbuffer
    t = np.repeat(np.arange(tab.shape[1]), ny)

    def col(c):
        return tab[c].take(t)

    first = (np.cumsum(ny) - ny).astype(np.float64)
    dy = np.arange(len(t), dtype=np.float64) - first.take(t)
    vc = col(Z._I0) + dy + 0.5
    va, ua, vb = col(Z._VA), col(Z._UA), col(Z._VB)
    dva = vc - va
    xl = ua + dva * col(Z._SAC)
    xs = np.where(vc < vb, ua + dva * col(Z._SAB), col(Z._UB) + (vc - vb) * col(Z._SBC))
    with np.errstate(invalid="ignore"):
        jl = np.maximum(np.ceil(np.minimum(xl, xs) - 0.5), 0.0)
        jr = np.minimum(np.floor(np.maximum(xl, xs) - 0.5), width - 1.0)
        cnt = np.nan_to_num(np.clip(jr - jl + 1.0, 0.0, float(width)), nan=0.0).astype(np.int64)
        jl = np.minimum(jl, width - 1.0)
        dqu = col(Z._DQU)
        q0 = col(Z._QA) + dqu * (jl + 0.5 - ua) + col(Z._DQV) * dva
        base = ((vc - 0.5) * width + jl).astype(np.int64)
    tri = col(Z._TRI).astype(np.int64)
    r = np.repeat(np.arange(len(cnt)), cnt)
    k = np.arange(len(r)) - (np.cumsum(cnt) - cnt).take(r)
    q = np.maximum((q0.take(r) + dqu.take(r) * k).astype(np.float32), np.float32(1e-30))
    key = ((Z._INF_BITS - q.view(np.int32).astype(np.int64)) << 32) | tri.take(r)
    np.minimum.at(buf, base.take(r) + k, key)


def _numpy_triangle_table(u, v, z, width, height):
    """Reference for :func:`hoi.render._zbuffer._triangle_rows`: step 1 as the vectorised numpy expressions (the
    former ``_triangle_table``): a sorting network of ``np.where``, slopes through ``np.where``."""
    with np.errstate(all="ignore"):  # the NaN, infinite and zero-depth vertices of the test
        return _numpy_triangle_table_of(u, v, 1.0 / z, width, height)


def _numpy_triangle_table_of(u, v, q, width, height):
    Z = _zbuffer
    e1u, e1v, e1q = u[1] - u[0], v[1] - v[0], q[1] - q[0]
    e2u, e2v, e2q = u[2] - u[0], v[2] - v[0], q[2] - q[0]
    area2 = e1u * e2v - e1v * e2u
    umin, umax = np.minimum(np.minimum(u[0], u[1]), u[2]), np.maximum(np.maximum(u[0], u[1]), u[2])
    vmin, vmax = np.minimum(np.minimum(v[0], v[1]), v[2]), np.maximum(np.maximum(v[0], v[1]), v[2])
    i0 = np.maximum(np.ceil(vmin - 0.5), 0.0)
    i1 = np.minimum(np.floor(vmax - 0.5), height - 1.0)
    scale = np.abs(e1u) + np.abs(e1v) + np.abs(e2u) + np.abs(e2v)
    keep = (i1 >= i0) & (umax >= 0.5) & (umin <= width - 0.5) & (np.abs(area2) > 1e-12 * scale * scale)
    idx = np.flatnonzero(keep)
    u, v, q = u[:, idx], v[:, idx], q[:, idx]
    e1u, e1v, e1q, e2u, e2v, e2q, area2, i0, i1 = (a[idx] for a in (e1u, e1v, e1q, e2u, e2v, e2q, area2, i0, i1))
    cols = [(u[0], v[0]), (u[1], v[1]), (u[2], v[2])]
    for i, j in ((0, 1), (1, 2), (0, 1)):
        (ui, vi), (uj, vj) = cols[i], cols[j]
        s = (vi > vj) | ((vi == vj) & (ui > uj))
        cols[i], cols[j] = (np.where(s, uj, ui), np.where(s, vj, vi)), (np.where(s, ui, uj), np.where(s, vi, vj))
    (ua, va), (ub, vb), (uc, vc) = cols

    def slope(u0, v0, u1, v1):
        ok = (v1 - v0) > 0
        return np.where(ok, (u1 - u0) / np.where(ok, v1 - v0, 1.0), 0.0)

    tab = np.empty((Z._NCOL, len(idx)))
    inv = 1.0 / area2
    dqu, dqv = (e1q * e2v - e1v * e2q) * inv, (e1u * e2q - e1q * e2u) * inv
    tab[Z._VA], tab[Z._UA], tab[Z._SAC] = va, ua, slope(ua, va, uc, vc)
    tab[Z._VB], tab[Z._UB], tab[Z._SAB], tab[Z._SBC] = vb, ub, slope(ua, va, ub, vb), slope(ub, vb, uc, vc)
    tab[Z._QA] = q[0] + dqu * (ua - u[0]) + dqv * (va - v[0])
    tab[Z._DQU], tab[Z._DQV], tab[Z._I0], tab[Z._TRI] = dqu, dqv, i0, idx
    return tab, (i1 - i0 + 1.0).astype(np.int64)


def _soup(rng, n):
    """A random scene: ``n`` triangles of many sizes and depths, 40 huge ones close up, a quad and an edge-on one."""
    return [
        random_mesh(rng, n, size=(0.05, 3.0), spread=2.0),
        random_mesh(rng, 40, depth=(0.6, 1.0), size=(0.5, 5.0)),
        quad(-0.5, 0.5, -0.5, 0.5, 3.0),
        (np.array([[0.0, -1.0, 2.0], [0.0, 1.0, 2.0], [0.0, 0.0, 4.0]]), np.array([[0, 1, 2]])),  # edge-on
    ]


def _screen(meshes):
    fx, fy, cx, cy = CAM[:4]
    tri = np.concatenate([v[f] for v, f in meshes]).transpose(1, 2, 0)  # (3 vertices, 3 coords, T)
    return fx * tri[:, 0] / tri[:, 2] + cx, fy * tri[:, 1] / tri[:, 2] + cy, tri[:, 2]


@pytest.mark.parametrize("seed", range(4))
def test_triangle_table_kernel_matches_numpy_reference(seed):
    """The numba per-triangle setup gives the numpy expressions' table and rows bit for bit (signs of zero
    included): random soups with huge, tiny, off-screen, edge-on and degenerate triangles, shared vertices (ties
    of the sort), and NaN / infinite / zero-depth vertices."""
    w, h = CAM[4], CAM[5]
    degenerate = (np.array([[0.1, 0.1, 2.0], [0.1, 0.1, 2.0], [0.3, 0.2, 2.0]]), np.array([[0, 1, 2]]))
    meshes = _soup(np.random.default_rng(seed), 150) + [degenerate]
    u, v, z = _screen(meshes)
    u[:, ::7] = np.round(u[:, ::7])  # vertices on equal rows and columns: the sort's ties
    v[1, ::7] = v[0, ::7]
    u[0, 3::41], v[2, 5::43], z[1, 7::47] = np.nan, np.inf, 0.0
    v[0, 9::53] = -np.inf
    for args in ((u, v, z), (u[:, :0], v[:, :0], z[:, :0])):
        ref_tab, ref_ny = _numpy_triangle_table(*args, w, h)
        tab, nrows, ny = _zbuffer._triangle_table(*args, w, h)
        assert tab.shape == ref_tab.shape and nrows == int(ref_ny.sum())
        np.testing.assert_array_equal(tab.view(np.int64), ref_tab.view(np.int64))
        np.testing.assert_array_equal(ny, ref_ny)
    assert ref_tab.shape[1] == 0 and tab.shape[1] == 0
    full, _, _ = _zbuffer._triangle_table(u, v, z, w, h)
    assert 0 < full.shape[1] < u.shape[1]  # some kept, some dropped


def _scan_inputs(meshes, width, height):
    """The per-triangle table of a scene (camera ``CAM`` intrinsics, no near clipping needed)."""
    return _zbuffer._triangle_table(*_screen(meshes), width, height)


@pytest.mark.parametrize("seed", range(4))
def test_scan_kernel_matches_numpy_reference(seed):
    """The numba rows/samples kernel gives the same key buffer, bit for bit, as the numpy expressions: random
    soups with huge, tiny, off-screen and edge-on triangles, and with shared edges (ties of depth)."""
    w, h = CAM[4], CAM[5]
    meshes = _soup(np.random.default_rng(seed), 120) + [quad(-0.5, 0.5, -0.5, 0.5, 3.0)]  # ties of depth
    tab, nrows, ny = _scan_inputs(meshes, w, h)
    assert nrows > 0
    ref = np.full(w * h, _zbuffer._EMPTY, dtype=np.int64)
    got = ref.copy()
    _numpy_scan(tab, ny, w, ref)
    _zbuffer._scan(tab, ny, w, got)
    np.testing.assert_array_equal(got, ref)
    assert (ref != _zbuffer._EMPTY).any()
    # NaN / infinite spans are empty in both; an empty table leaves the buffer alone
    bad = tab.copy()
    bad[_zbuffer._SAC, ::3] = np.nan
    bad[_zbuffer._UB, 1::3] = np.inf
    ref2, got2 = np.full_like(ref, _zbuffer._EMPTY), np.full_like(got, _zbuffer._EMPTY)
    _numpy_scan(bad, ny, w, ref2)
    _zbuffer._scan(bad, ny, w, got2)
    np.testing.assert_array_equal(got2, ref2)
    empty = np.full_like(ref, _zbuffer._EMPTY)
    _zbuffer._scan(tab[:, :0], ny[:0], w, empty)
    assert (empty == _zbuffer._EMPTY).all()


def test_deterministic_and_empty_inputs():
    rng = np.random.default_rng(3)
    meshes = [random_mesh(rng, 50)]
    a, b = rasterize(meshes, *CAM), rasterize(meshes, *CAM)
    for name in ("depth", "face_id", "instance_id", "bary"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for ms in ([], [(np.zeros((0, 3)), np.zeros((0, 3), int))], [(np.zeros((5, 3)), np.zeros((0, 3), int))]):
        fr = rasterize(ms, *CAM)
        assert isinstance(fr, Fragments)
        assert fr.depth.shape == (48, 64) and fr.depth.dtype == np.float32
        assert fr.face_id.dtype == np.int64 and fr.bary.shape == (48, 64, 3)
        assert not fr.covered.any()
    # trimesh objects are accepted as meshes
    s = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    s.apply_translation([0, 0, 3])
    assert rasterize([s], *CAM).mask(0).sum() > 100


def test_offscreen_and_huge_triangles():
    fx, fy, cx, cy, w, h = CAM
    off = quad(50.0, 60.0, 0.0, 1.0, 2.0)  # far to the right
    huge = quad(-1e4, 1e4, -1e4, 1e4, 50.0)  # covers the whole image
    fr = rasterize([off, huge], *CAM)
    assert fr.mask(1).all() and not fr.mask(0).any()
    np.testing.assert_allclose(fr.depth, 50.0, rtol=1e-6)


# --------------------------------------------------------------------------- shading
def _lit_sphere(light_dir):
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    meshes = [(s.vertices + [0, 0, 3.0], s.faces)]
    cam = (200.0, 200.0, 48.0, 48.0, 96, 96)
    fr = rasterize(meshes, *cam)
    img = shade(fr, meshes, [(0.8, 0.8, 0.8)], light_dir=light_dir, ambient=0.2, background=(10, 20, 30))
    return fr, img


def test_shade_output_background_and_lighting():
    fr, img = _lit_sphere(light_dir=(-1.0, 0.0, -0.3))  # light towards the left
    assert img.shape == (96, 96, 3) and img.dtype == np.uint8
    assert (img[~fr.covered] == [10, 20, 30]).all()
    lum = img.astype(float).mean(-1)
    m = fr.mask(0)
    left = m & (np.arange(96) < 40)[None, :]
    right = m & (np.arange(96) > 56)[None, :]
    assert lum[left].mean() > lum[right].mean() + 40
    # facing the light: brightest where the normal is along the light direction
    fr2, img2 = _lit_sphere(light_dir=(0.0, 0.0, -1.0))  # light at the camera
    lum2 = img2.astype(float).mean(-1)
    assert lum2[48, 48] > lum2[fr2.mask(0)].mean() + 20
    assert lum2[48, 48] >= 0.95 * 0.8 * 255
    # unlit parts get the ambient term only: the darkest lit pixel >= ambient * albedo
    assert lum[m].min() >= 0.2 * 0.8 * 255 - 1


def test_shade_background_image_per_vertex_colours_and_render():
    s = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    meshes = [(s.vertices + [0, 0, 3.0], s.faces), quad(-2, 2, -2, 2, 6.0)]
    cam = (100.0, 100.0, 32.0, 24.0, 64, 48)
    fr = rasterize(meshes[:1], *cam)
    rng = np.random.default_rng(0)
    bg = rng.integers(0, 256, size=(48, 64, 3), dtype=np.uint8)
    red = np.tile([1.0, 0.0, 0.0], (len(s.vertices), 1))
    img = shade(fr, meshes[:1], [red], background=bg)
    np.testing.assert_array_equal(img[~fr.covered], bg[~fr.covered])
    assert (img[fr.covered][:, 1:] == 0).all() and (img[fr.covered][:, 0] > 0).all()
    # uint8 colours, default white background
    img = shade(fr, meshes[:1], [np.array([0, 255, 0], np.uint8)])
    assert (img[~fr.covered] == 255).all()
    # render(): rasterise + shade, supersampled edges blend with the background
    out = render(meshes, [(0.2, 0.4, 0.9), (0.5, 0.5, 0.5)], *cam, supersample=3, background=(0, 0, 0))
    plain = render(meshes, [(0.2, 0.4, 0.9), (0.5, 0.5, 0.5)], *cam, background=(0, 0, 0))
    assert out.shape == plain.shape == (48, 64, 3) and out.dtype == np.uint8
    assert np.abs(out.astype(int) - plain.astype(int)).mean() < 10
    assert len(np.unique(out.reshape(-1, 3), axis=0)) > len(np.unique(plain.reshape(-1, 3), axis=0))


def test_shading_is_two_sided():
    # the same open quad wound both ways, lit from the camera: equally bright
    v, f = quad(-1, 1, -1, 1, 3.0)
    cam = (20.0, 20.0, 16.0, 16.0, 32, 32)
    out = []
    for faces in (f, f[:, ::-1]):
        fr = rasterize([(v, faces)], *cam)
        img = shade(fr, [(v, faces)], [(0.5, 0.5, 0.5)], light_dir=(0, 0, -1), ambient=0.2)
        out.append(img[fr.covered].astype(float))
    np.testing.assert_allclose(out[0], 0.5 * 255, atol=1.0)
    np.testing.assert_allclose(out[1], 0.5 * 255, atol=1.0)


def test_vertex_normals_of_sphere_point_outwards():
    s = trimesh.creation.icosphere(subdivisions=2)
    n = vertex_normals(s.vertices, s.faces)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    assert ((n * s.vertices).sum(1) > 0.99).all()


# ------------------------------------------------------------------------ bad inputs
GOOD = quad(-1, 1, -1, 1, 3.0)


@pytest.mark.parametrize(
    "meshes, match",
    [
        ([(np.zeros((4, 2)), GOOD[1])], "vertices must have shape"),
        ([(GOOD[0], np.zeros((2, 4), int))], "faces must have shape"),
        ([(np.where(np.eye(4, 3) > 0, np.nan, GOOD[0]), GOOD[1])], "NaN"),
        ([(GOOD[0] * np.inf, GOOD[1])], "NaN or infinite"),
        ([(GOOD[0], GOOD[1] + 3)], "out of range"),
        ([(GOOD[0], GOOD[1] - 1)], "out of range"),
        ([(GOOD[0], GOOD[1].astype(float) + 0.5)], "integer"),
        ([GOOD[0]], "pair"),
        (GOOD[0], "sequence"),
    ],
)
def test_bad_meshes_raise(meshes, match):
    with pytest.raises(ValueError, match=match):
        rasterize(meshes, *CAM)


@pytest.mark.parametrize(
    "cam, match",
    [
        ((80.0, 80.0, 32.0, 24.0, 0, 48), "width"),
        ((80.0, 80.0, 32.0, 24.0, 64, -3), "height"),
        ((80.0, 80.0, 32.0, 24.0, 64.5, 48), "width"),
        ((0.0, 80.0, 32.0, 24.0, 64, 48), "fx"),
        ((80.0, -1.0, 32.0, 24.0, 64, 48), "fy"),
        ((80.0, 80.0, np.nan, 24.0, 64, 48), "cx"),
    ],
)
def test_bad_camera_raises(cam, match):
    with pytest.raises(ValueError, match=match):
        rasterize([GOOD], *cam)


def test_other_bad_arguments_raise():
    with pytest.raises(ValueError, match="near"):
        rasterize([GOOD], *CAM, near=0.0)
    with pytest.raises(ValueError, match="backend"):
        rasterize([GOOD], *CAM, backend="opengl")
    fr = rasterize([GOOD], *CAM)
    with pytest.raises(ValueError, match="vertex_attr"):
        interpolate(fr, 0, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="out of range"):
        interpolate(fr, 1, GOOD[0])
    with pytest.raises(ValueError, match="out of range"):
        fr.mask(2)
    with pytest.raises(ValueError, match="colour"):
        shade(fr, [GOOD], [(2.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="one colour per mesh"):
        shade(fr, [GOOD], [(1.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="background"):
        shade(fr, [GOOD], [(1.0, 0.0, 0.0)], background=np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ValueError, match="do not match"):
        shade(fr, [quad(-1, 1, -1, 1, 3.0), GOOD], [(1, 0, 0), (1, 0, 0)])
    with pytest.raises(ValueError, match="light_dir"):
        shade(fr, [GOOD], [(1.0, 0.0, 0.0)], light_dir=(0, 0, 0))
    with pytest.raises(ValueError, match="supersample"):
        render([GOOD], [(1.0, 0.0, 0.0)], *CAM, supersample=0)
