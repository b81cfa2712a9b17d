"""Tests of hoi.occlusion: occlusion bits against a brute-force per-vertex ray-cast reference, closed-form
cases, mask extremes, packing and tables, mean maps, contact candidates, the figure and input checks."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from hoi.io import SchemaError
from hoi.occlusion import (
    FrameOcclusion,
    MeanOcclusion,
    contact_candidates,
    load_mean_occlusion,
    mean_occlusion,
    mean_occlusion_figure,
    occlusion_bits,
    occlusion_detail,
    occlusion_for_frames,
    pack_bits,
    read_occlusion_table,
    save_mean_occlusion,
    unpack_bits,
    write_mean_occlusion_figure,
    write_occlusion_table,
)
from hoi.occlusion.figure import heat_colours
from hoi.render import rasterize
from hoi.tables import pack_mask

TOL = 0.01
W = H = 128
K = (150.0, 150.0, 64.0, 64.0)


# ----------------------------------------------------------------------------- reference
def _hits(origins, dirs, verts, faces):
    """Ray parameters ``t`` (N, F) of rays ``origins + t dirs`` with every triangle (closed test), inf on a miss.

    Brute force Moeller-Trumbore in float64, no acceleration structure, nothing shared with hoi.render.
    """
    tri = verts[faces]  # (F, 3, 3)
    a, e1, e2 = tri[:, 0][None], (tri[:, 1] - tri[:, 0])[None], (tri[:, 2] - tri[:, 0])[None]
    d = dirs[:, None, :]
    pv = np.cross(d, e2)
    det = (e1 * pv).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = origins[:, None, :] - a
        u = (s * pv).sum(-1) * inv
        qv = np.cross(s, e1)
        v = (d * qv).sum(-1) * inv
        t = (e2 * qv).sum(-1) * inv
    ok = (np.abs(det) > 1e-14) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.where(ok, t, np.inf)


def reference_bits(meshes, masks, K, width, height, tol=TOL, mode="pixel"):
    """Per-vertex reference of the occlusion rules (see hoi.occlusion), one vertex at a time conceptually:

    * the vertex's pixel is ``floor`` of its projection; out of the image / behind the camera -> 0;
    * silhouette membership of that pixel: its pixel-centre ray hits the mesh (each mesh on its own);
    * front ("pixel"): z <= first hit depth of the own mesh along the pixel-centre ray + tol;
      front ("ray"): no own-mesh hit on the segment camera -> vertex at a depth below z - tol;
    * bit = in both silhouettes and (front != mask at the pixel).
    Returns one (V,) bool array per mesh, and the per-mesh (in_overlap, front) flags.
    """
    fx, fy, cx, cy = K
    out, info = [], []
    proj = []
    for v, _ in meshes:
        z = v[:, 2]
        proj.append((fx * v[:, 0] / z + cx, fy * v[:, 1] / z + cy, z))
    for k, (v, f) in enumerate(meshes):
        u_, v_, z = proj[k]
        inside = (z > 0) & (u_ >= 0) & (u_ < width) & (v_ >= 0) & (v_ < height)
        col, row = np.floor(u_).astype(int), np.floor(v_).astype(int)
        # shortcut (exact): a pixel centre outside the projected bounding box of the other mesh is off its
        # silhouette, so only vertices whose pixel centre lies inside that box need rays
        ou, ov_, _ = proj[1 - k]
        cand = np.flatnonzero(
            inside
            & (col + 0.5 >= ou.min())
            & (col + 0.5 <= ou.max())
            & (row + 0.5 >= ov_.min())
            & (row + 0.5 <= ov_.max())
        )
        d = np.stack([(col[cand] + 0.5 - cx) / fx, (row[cand] + 0.5 - cy) / fy, np.ones(len(cand))], 1)  # t = depth
        zero = np.zeros_like(d)
        first = [_hits(zero, d, vm, fm).min(1) for vm, fm in meshes]  # first hit depth of each mesh
        overlap = np.zeros(len(v), bool)
        overlap[cand] = np.isfinite(first[0]) & np.isfinite(first[1])
        front = np.ones(len(v), bool)
        zc = z[cand]
        if mode == "pixel":
            front[cand] = zc <= first[k] + tol
        else:
            t = _hits(zero, v[cand], v, f)  # direction = the vertex: t = 1 at the vertex, depth = t z
            front[cand] = ~((t * zc[:, None] < zc[:, None] - tol) & (t < 1)).any(1)
        m = np.zeros(len(v), bool)
        m[inside] = masks[k][row[inside], col[inside]]
        out.append(overlap & (front != m))
        info.append((overlap, front))
    return out, info


# ----------------------------------------------------------------------------- scenes
def sphere(centre, radius, subdivisions=3):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices) + centre, np.asarray(m.faces)


def box(centre, extents, rotation=None, subdivisions=3):
    m = trimesh.creation.box(extents=extents)
    for _ in range(subdivisions):
        m = m.subdivide()
    v = np.asarray(m.vertices)
    if rotation is not None:
        v = v @ rotation.T
    return v + centre, np.asarray(m.faces)


def perturb(mask, rng, frac=0.15):
    """A detector-like mask: shifted by a pixel or two and with a fraction of its pixels flipped."""
    m = np.roll(mask, (int(rng.integers(-2, 3)), int(rng.integers(-2, 3))), axis=(0, 1))
    flip = rng.random(m.shape) < frac
    return m ^ flip


def random_scene(seed):
    """A sphere ("body") and a rotated box ("object") partly overlapping in the image, either one in front
    (sometimes interpenetrating), with modal masks from a joint render, perturbed."""
    rng = np.random.default_rng(seed)
    zs = rng.uniform(2.6, 3.4)
    zb = zs + rng.choice([-1, 1]) * rng.uniform(0.0, 0.6)
    s = sphere(np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), zs]), rng.uniform(0.35, 0.55))
    off = rng.normal(size=2)
    off = off / np.linalg.norm(off) * rng.uniform(0.2, 0.5)
    b = box(
        np.array([s[0][:, 0].mean() + off[0], s[0][:, 1].mean() + off[1], zb]),
        rng.uniform(0.25, 0.6, 3),
        Rotation.random(random_state=seed).as_matrix(),
    )
    fr = rasterize([s, b], *K, W, H)
    pm, om = fr.mask(0), fr.mask(1)
    if seed % 3:
        pm, om = perturb(pm, rng), perturb(om, rng)
    return s, b, pm, om


@pytest.mark.parametrize("mode", ["pixel", "ray"])
@pytest.mark.slow
def test_matches_brute_force_reference_on_random_scenes(mode):
    agree = total = 0
    agree_ov = total_ov = 0
    n_set = n_front_in = n_back_in = 0
    for seed in range(8):
        s, b, pm, om = random_scene(seed)
        fast = occlusion_bits(s[0], s[1], b[0], b[1], K, W, H, pm, om, depth_tol=TOL, visibility=mode)
        ref, info = reference_bits([s, b], [pm, om], K, W, H, mode=mode)
        for f, r, (ov, front) in zip(fast, ref, info):
            agree += int((f == r).sum())
            total += len(r)
            agree_ov += int((f == r)[ov].sum())
            total_ov += int(ov.sum())
            n_set += int(r.sum())
            n_front_in += int((ov & front).sum())
            n_back_in += int((ov & ~front).sum())
    # not vacuous: the overlap holds front and back vertices of both kinds and many set bits
    assert n_set > 200 and n_front_in > 200 and n_back_in > 200
    print(
        f"{mode}: agreement {agree / total:.5f} overall, {agree_ov / total_ov:.5f} in the overlap "
        f"({total_ov} vertices), {n_set} reference bits"
    )
    assert agree / total > 0.99, (agree, total)
    assert agree_ov / total_ov > 0.97, (agree_ov, total_ov)


def test_detail_is_consistent_with_bits_and_rasteriser():
    s, b, pm, om = random_scene(1)
    d = occlusion_detail(s[0], s[1], b[0], b[1], K, W, H, pm, om)
    assert np.array_equal(d.overlap, d.body_silhouette & d.object_silhouette)
    assert np.array_equal(d.body_silhouette, rasterize([s], *K, W, H).mask(0))
    for mo, mask in ((d.body, pm), (d.object, om)):
        i = np.flatnonzero(mo.in_image)
        r, c = mo.pixel[i].T
        assert np.array_equal(mo.in_overlap[i], d.overlap[r, c])
        assert np.array_equal(mo.bits[i], d.overlap[r, c] & (mo.front[i] != mask[r, c]))
        assert not mo.bits[~mo.in_image].any()
        assert (mo.pixel[~mo.in_image] == -1).all()


# ----------------------------------------------------------------------------- closed-form cases
def _plate_and_block(block_x=0.0):
    """A body part: an axis-aligned slab facing the camera (front face z = 3.0, back z = 3.2, 1.2 m wide);
    the object: a small axis-aligned block in front of it (front z = 2.0, back z = 2.2) centred at x=block_x."""
    body = box(np.array([0.0, 0.0, 3.1]), [1.2, 1.2, 0.2], subdivisions=4)
    obj = box(np.array([block_x, 0.013, 2.1]), [0.3, 0.26, 0.2], subdivisions=4)
    return body, obj


def _pixel_centre_in_block(verts, block_x=0.0):
    """Closed form: the block's silhouette is the projection of its front face (it is centred on the optical
    axis in y and nearly in x, so its sides are hidden); a vertex's pixel is in it iff the pixel centre is."""
    fx, fy, cx, cy = K
    z = verts[:, 2]
    col = np.floor(fx * verts[:, 0] / z + cx)
    row = np.floor(fy * verts[:, 1] / z + cy)
    uc, vc = col + 0.5, row + 0.5
    x0, x1 = block_x - 0.15, block_x + 0.15
    y0, y1 = 0.013 - 0.13, 0.013 + 0.13
    zf = 2.0 if abs(block_x) < 0.15 else None  # the face nearest the camera bounds the silhouette
    assert zf is not None
    return (uc >= fx * x0 / zf + cx) & (uc <= fx * x1 / zf + cx) & (vc >= fy * y0 / zf + cy) & (vc <= fy * y1 / zf + cy)


def test_object_in_front_of_body_part_closed_form():
    body, obj = _plate_and_block()
    fr = rasterize([body, obj], *K, W, H)
    person, objm = fr.mask(0), fr.mask(1)  # modal masks: the block hides part of the slab
    in_block_b = _pixel_centre_in_block(body[0])
    in_block_o = _pixel_centre_in_block(obj[0])
    front_b = np.isclose(body[0][:, 2], 3.0)
    front_o = obj[0][:, 2] <= 2.0 + TOL

    # realistic masks: front-surface body vertices behind the block are occluded, nothing else of the body
    bb, ob = occlusion_bits(body[0], body[1], obj[0], obj[1], K, W, H, person, objm)
    assert in_block_b[front_b].sum() > 15
    assert np.array_equal(bb, front_b & in_block_b)
    # the block is fully visible (mask 1 on it): its back side, facing the body, is occluded, its front is not
    assert np.array_equal(ob, ~front_o & in_block_o)
    assert ob.sum() > 50

    # a person mask of 1 behind the block (as if the body were in front): the front vertices there are not
    # occluded, the back-surface ones are
    ones = np.ones((H, W), bool)
    bb1, ob1 = occlusion_bits(body[0], body[1], obj[0], obj[1], K, W, H, ones, ones)
    assert np.array_equal(bb1, ~front_b & in_block_b)
    assert np.array_equal(ob1, ~front_o & in_block_o)

    # all-zero masks: exactly the front-surface vertices inside the occlusion region
    zeros = np.zeros((H, W), bool)
    bb0, ob0 = occlusion_bits(body[0], body[1], obj[0], obj[1], K, W, H, zeros, zeros)
    assert np.array_equal(bb0, front_b & in_block_b)
    assert np.array_equal(ob0, front_o & in_block_o)
    # masks only matter inside the region: the complement of a mask flips exactly the in-region bits
    assert not (bb0 & bb1).any() and np.array_equal(bb0 | bb1, in_block_b & (front_b | ~front_b))


def test_no_overlap_gives_no_bits():
    rng = np.random.default_rng(0)
    body = sphere(np.array([-0.6, 0.0, 3.0]), 0.4)
    obj = box(np.array([0.7, 0.0, 2.5]), [0.3, 0.3, 0.3])
    for pm, om in (
        (np.zeros((H, W), bool),) * 2,
        (np.ones((H, W), bool),) * 2,
        (rng.random((H, W)) < 0.5, rng.random((H, W)) < 0.5),
    ):
        d = occlusion_detail(body[0], body[1], obj[0], obj[1], K, W, H, pm, om)
        assert not d.overlap.any()
        assert not d.body.bits.any() and not d.object.bits.any()


def test_out_of_image_and_behind_camera_vertices_are_never_occluded():
    # a long slab crossing the image border and the near plane, and a block covering the image
    body = box(np.array([0.0, 0.0, 1.0]), [8.0, 1.0, 2.4], subdivisions=4)  # z from -0.2 to 2.2
    obj = box(np.array([0.0, 0.0, 0.6]), [3.0, 3.0, 0.2], subdivisions=2)
    ones = np.ones((H, W), bool)
    d = occlusion_detail(body[0], body[1], obj[0], obj[1], K, W, H, ones, ~ones)
    z = body[0][:, 2]
    u = K[0] * body[0][:, 0] / np.where(z > 0, z, 1) + K[2]
    outside = (z < 1e-3) | (u < 0) | (u >= W)
    assert outside.sum() > 20 and (~outside).sum() > 20
    assert not d.body.in_image[outside].any()
    assert not d.body.bits[outside].any()
    assert d.body.bits.any()  # in-image back-surface vertices under the block, person mask 1


def test_front_back_tolerance():
    # two parallel sheets 5 mm apart as one "body" mesh: within 1 cm they are one surface (all front)
    a = box(np.array([0.0, 0.0, 3.0]), [0.8, 0.8, 0.005], subdivisions=3)
    obj = box(np.array([0.0, 0.0, 2.0]), [0.5, 0.5, 0.1], subdivisions=1)
    zeros = np.zeros((H, W), bool)
    d = occlusion_detail(a[0], a[1], obj[0], obj[1], K, W, H, zeros, zeros, depth_tol=0.01)
    assert d.body.front[d.body.in_overlap].all()
    d2 = occlusion_detail(a[0], a[1], obj[0], obj[1], K, W, H, zeros, zeros, depth_tol=0.001)
    back = d2.body.in_overlap & (a[0][:, 2] > 3.0)
    assert back.sum() > 10 and not d2.body.front[back].any()


# ----------------------------------------------------------------------------- input checks
def _good():
    s, b, pm, om = random_scene(0)
    return dict(
        body_verts_cam=s[0],
        body_faces=s[1],
        obj_verts_cam=b[0],
        obj_faces=b[1],
        K=K,
        width=W,
        height=H,
        person_mask=pm,
        object_mask=om,
    )


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("body_verts_cam", "nan", "body_verts_cam contain NaN"),
        ("obj_verts_cam", "inf", "obj_verts_cam contain NaN or infinite"),
        ("body_verts_cam", "2d", r"body_verts_cam must have shape \(V, 3\)"),
        ("obj_faces", "range", "obj_faces index out of range"),
        ("body_faces", "float", "body_faces must be integer"),
        ("person_mask", "shape", r"person_mask must have shape \(height, width\)"),
        ("object_mask", "nonbinary", "object_mask must be binary"),
        ("person_mask", "bytes", "person_mask: packed mask has"),
        ("K", (150.0, 150.0, 64.0), "K must be"),
        ("K", (-1.0, 150.0, 64.0, 64.0), "focal lengths must be positive"),
        ("K", (np.nan, 150.0, 64.0, 64.0), "K must be finite"),
        ("width", 12.5, "width must be a positive integer"),
        ("height", 0, "height must be a positive integer"),
    ],
)
def test_bad_inputs_raise_value_error_naming_the_problem(key, value, match):
    kw = _good()
    x = kw[key]
    if value == "nan":
        x = x.copy()
        x[3, 1] = np.nan
    elif value == "inf":
        x = x.copy()
        x[0, 0] = np.inf
    elif value == "2d":
        x = x[:, :2]
    elif value == "range":
        x = x.copy()
        x[0, 0] = 10**6
    elif value == "float":
        x = x.astype(float) + 0.5
    elif value == "shape":
        x = x[:-1]
    elif value == "nonbinary":
        x = x.astype(np.int64) * 2
    elif value == "bytes":
        x = b"\x00" * 3
    else:
        x = value
    kw[key] = x
    with pytest.raises(ValueError, match=match):
        occlusion_bits(**kw)


def test_bad_options_raise():
    kw = _good()
    with pytest.raises(ValueError, match="visibility must be one of"):
        occlusion_bits(**kw, visibility="zbuf")
    with pytest.raises(ValueError, match="depth_tol"):
        occlusion_bits(**kw, depth_tol=-1.0)


def test_masks_accept_packed_bytes_and_01_arrays():
    kw = _good()
    ref = occlusion_bits(**kw)
    kw2 = dict(kw, person_mask=pack_mask(kw["person_mask"]), object_mask=kw["object_mask"].astype(np.uint8))
    got = occlusion_bits(**kw2)
    assert all(np.array_equal(a, b) for a, b in zip(ref, got))


# ----------------------------------------------------------------------------- frames, packing, tables
@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 642, 13718])
def test_pack_bits_round_trip(n):
    rng = np.random.default_rng(n)
    bits = rng.random(n) < 0.3
    data = pack_bits(bits)
    assert len(data) == (n + 7) // 8
    assert np.array_equal(unpack_bits(data, n), bits)
    if n:
        with pytest.raises(ValueError):
            unpack_bits(data + b"\x00", n)


def _frames(n=3):
    scenes = [random_scene(s) for s in range(n)]
    bv = np.stack([s[0][0] for s in scenes])
    ov = np.stack([s[1][0] for s in scenes])
    pm = np.stack([s[2] for s in scenes])
    om = np.stack([s[3] for s in scenes])
    return scenes, bv, scenes[0][0][1], ov, scenes[0][1][1], pm, om


def test_occlusion_for_frames_matches_per_frame_calls_and_camera_transform():
    scenes, bv, bf, ov, of, pm, om = _frames(3)
    occ = occlusion_for_frames(bv, bf, ov, of, K, W, H, pm, om)
    assert len(occ) == 3 and occ.num_body_vertices == bv.shape[1] and occ.num_object_vertices == ov.shape[1]
    ub, uo = occ.unpacked()
    for t in range(3):
        b, o = occlusion_bits(bv[t], bf, ov[t], of, K, W, H, pm[t], om[t])
        assert np.array_equal(ub[t], b) and np.array_equal(uo[t], o)
        assert occ.n_body_occluded[t] == b.sum() and occ.n_object_occluded[t] == o.sum()
    # body-frame vertices + extrinsics give the same bits; per-frame K and packed masks are accepted
    R = Rotation.random(3, random_state=1).as_matrix()
    T = np.random.default_rng(1).normal(size=(3, 3))
    local_b = np.einsum("tij,tvj->tvi", R.transpose(0, 2, 1), bv - T[:, None])
    local_o = np.einsum("tij,tvj->tvi", R.transpose(0, 2, 1), ov - T[:, None])
    occ2 = occlusion_for_frames(
        list(local_b),
        bf,
        list(local_o),
        of,
        np.tile(K, (3, 1)),
        W,
        H,
        [pack_mask(m) for m in pm],
        list(om),
        cam_R=R,
        cam_T=T,
    )
    u2 = occ2.unpacked()
    # rounding in the round trip through the body frame may move a vertex across a pixel edge: near-identical
    assert (u2[0] == ub).mean() > 0.999 and (u2[1] == uo).mean() > 0.999


def test_occlusion_for_frames_bad_inputs():
    scenes, bv, bf, ov, of, pm, om = _frames(2)
    with pytest.raises(ValueError, match="obj_verts has 1 frames, body_verts has 2"):
        occlusion_for_frames(bv, bf, ov[:1], of, K, W, H, pm, om)
    with pytest.raises(ValueError, match="person_masks has 1 frames, expected 2"):
        occlusion_for_frames(bv, bf, ov, of, K, W, H, pm[:1], om)
    with pytest.raises(ValueError, match="K has 3 frames"):
        occlusion_for_frames(bv, bf, ov, of, np.tile(K, (3, 1)), W, H, pm, om)
    with pytest.raises(ValueError, match="both cam_R and cam_T"):
        occlusion_for_frames(bv, bf, ov, of, K, W, H, pm, om, cam_R=np.tile(np.eye(3), (2, 1, 1)))
    bad = bv.copy()
    bad[1, 5, 2] = np.nan
    with pytest.raises(ValueError, match="frame 1: body_verts contain NaN"):
        occlusion_for_frames(bad, bf, ov, of, K, W, H, pm, om)


def test_table_round_trip_and_checks(tmp_path):
    scenes, bv, bf, ov, of, pm, om = _frames(3)
    occ = occlusion_for_frames(bv, bf, ov, of, K, W, H, pm, om)
    p = tmp_path / "occlusion" / "basketball" / "vid0.parquet"
    write_occlusion_table(p, "vid0", [4, 9, 17], occ, "basketball")
    t = read_occlusion_table(p, category="basketball")
    ub, uo = occ.unpacked()
    assert t.video == "vid0" and t.category == "basketball" and list(t.frame_ids) == [4, 9, 17]
    assert np.array_equal(t.body_bits, ub) and np.array_equal(t.object_bits, uo)
    assert t.metadata["num_body_vertices"] == bv.shape[1] and t.metadata["visibility"] == "pixel"
    assert not list(p.parent.glob(".*tmp*"))  # atomic: no temporaries left
    with pytest.raises(SchemaError, match="category 'basketball', expected 'violin'"):
        read_occlusion_table(p, category="violin")
    with pytest.raises(ValueError, match="frame_ids must have shape"):
        write_occlusion_table(p, "vid0", [1, 2], occ, "basketball")
    with pytest.raises(ValueError, match="unique"):
        write_occlusion_table(p, "vid0", [1, 1, 2], occ, "basketball")
    # counts that disagree with the bits are caught on reading
    bad = FrameOcclusion(
        occ.body_bits,
        occ.object_bits,
        occ.n_body_occluded + 1,
        occ.n_object_occluded,
        occ.num_body_vertices,
        occ.num_object_vertices,
    )
    write_occlusion_table(tmp_path / "bad.parquet", "v", [0, 1, 2], bad, "basketball")
    with pytest.raises(SchemaError, match="disagree with the bits"):
        read_occlusion_table(tmp_path / "bad.parquet")
    # an empty video is a valid table
    empty = occlusion_for_frames(
        np.zeros((0, 10, 3)),
        bf[:0],
        np.zeros((0, 4, 3)),
        of[:0],
        K,
        W,
        H,
        np.zeros((0, H, W), bool),
        np.zeros((0, H, W), bool),
    )
    assert len(empty) == 0 and (empty.num_body_vertices, empty.num_object_vertices) == (10, 4)
    write_occlusion_table(tmp_path / "empty.parquet", "e", [], empty, "basketball")
    te = read_occlusion_table(tmp_path / "empty.parquet")
    assert te.body_bits.shape == (0, 10) and te.object_bits.shape == (0, 4)


# ----------------------------------------------------------------------------- mean maps
def _random_tables(tmp_path, sizes, nb=37, no=13, category="violin", seed=0):
    rng = np.random.default_rng(seed)
    paths, all_b, all_o = [], [], []
    for k, n in enumerate(sizes):
        b = rng.random((n, nb)) < rng.uniform(0.05, 0.6)
        o = rng.random((n, no)) < 0.4
        occ = FrameOcclusion([pack_bits(x) for x in b], [pack_bits(x) for x in o], b.sum(1), o.sum(1), nb, no)
        p = tmp_path / f"v{k}.parquet"
        write_occlusion_table(p, f"v{k}", np.arange(n) * 3, occ, category)
        paths.append(p)
        all_b.append(b)
        all_o.append(o)
    return paths, np.concatenate(all_b), np.concatenate(all_o)


def test_mean_equals_naive_average_and_round_trips(tmp_path):
    paths, b, o = _random_tables(tmp_path, [5, 1, 12, 0, 7])
    m = mean_occlusion(paths)
    naive_b = np.array([sum(row[i] for row in b) / len(b) for i in range(b.shape[1])])
    naive_o = np.array([sum(row[i] for row in o) / len(o) for i in range(o.shape[1])])
    assert m.n_frames == 25 and m.category == "violin"
    assert np.allclose(m.body, naive_b, atol=0, rtol=1e-12) and np.allclose(m.object, naive_o, atol=0, rtol=1e-12)
    # a subset of tables (e.g. the train videos only) averages only those frames
    m2 = mean_occlusion([read_occlusion_table(p) for p in paths[:2]])
    assert m2.n_frames == 6 and np.allclose(m2.body, b[:6].mean(0))
    f = tmp_path / "occlusion" / "violin.mean.npz"
    save_mean_occlusion(f, m)
    assert f.exists() and not list(f.parent.glob(".*tmp*"))
    back = load_mean_occlusion(f, category="violin")
    assert back.n_frames == 25 and back.category == "violin"
    assert np.array_equal(back.body, m.body) and np.array_equal(back.object, m.object)
    with np.load(f, allow_pickle=False) as z:  # plain arrays only
        assert all(z[k].dtype != object for k in z.files)
    with pytest.raises(SchemaError, match="expected 'cello'"):
        load_mean_occlusion(f, category="cello")


def test_mean_rejects_bad_inputs(tmp_path):
    paths, _, _ = _random_tables(tmp_path, [3, 2])
    other, _, _ = _random_tables(tmp_path / "o", [2], category="cello")
    with pytest.raises(ValueError, match="category 'cello', expected 'violin'"):
        mean_occlusion(paths + other)
    diff, _, _ = _random_tables(tmp_path / "d", [2], nb=40)
    with pytest.raises(ValueError, match="40 body"):
        mean_occlusion(paths + diff)
    with pytest.raises(ValueError, match="at least one"):
        mean_occlusion([])
    empty, _, _ = _random_tables(tmp_path / "e", [0, 0])
    with pytest.raises(ValueError, match="no frames"):
        mean_occlusion(empty)
    z = mean_occlusion(empty, allow_empty=True)
    assert z.n_frames == 0 and z.body.shape == (37,) and not z.body.any()
    # a pickled npz is refused
    bad = tmp_path / "bad.mean.npz"
    np.savez(
        bad,
        schema=np.array("occlusion_mean"),
        version=np.array(1),
        body=np.array([object()], dtype=object),
        object=np.zeros(3),
        n_frames=np.array(1),
        category=np.array("x"),
    )
    with pytest.raises(SchemaError):
        load_mean_occlusion(bad)
    with pytest.raises(SchemaError, match="no such"):
        load_mean_occlusion(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        save_mean_occlusion(tmp_path / "x.npz", MeanOcclusion(np.array([1.5]), np.zeros(2), 1, "violin"))


# ----------------------------------------------------------------------------- contact candidates
def test_contact_candidates_threshold():
    c = np.array([1, 1, 0, 1, 1, 0], bool)
    m = np.array([0.9, 0.3, 0.95, 0.31, 0.0, 0.1])
    idx, w = contact_candidates(c, m, 0.3)
    assert idx.tolist() == [0, 3] and np.allclose(w, [0.9, 0.31])  # strict: 0.3 * 1 is not > 0.3
    idx, w = contact_candidates(c, m, 0.0)
    assert idx.tolist() == [0, 1, 3]
    idx, w = contact_candidates(c, m, 1.0)
    assert len(idx) == 0 and len(w) == 0
    idx, w = contact_candidates(c, m, -1.0)  # every product > -1
    assert idx.tolist() == list(range(6)) and np.allclose(w, c * m)
    assert idx.dtype == np.int64


@pytest.mark.parametrize(
    "c,m,eta,match",
    [
        (np.ones(4, bool), np.ones(5) * 0.5, 0.1, "shape of frame_bits"),
        (np.ones((2, 2), bool), np.ones((2, 2)), 0.1, r"shape \(V,\)"),
        (np.ones(3, bool), np.array([0.1, np.nan, 0.2]), 0.1, "mean_map contains NaN"),
        (np.ones(3, bool), np.array([0.1, 1.2, 0.2]), 0.1, r"mean_map must lie in \[0, 1\]"),
        (np.ones(3, bool), np.ones(3) * 0.5, float("nan"), "eta must be finite"),
        (np.ones(3, bool), np.ones(3) * 0.5, "x", "eta must be a real number"),
    ],
)
def test_contact_candidates_bad_inputs(c, m, eta, match):
    with pytest.raises(ValueError, match=match):
        contact_candidates(c, m, eta)


# ----------------------------------------------------------------------------- figure
def test_figure_shows_heat_on_both_meshes(tmp_path):
    body = sphere(np.zeros(3), 0.5)
    obj = box(np.zeros(3), [0.6, 0.3, 0.1])
    mb = np.zeros(len(body[0]))
    mb[body[0][:, 2] > 0.3] = 0.8  # the front cap (faces +z, towards the front view)
    mo = np.clip(obj[0][:, 0] + 0.3, 0, 1)
    m = MeanOcclusion(mb, mo, 42, "skateboard")
    img = mean_occlusion_figure(m, body[0], body[1], obj[0], obj[1], size=96)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[1] == 4 * 96
    red = (img[..., 0] > 150) & (img[..., 1] < 90) & (img[..., 2] < 90)
    panels = [red[:, k * 96 : (k + 1) * 96].sum() for k in range(4)]
    assert panels[0] > 100  # body front: the red cap
    assert panels[1] < panels[0] / 10  # body back: no cap
    assert panels[2] > 20 and panels[3] > 20
    write_mean_occlusion_figure(tmp_path / "skateboard.png", m, body[0], body[1], obj[0], obj[1], size=64)
    assert (tmp_path / "skateboard.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="mean maps have"):
        mean_occlusion_figure(m, body[0][:-1], body[1][:0], obj[0], obj[1])
    assert np.allclose(heat_colours(np.array([0.0, 0.5]))[0], 1.0)  # white at 0
    assert heat_colours(np.array([0.0, 0.5]))[1, 0] > 0.8 > heat_colours(np.array([0.0, 0.5]))[1, 1]  # red at max
