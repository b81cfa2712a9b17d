"""Per-frame occlusion maps: which body and object vertices lie in the human-object occlusion region.

See the package docstring (:mod:`hoi.occlusion`) for the precise rules.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi.render import DEFAULT_NEAR, rasterize

from . import _checks

#: Default front/back depth tolerance in metres (see :func:`occlusion_bits`).
DEFAULT_DEPTH_TOL = 0.01
#: Front/back tests: ``"pixel"`` (own render's depth at the vertex's pixel) or ``"ray"`` (Embree ray to the vertex).
VISIBILITY_MODES = ("pixel", "ray")
#: The tolerance is at least this fraction of the vertex depth (float32 depth maps and Embree self-hits).
_REL_EPS = 1e-5


@dataclass(frozen=True, eq=False)
class MeshOcclusion:
    """Per-vertex results for one mesh (body or object) of one frame.

    Attributes:
        bits: ``(V,)`` bool occlusion map (the paper's ``c_h`` / ``c_o``).
        front: ``(V,)`` bool, True where the vertex is on the front surface (visible in the mesh's own render,
            within the depth tolerance); meaningful where ``in_image``. With ``visibility="ray"`` the exact ray
            test is made for the ``in_overlap`` vertices (the only ones whose bit it decides), the pixel test
            elsewhere.
        in_image: ``(V,)`` bool, the vertex is in front of the near plane and projects inside the image.
        pixel: ``(V, 2)`` int64 ``(row, col)`` of the pixel the vertex projects into; ``-1`` where not in_image.
        in_overlap: ``(V,)`` bool, in_image and the pixel is in the occlusion region.
    """

    bits: np.ndarray
    front: np.ndarray
    in_image: np.ndarray
    pixel: np.ndarray
    in_overlap: np.ndarray


@dataclass(frozen=True, eq=False)
class OcclusionDetail:
    """Everything :func:`occlusion_detail` computes for one frame.

    Attributes:
        body, object: :class:`MeshOcclusion` of each mesh.
        body_silhouette, object_silhouette: ``(H, W)`` bool amodal silhouettes of the fitted meshes (each
            rendered alone, so the other mesh does not cut it).
        overlap: ``(H, W)`` bool occlusion region = ``body_silhouette & object_silhouette``.
        body_depth, object_depth: ``(H, W)`` float32 camera-frame z of each mesh rendered alone (+inf off it).
    """

    body: MeshOcclusion
    object: MeshOcclusion
    body_silhouette: np.ndarray
    object_silhouette: np.ndarray
    overlap: np.ndarray
    body_depth: np.ndarray
    object_depth: np.ndarray


def _front_by_rays(
    verts: np.ndarray,
    faces: np.ndarray,
    idx: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    proj: tuple,
    near: float,
    tol: float,
) -> np.ndarray:
    """Exact visibility of vertices ``idx`` (projections ``u, v``) in their own mesh: no face of the mesh crosses
    the segment from the near plane to the vertex at a depth below ``z - tol`` (Embree occlusion rays, float32).

    A ray to a vertex projects to the single image point of the vertex, so only faces whose projected bounding
    box contains one of the query points can block it: the Embree scene holds just the faces whose box meets the
    box of the query points (and, conservatively, every face reaching behind the near plane).
    """
    out = np.ones(len(idx), dtype=bool)
    if len(idx) == 0 or len(faces) == 0:
        return out
    p = verts[idx]
    z = p[:, 2]
    tol_eff = np.maximum(tol, _REL_EPS * z)
    t_far = (z - tol_eff - near) / (z - near)
    live = t_far > 0  # vertices closer than near + tol cannot be hidden
    if not live.any():
        return out
    fx, fy, cx, cy = proj
    zf = verts[:, 2][faces]  # (F, 3)
    ok = zf >= near
    zs = np.where(ok, zf, 1.0)
    fu = fx * verts[:, 0][faces] / zs + cx
    fv = fy * verts[:, 1][faces] / zs + cy
    ul, vl = u[live], v[live]
    keep = ~ok.all(1) | (
        (fu.max(1) >= ul.min()) & (fu.min(1) <= ul.max()) & (fv.max(1) >= vl.min()) & (fv.min(1) <= vl.max())
    )
    if not keep.any():
        return out
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(
        scene, np.ascontiguousarray(verts, dtype=np.float32), np.ascontiguousarray(faces[keep], dtype=np.int32)
    )
    pl = p[live]
    origin = pl * (near / z[live])[:, None]  # the ray's point on the near plane
    hit = scene.run(
        np.ascontiguousarray(origin, dtype=np.float32),
        np.ascontiguousarray(pl - origin, dtype=np.float32),
        query="OCCLUDED",
        dists=np.ascontiguousarray(t_far[live], dtype=np.float32),
    )
    out[np.flatnonzero(live)] = np.asarray(hit) < 0
    return out


def _mesh_pass(
    verts, faces, fx, fy, cx, cy, width, height, near, own_depth, overlap, person_or_object_mask, tol, visibility
):
    z = verts[:, 2]
    in_front = z >= near
    zs = np.where(in_front, z, 1.0)
    u = fx * verts[:, 0] / zs + cx
    v = fy * verts[:, 1] / zs + cy
    in_image = in_front & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    idx = np.flatnonzero(in_image)
    pixel = np.full((len(verts), 2), -1, dtype=np.int64)
    # the pixel a projected point lies in (hoi.render convention); the clamp only guards float edge cases
    row = np.minimum(np.floor(v[idx]).astype(np.int64), height - 1)
    col = np.minimum(np.floor(u[idx]).astype(np.int64), width - 1)
    pixel[idx, 0] = row
    pixel[idx, 1] = col
    front = np.ones(len(verts), dtype=bool)
    # a vertex whose pixel is off its own silhouette has nothing of its mesh in front of it: front (depth = inf)
    front[idx] = z[idx] <= own_depth[row, col].astype(np.float64) + np.maximum(tol, _REL_EPS * z[idx])
    in_overlap = np.zeros(len(verts), dtype=bool)
    in_overlap[idx] = overlap[row, col]
    if visibility == "ray":  # exact test where it decides a bit (in the region); the pixel test elsewhere
        q = np.flatnonzero(in_overlap)
        front[q] = _front_by_rays(verts, faces, q, u[q], v[q], (fx, fy, cx, cy), near, tol)
    m = np.zeros(len(verts), dtype=bool)
    m[idx] = person_or_object_mask[row, col]
    # front & mask==0  or  back & mask==1
    bits = in_overlap & (front != m)
    return MeshOcclusion(bits=bits, front=front, in_image=in_image, pixel=pixel, in_overlap=in_overlap)


def occlusion_detail(
    body_verts_cam,
    body_faces,
    obj_verts_cam,
    obj_faces,
    K,
    width: int,
    height: int,
    person_mask,
    object_mask,
    *,
    depth_tol: float = DEFAULT_DEPTH_TOL,
    visibility: str = "pixel",
    near: float = DEFAULT_NEAR,
    backend: str = "auto",
) -> OcclusionDetail:
    """:func:`occlusion_bits` with all intermediate maps (silhouettes, depths, front flags, pixels)."""
    width, height = _checks.image_size(width, height)
    fx, fy, cx, cy = _checks.intrinsics(K)
    bv = _checks.vertices(body_verts_cam, "body_verts_cam")
    bf = _checks.faces(body_faces, len(bv), "body_faces")
    ov = _checks.vertices(obj_verts_cam, "obj_verts_cam")
    of = _checks.faces(obj_faces, len(ov), "obj_faces")
    pm = _checks.mask(person_mask, width, height, "person_mask")
    om = _checks.mask(object_mask, width, height, "object_mask")
    tol = _checks.positive(depth_tol, "depth_tol")
    near = _checks.positive(near, "near", allow_zero=False)
    if visibility not in VISIBILITY_MODES:
        raise ValueError(f"visibility must be one of {VISIBILITY_MODES}, got {visibility!r}")

    # amodal: each mesh rendered alone (one call with both would give only the nearer one per pixel)
    db = rasterize([(bv, bf)], fx, fy, cx, cy, width, height, near=near, backend=backend).depth
    do = rasterize([(ov, of)], fx, fy, cx, cy, width, height, near=near, backend=backend).depth
    sb = np.isfinite(db)
    so = np.isfinite(do)
    overlap = sb & so
    args = (fx, fy, cx, cy, width, height, near)
    body = _mesh_pass(bv, bf, *args, db, overlap, pm, tol, visibility)
    obj = _mesh_pass(ov, of, *args, do, overlap, om, tol, visibility)
    return OcclusionDetail(
        body=body, object=obj, body_silhouette=sb, object_silhouette=so, overlap=overlap, body_depth=db, object_depth=do
    )


def occlusion_bits(
    body_verts_cam,
    body_faces,
    obj_verts_cam,
    obj_faces,
    K,
    width: int,
    height: int,
    person_mask,
    object_mask,
    *,
    depth_tol: float = DEFAULT_DEPTH_TOL,
    visibility: str = "pixel",
    near: float = DEFAULT_NEAR,
    backend: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Occlusion maps of one frame: ``(body_bits (Vb,) bool, obj_bits (Vo,) bool)``.

    Args:
        body_verts_cam: ``(Vb, 3)`` fitted body vertices in the OpenCV camera frame (metres).
        body_faces: ``(Fb, 3)`` int faces.
        obj_verts_cam: ``(Vo, 3)`` fitted object vertices in the camera frame; obj_faces: ``(Fo, 3)``.
        K: ``(fx, fy, cx, cy)``, a 3x3 matrix, or an :class:`hoi.geometry.Intrinsics`.
        width, height: image size in pixels.
        person_mask, object_mask: ``(H, W)`` bool (or 0/1, or packed bytes from :func:`hoi.tables.pack_mask`)
            observed (modal) segmentation masks of the image.
        depth_tol: metres, >= 0; the front/back tolerance (see ``visibility``); at least ``1e-5 * z`` is used, for
            the float32 depth maps.
        visibility: how a vertex is put on the front or the back surface of its own mesh:
            ``"pixel"`` (default): front iff its depth ``z <= D + depth_tol``, ``D`` the depth of the mesh rendered
            alone at the vertex's pixel centre (what the render shows there);
            ``"ray"``: front iff no face of the mesh crosses the ray from the camera to the vertex itself at a
            depth below ``z - depth_tol`` (exact, resolution-independent; Embree occlusion rays).
        near: near plane of the renders; vertices with ``z < near`` are not occluded.
        backend: :func:`hoi.render.rasterize` backend.

    Raises:
        ValueError: naming the bad input (shapes, NaN/inf vertices, face indices, non-binary masks, intrinsics).

    The rules are in the :mod:`hoi.occlusion` docstring.
    """
    d = occlusion_detail(
        body_verts_cam,
        body_faces,
        obj_verts_cam,
        obj_faces,
        K,
        width,
        height,
        person_mask,
        object_mask,
        depth_tol=depth_tol,
        visibility=visibility,
        near=near,
        backend=backend,
    )
    return d.body.bits, d.object.bits
