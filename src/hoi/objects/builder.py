"""The generic template builder: interprets any category spec (see :mod:`hoi.objects.spec`).

Pipeline: every primitive instance (after ``repeat`` / ``mirror`` expansion) is meshed in
its local frame, placed into the authoring frame and turned into a manifold3d solid with
its own original id; the solids of each *rigid body* (the static parts, and the parts of
each articulation) are united with manifold3d; the bodies are concatenated (each a
closed shell, so the whole mesh is watertight and moving a body never tears faces). Face
part labels follow from the original ids (and ``regions``), vertex labels from the
incident face areas. Vertices and faces are put in a canonical, geometry-determined order
so that indices are reproducible across processes. Selectors are then resolved to
vertex index sets, the origin moved, and the symmetry group and its keypoint
permutations checked against the keypoints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from . import primitives as prim
from .spec import BOOLEAN_TYPES, SpecError, _collect_parts, load_spec, validate_spec
from .symmetry import Symmetry, axis_angle_matrix
from .template import Articulation, ObjectTemplate

__all__ = ["build_template"]

_DEFAULT_SEGMENTS = 16


@dataclass
class _Instance:
    part: str
    path: str
    solid: object  # manifold3d.Manifold
    body: int
    regions: list = field(default_factory=list)  # [(part, lo(3), hi(3))]
    back: tuple = (np.eye(3), np.zeros(3))  # affine taking instance coords to the original's


# ----------------------------------------------------------------------------- geometry
def _align_y_to(direction) -> np.ndarray:
    """``(3, 3)`` minimal rotation taking local +Y onto ``direction`` (half-turn about X if opposite)."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    y = np.array([0.0, 1.0, 0.0])
    c = float(y @ d)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    ax = np.cross(y, d)
    return axis_angle_matrix(ax / np.linalg.norm(ax), np.arctan2(np.linalg.norm(np.cross(y, d)), c))


def _placement(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """Linear part ``A (3, 3)`` and translation ``t (3,)`` of a primitive's placement."""
    S = np.diag(p.get("scale", [1.0, 1.0, 1.0]))
    if "start" in p:
        a, b = np.asarray(p["start"], float), np.asarray(p["end"], float)
        Ra = _align_y_to(b - a)
        t = 0.5 * (a + b)
    else:
        Ra = _align_y_to(p["axis"]) if "axis" in p else np.eye(3)
        t = np.asarray(p.get("center", [0.0, 0.0, 0.0]), float)
    Rr = Rotation.from_euler("xyz", p["rotate"], degrees=True).as_matrix() if "rotate" in p else np.eye(3)
    return Rr @ Ra @ S, t


def _curve(c, closed_default: bool, dim: int) -> tuple[np.ndarray, bool]:
    if isinstance(c, dict):
        e = prim.ellipse_points(c["ellipse"], c.get("segments", 48))
        if dim == 3:
            e = np.concatenate([e, np.zeros((len(e), 1))], axis=1)
        return e, True
    return np.asarray(c, dtype=np.float64), closed_default


def _seg(p, default=_DEFAULT_SEGMENTS) -> int:
    return int(p.get("segments", default))


def _local_mesh(p: dict, path: str, src: str) -> tuple[np.ndarray, np.ndarray]:
    """Mesh of primitive ``p`` in its local frame: ``(N, 3)``, ``(M, 3)``."""
    t = p["type"]
    length = None
    if "start" in p:
        length = float(np.linalg.norm(np.subtract(p["end"], p["start"])))
    phase = np.radians(p.get("phase_deg", 0.0))
    try:
        if t == "box":
            size = list(p["size"])
            if length is not None:
                size = [size[0], length, size[1]]
            return prim.box(size)
        if t == "cylinder":
            return prim.cylinder(
                p["radius"], length or p["height"], _seg(p), p.get("radius_top"), p.get("length_segments", 1), phase
            )
        if t == "capsule":
            return prim.capsule(
                p["radius"], length or p["height"], _seg(p), p.get("rings", 4), p.get("length_segments", 1), phase
            )
        if t == "sphere":
            return prim.sphere(p["radius"], p.get("subdivisions", 2))
        if t == "torus":
            return prim.torus(p["major_radius"], p["minor_radius"], _seg(p, 32), p.get("tube_segments", 8))
        if t == "annulus":
            return prim.annulus(p["inner_radius"], p["outer_radius"], p["height"], _seg(p, 32))
        if t == "lathe":
            prof = np.asarray(p["profile"], dtype=np.float64)
            if p.get("smooth", 1) > 1:
                prof = prim.catmull_rom(prof, p["smooth"], closed=False)
            prof = prim.subdivide_polyline(prof, p.get("max_edge"), closed=False)
            if np.any(prof[1:-1, 0] <= 0):
                raise ValueError("smoothed profile touches the axis")
            return prim.lathe(prof, _seg(p, 24), phase=phase)
        if t == "extrusion":
            pts, _ = _curve(p["outline"], True, 2)
            if p.get("mirror_x", False):
                mir = pts[::-1] * np.array([-1.0, 1.0])
                if abs(mir[0, 0]) < 1e-12:
                    mir = mir[1:]
                if len(mir) and abs(mir[-1, 0]) < 1e-12:
                    mir = mir[:-1]
                pts = np.concatenate([pts, mir], axis=0)
            if p.get("smooth", 1) > 1:
                pts = prim.catmull_rom(pts, p["smooth"], closed=True)
            pts = prim.subdivide_polyline(pts, p.get("max_edge"), closed=True)
            return prim.extrusion(pts, p["depth"])
        if t == "sweep":
            pts, closed = _curve(p["path"], bool(p.get("closed", False)), 3)
            if p.get("smooth", 1) > 1:
                pts = prim.catmull_rom(pts, p["smooth"], closed=closed)
            pts = prim.subdivide_polyline(pts, p.get("max_edge"), closed=closed)
            return prim.sweep(pts, closed, p["section"], p.get("up", (0.0, 0.0, 1.0)))
        if t in BOOLEAN_TYPES:
            import manifold3d as m3

            solids = []
            for i, c in enumerate(p["children"]):
                cp = f"{path}.children[{i}]"
                V, F = _local_mesh(c, cp, src)
                A, tt = _placement(c)
                solids.append(_to_solid(V @ A.T + tt, F, cp, src))
            op = {"union": m3.OpType.Add, "intersection": m3.OpType.Intersect, "difference": m3.OpType.Subtract}[t]
            out = m3.Manifold.batch_boolean(solids, op)
            if out.is_empty():
                raise ValueError(f"{t} of the children is empty")
            return _from_solid(out)[:2]
    except SpecError:
        raise
    except ValueError as e:
        raise SpecError(f"{src}: {path}: {e}") from e
    raise SpecError(f"{src}: {path}.type: unknown primitive type {t!r}")  # pragma: no cover


def _to_solid(V: np.ndarray, F: np.ndarray, path: str, src: str):
    import manifold3d as m3

    mesh = m3.Mesh64(
        vert_properties=np.ascontiguousarray(V, dtype=np.float64),
        tri_verts=np.ascontiguousarray(F, dtype=np.uint64),
    )
    s = m3.Manifold(mesh)
    if s.status() != m3.Error.NoError or s.is_empty():
        raise SpecError(f"{src}: {path}: primitive is not a valid closed solid ({s.status()})")
    return s


def _from_solid(s) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(N, 3)`` vertices, ``(M, 3)`` faces, run index ``(R+1,)`` (in faces), run ids ``(R,)``."""
    g = s.to_mesh64()
    V = np.asarray(g.vert_properties, dtype=np.float64)[:, :3]
    F = np.asarray(g.tri_verts, dtype=np.int64).reshape(-1, 3)
    mf = np.asarray(g.merge_from_vert, dtype=np.int64)
    if mf.size:
        idx = np.arange(len(V))
        idx[mf] = np.asarray(g.merge_to_vert, dtype=np.int64)
        F = idx[F]
        used = np.unique(F)
        remap = np.full(len(V), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        V, F = V[used], remap[F]
    ri = np.asarray(g.run_index, dtype=np.int64) // 3
    rid = np.asarray(g.run_original_id, dtype=np.int64)
    return V, F, ri, rid


def _mirror_matrix(axis: str) -> np.ndarray:
    M = np.eye(3)
    M["xyz".index(axis), "xyz".index(axis)] = -1.0
    return M


def _instances(spec: dict, src: str, body_of_part: dict[str, int]) -> list[_Instance]:
    out: list[_Instance] = []
    for i, p in enumerate(spec["primitives"]):
        path = f"primitives[{i}]"
        V0, F0 = _local_mesh(p, path, src)
        A, t = _placement(p)
        V0 = V0 @ A.T + t
        regions = [
            (
                r["part"],
                np.array([-np.inf if x is None else x for x in r["box"]["min"]]),
                np.array([np.inf if x is None else x for x in r["box"]["max"]]),
            )
            for r in p.get("regions", [])
        ]
        copies = [(np.eye(3), np.zeros(3))]
        if "repeat" in p:
            r = p["repeat"]
            c = np.asarray(r.get("point", [0.0, 0.0, 0.0]), float)
            copies = []
            for k in range(r["count"]):
                R = axis_angle_matrix(r["axis"], np.radians(r["angle_deg"] * k))
                copies.append((R, c - R @ c))
        for k, (R, b) in enumerate(copies):
            variants = [(np.eye(3), p["part"])]
            if "mirror" in p:
                variants.append((_mirror_matrix(p["mirror"]), p.get("mirror_part", p["part"])))
            for M, part in variants:
                L = M @ R
                off = M @ b
                V = V0 @ L.T + off
                F = F0 if np.linalg.det(L) > 0 else F0[:, ::-1]
                ip = (
                    f"{path}"
                    + (f" copy {k}" if len(copies) > 1 else "")
                    + (" (mirrored)" if M[0, 0] * M[1, 1] * M[2, 2] < 0 else "")
                )
                solid = _to_solid(V, F, ip, src)
                if "refine" in p:
                    solid = solid.refine_to_length(float(p["refine"]))
                solid = solid.as_original()
                Linv = np.linalg.inv(L)
                body = body_of_part[part]
                for rp, _, _ in regions:
                    if body_of_part[rp] != body:
                        raise SpecError(f"{src}: {path}.regions: part {rp!r} is in another rigid body than {part!r}")
                out.append(_Instance(part, ip, solid, body, regions, (Linv, -Linv @ off)))
    return out


# ----------------------------------------------------------------------------- selectors
def _vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])  # area-weighted
    vn = np.zeros_like(V)
    for k in range(3):
        np.add.at(vn, F[:, k], fn)
    n = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.maximum(n, 1e-300)


def _select(sel, V, normals, vpart, part_names, path, src) -> np.ndarray:
    items = sel if isinstance(sel, list) else [sel]
    union = np.zeros(len(V), dtype=bool)
    for it in items:
        m = np.ones(len(V), dtype=bool)
        if "parts" in it:
            ids = [part_names.index(n) for n in it["parts"] if n in part_names]
            m &= np.isin(vpart, ids)
        if "near" in it:
            d = np.linalg.norm(V - np.asarray(it["near"]["point"], float), axis=1)
            m &= d <= float(it["near"]["radius"])
        if "box" in it:
            lo = np.array([-np.inf if x is None else x for x in it["box"]["min"]])
            hi = np.array([np.inf if x is None else x for x in it["box"]["max"]])
            m &= np.all((V >= lo) & (V <= hi), axis=1)
        if "normal" in it:
            dvec = np.asarray(it["normal"]["direction"], float)
            dvec = dvec / np.linalg.norm(dvec)
            m &= normals @ dvec >= float(it["normal"]["min_dot"])
        if "nearest" in it:
            cand = np.flatnonzero(m)
            d = np.linalg.norm(V[cand] - np.asarray(it["nearest"]["point"], float), axis=1)
            keep = cand[np.argsort(d, kind="stable")[: int(it["nearest"]["count"])]]
            m = np.zeros(len(V), dtype=bool)
            m[keep] = True
        union |= m
    idx = np.flatnonzero(union).astype(np.int64)
    if idx.size == 0:
        raise SpecError(f"{src}: {path}: selector matched no vertices")
    return idx


# ----------------------------------------------------------------------------- symmetry
def _symmetry(spec: dict, src: str) -> tuple[Symmetry, np.ndarray]:
    """The finite group generated by ``symmetry.elements`` (closure) and its permutations ``(G, K)``."""
    sym = spec["symmetry"]
    K = len(spec["keypoints"])
    ident = np.arange(K, dtype=np.int64)
    if sym["type"] == "none":
        return Symmetry.none(), ident[None]
    if sym["type"] == "spherical":
        return Symmetry.ball(), ident[None]
    mats = [np.eye(3)]
    perms = [ident]
    names = ["identity"]
    gens = [
        (
            axis_angle_matrix(e["axis"], np.radians(e["angle_deg"])),
            np.asarray(e["keypoint_permutation"], dtype=np.int64),
            e["name"],
        )
        for e in sym.get("elements", [])
    ]

    def find(M):
        for j, X in enumerate(mats):
            if np.allclose(X, M, atol=1e-6):
                return j
        return -1

    frontier = list(gens)
    while frontier:
        M, pm, nm = frontier.pop(0)
        if find(M) >= 0:
            continue
        mats.append(M)
        perms.append(pm)
        names.append(nm)
        if len(mats) > 64:
            raise SpecError(f"{src}: symmetry.elements: the generated group is larger than 64")
        for G, pg, ng in gens:
            # (S_a S_b) kp[i] = kp[p_a[p_b[i]]]
            frontier.append((M @ G, pm[pg], f"{nm}*{ng}"))
            frontier.append((G @ M, pg[pm], f"{ng}*{nm}"))
    axis = sym.get("axis")
    try:
        s = Symmetry(rotations=np.stack(mats), names=tuple(names), axis=axis)
    except ValueError as e:
        raise SpecError(f"{src}: symmetry: {e}") from e
    return s, np.stack(perms)


def _check_symmetry(sym: Symmetry, perms: np.ndarray, kp: np.ndarray, tol: float, src: str):
    for S, pm, nm in zip(sym.rotations, perms, sym.names):
        err = np.linalg.norm(kp @ S.T - kp[pm], axis=1).max()
        if err > tol:
            raise SpecError(
                f"{src}: symmetry.elements: keypoints are not consistent with element {nm!r} "
                f"and its keypoint_permutation (max error {err:.4f} m > tolerance {tol:.4f} m)"
            )
    if sym.axis is not None:
        for th in (0.7, 2.0, np.pi):
            err = np.linalg.norm(kp @ axis_angle_matrix(sym.axis, th).T - kp, axis=1).max()
            if err > tol:
                raise SpecError(
                    f"{src}: symmetry.axis: keypoints must lie on the continuous symmetry axis "
                    f"(max error {err:.4f} m > tolerance {tol:.4f} m)"
                )


# ----------------------------------------------------------------------------- build
def _rigid_body_meshes(insts, part_names: list[str], art_names: list[str], src: str):
    """Each rigid body's primitives united into one mesh (body 0 static, then one per articulation), its faces
    labelled with their primitive's part (or a part region's): ``(V, F, face_part, vertex_body)``."""
    import manifold3d as m3

    by_id = {int(ins.solid.original_id()): ins for ins in insts}
    Vs, Fs, FPs, Bs = [], [], [], []
    nv = 0
    for b in range(len(art_names) + 1):
        members = [ins for ins in insts if ins.body == b]
        if not members:
            raise SpecError(
                f"{src}: articulation: rigid body {b} ({'static' if b == 0 else art_names[b - 1]}) has no primitives"
            )
        solid = m3.Manifold.batch_boolean([ins.solid for ins in members], m3.OpType.Add)
        if solid.status() != m3.Error.NoError or solid.is_empty():
            raise SpecError(f"{src}: union of rigid body {b} failed ({solid.status()})")
        V, F, ri, rid = _from_solid(solid)
        fpart = np.full(len(F), -1, dtype=np.int64)
        cent = V[F].mean(axis=1)
        for r in range(len(rid)):
            ins = by_id.get(int(rid[r]))
            if ins is None:
                raise SpecError(f"{src}: internal error: unknown face origin {rid[r]}")
            sl = slice(ri[r], ri[r + 1])
            lab = np.full(ri[r + 1] - ri[r], part_names.index(ins.part), dtype=np.int64)
            if ins.regions:
                A, t = ins.back
                c = cent[sl] @ A.T + t
                done = np.zeros(len(lab), dtype=bool)
                for rp, lo, hi in ins.regions:
                    inside = ~done & np.all((c >= lo) & (c <= hi), axis=1)
                    lab[inside] = part_names.index(rp)
                    done |= inside
            fpart[sl] = lab
        if np.any(fpart < 0):
            raise SpecError(f"{src}: internal error: faces without a part")
        Vs.append(V)
        Fs.append(F + nv)
        FPs.append(fpart)
        Bs.append(np.full(len(V), b, dtype=np.int64))
        nv += len(V)
    return np.concatenate(Vs), np.concatenate(Fs), np.concatenate(FPs), np.concatenate(Bs)


def _canonical_order(V, F, fpart, vbody):
    """The canonical ordering: vertices by (body, x, y, z); faces rotated to start at their smallest index, then
    sorted."""
    order = np.lexsort((V[:, 2], V[:, 1], V[:, 0], vbody))
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    V, vbody = V[order], vbody[order]
    F = inv[F]
    roll = np.argmin(F, axis=1)
    F = np.stack([F[np.arange(len(F)), (roll + k) % 3] for k in range(3)], axis=1)
    forder = np.lexsort((F[:, 2], F[:, 1], F[:, 0]))
    return V, F[forder], fpart[forder], vbody


def _vertex_parts(V, F, fpart, n_parts: int, src: str) -> np.ndarray:
    """Each vertex's part: the part with the largest incident face area."""
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    votes = np.zeros((len(V), n_parts))
    for k in range(3):
        np.add.at(votes, (F[:, k], fpart), area + 1e-30)
    vpart = np.argmax(votes, axis=1).astype(np.int64)
    if np.any(votes.sum(axis=1) == 0):
        raise SpecError(f"{src}: internal error: unreferenced vertices")
    return vpart


def _keypoint_sets(spec: dict, V, normals, vpart, part_names: list[str], src: str):
    """The keypoints' vertex sets, names and parts (the spec's ``part``, its selector's first part, or the part of
    most of its vertices)."""
    kp_sets, kp_names, kp_parts = [], [], []
    for i, k in enumerate(spec["keypoints"]):
        idx = _select(k["select"], V, normals, vpart, part_names, f"keypoints[{i}] ({k['name']}).select", src)
        kp_sets.append(idx)
        kp_names.append(k["name"])
        if "part" in k:
            kp_parts.append(k["part"])
        else:
            first = k["select"][0] if isinstance(k["select"], list) else k["select"]
            if "parts" in first:
                kp_parts.append(first["parts"][0])
            else:
                kp_parts.append(part_names[int(np.bincount(vpart[idx]).argmax())])
    return kp_sets, kp_names, kp_parts


def _articulations(arts: dict, vbody, offset) -> dict:
    """The spec's articulations (rigid body ``i`` is the ``i``-th), their axes in the template's frame."""
    out = {}
    for bi, an in enumerate(arts, start=1):
        a = arts[an]
        d = np.asarray(a["axis_direction"], float)
        lim = a.get("limits", [-np.pi, np.pi])
        out[an] = Articulation(
            name=an,
            parts=tuple(a["parts"]),
            vertex_indices=np.flatnonzero(vbody == bi).astype(np.int64),
            axis_point=np.asarray(a["axis_point"], float) - offset,
            axis_direction=d / np.linalg.norm(d),
            limits=(float(lim[0]), float(lim[1])),
        )
        out[an].vertex_indices.setflags(write=False)
        out[an].axis_point.setflags(write=False)
        out[an].axis_direction.setflags(write=False)
    return out


def build_template(spec: str | Path | dict, source: str | None = None) -> ObjectTemplate:
    """Build an :class:`~hoi.objects.template.ObjectTemplate` from a spec.

    Args:
        spec: path of a YAML spec file, or an already-parsed spec mapping.
        source: name used in error messages for a mapping (default ``"<dict>"``).

    Raises:
        SpecError (``ValueError``): malformed spec (message names the file and field),
            an empty selector, keypoints inconsistent with the declared symmetry, ...
    """

    if isinstance(spec, dict):
        src = source or "<dict>"
        spec = validate_spec(spec, src)
    else:
        src = str(spec)
        spec = load_spec(spec)

    arts = spec.get("articulation", {}) or {}
    art_names = list(arts)
    body_of_part: dict[str, int] = {}
    for bi, an in enumerate(art_names, start=1):
        for pn in arts[an]["parts"]:
            body_of_part[pn] = bi
    for pn in _collect_parts(spec["primitives"]):
        body_of_part.setdefault(pn, 0)

    insts = _instances(spec, src, body_of_part)
    # part order: order of first appearance (primitive order, then regions)
    part_names: list[str] = []
    for ins in insts:
        for pn in [ins.part] + [r[0] for r in ins.regions]:
            if pn not in part_names:
                part_names.append(pn)
    V, F, fpart, vbody = _canonical_order(*_rigid_body_meshes(insts, part_names, art_names, src))
    vpart = _vertex_parts(V, F, fpart, len(part_names), src)
    normals = _vertex_normals(V, F)
    kp_sets, kp_names, kp_parts = _keypoint_sets(spec, V, normals, vpart, part_names, src)
    contacts = {
        name: _select(s, V, normals, vpart, part_names, f"contact_regions.{name}", src)
        for name, s in spec["contact_regions"].items()
    }

    origin = spec.get("origin", "bbox_center")
    if origin == "bbox_center":
        offset = 0.5 * (V.min(axis=0) + V.max(axis=0))
    elif origin == "none":
        offset = np.zeros(3)
    else:
        offset = np.asarray(origin, dtype=np.float64)
    V = V - offset
    articulations = _articulations(arts, vbody, offset)

    kp = np.stack([V[idx].mean(axis=0) for idx in kp_sets])
    sym, perms = _symmetry(spec, src)
    tol = float(spec["symmetry"].get("tolerance", 0.01 * float(spec["typical_size"])))
    _check_symmetry(sym, perms, kp, tol, src)

    return ObjectTemplate(
        name=spec["name"],
        vertices=V,
        faces=F.astype(np.int64),
        vertex_part=vpart,
        face_part=fpart,
        vertex_body=vbody,
        part_names=tuple(part_names),
        keypoint_names=tuple(kp_names),
        keypoint_vertex_sets=tuple(kp_sets),
        keypoint_parts=tuple(kp_parts),
        contact_regions=contacts,
        symmetry=sym,
        keypoint_permutations=perms.astype(np.int64),
        typical_size=float(spec["typical_size"]),
        articulation=articulations,
        origin_offset=np.asarray(offset, dtype=np.float64),
        source=src,
        canonical_frame=spec.get("canonical_frame", ""),
    )
