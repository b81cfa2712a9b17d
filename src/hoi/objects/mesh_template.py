"""Object templates from a dataset's own meshes (BEHAVE's scans), and template files.

The 8 WildHOI categories are authored as primitive specs (:mod:`hoi.objects.spec`); a dataset that ships its
objects as meshes (BEHAVE: ``objects/<name>/<name>_f1000.ply``) gets its templates from those meshes by the rules
below, so a new object is data, not code. :func:`template_from_mesh` applies them; :func:`save_template` /
:func:`read_template` store the result as a pickle-free ``.npz`` that the pipeline's jobs load
(:func:`hoi.objects.load_template` looks in the folders of ``$HOI_OBJECT_TEMPLATES`` first).

Rules (all on the template's vertices ``V``, in the mesh's own frame, metres)
    ========================  ==============================================================================
    what                      rule
    ========================  ==============================================================================
    symmetry                  *spherical* when the distances of surface samples from the vertex mean vary
                              by less than ``sphere_tol`` (2 %) of their mean; else *continuous about a principal axis*
                              when, for each of the three principal axes in turn, surface samples turned by
                              30, 60, 90 and 135 degrees about it lie within ``axis_tol`` (1.5 % of the size,
                              mean two-sided nearest-neighbour distance) of the untouched samples; else none.
                              Discrete symmetries (a box's half-turns) are not detected: those objects keep
                              ``none``, and their symmetric twins count as errors in the metrics.
    keypoints (no symmetry)   ``n_keypoints`` seeds by farthest-point sampling of the vertices, starting from
                              the vertex farthest from the vertex mean; keypoint ``k`` is the mean of the
                              ``max(3, V // (4 K))`` vertices nearest to seed ``k`` (the paper's "mean of a
                              vertex set").
    keypoints (axis)          the two ends of the axis: the mean of the vertices within 3 % of the extent of
                              the largest (``axis_end_pos``) and the smallest (``axis_end_neg``) coordinate
                              along it; on a surface of revolution both means lie on the axis.
    keypoints (spherical)     one, ``center``: the mean of all vertices.
    parts                     the Voronoi cells of the keypoint seeds on the vertices (``part_<k>``, one per
                              keypoint; ``surface`` for a sphere); a face takes the part of its first vertex.
                              Part-labelled 2D points (the annotation's clicks) name these parts.
    contact regions           ``surface``: every vertex. No part pairs can be derived for PHOSA's fine
                              interaction term from a scan; the PHOSA baseline skips that term for these
                              objects (its coarse and depth terms remain), and the fit table says so.
    typical size              the largest bounding-box extent (the mesh is at real size: scale 1).
    ========================  ==============================================================================
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from hoi.io import atomic_path

from .surface import sample_surface
from .symmetry import Symmetry, axis_angle_matrix
from .template import ObjectTemplate

__all__ = [
    "FORMAT",
    "detect_symmetry",
    "mesh_keypoints",
    "read_mesh",
    "read_template",
    "save_template",
    "template_from_mesh",
]

#: the template file's format tag and version (in its ``meta`` JSON)
FORMAT = ("hoi-object-template", 1)
_TEST_ANGLES_DEG = (30.0, 60.0, 90.0, 135.0)


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh file (PLY, OBJ, ...: anything ``trimesh`` reads) -> ``(V, 3)`` float64 vertices and
    ``(F, 3)`` int64 faces, as stored (no merging or reordering, so vertex indices stay the file's).

    Raises:
        ValueError: missing or unreadable file, no triangles, or non-finite vertices (the message names the file).
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: object mesh not found")
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds on a corrupt file
        raise ValueError(f"{path}: not a readable mesh ({type(e).__name__}: {e})") from None
    V = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    F = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(F) == 0 or len(V) < 4:
        raise ValueError(f"{path}: the mesh has no triangles ({len(V)} vertices, {len(F)} faces)")
    if not np.isfinite(V).all():
        raise ValueError(f"{path}: the mesh has non-finite vertex coordinates")
    return V, F


def _mean_nn(a: np.ndarray, b: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    return 0.5 * float(cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())


def detect_symmetry(
    V: np.ndarray, F: np.ndarray, sphere_tol: float = 0.02, axis_tol: float = 0.015, n_samples: int = 3000
) -> Symmetry:
    """The template's rotational symmetry by the rules of the module docstring (about the vertex mean, which
    should be the origin): ``Symmetry.ball()``, a continuous axis, or none.

    Args:
        V: ``(V, 3)`` vertices (metres). F: ``(F, 3)`` faces.
        sphere_tol: relative spread of the vertex radii below which the object is a ball.
        axis_tol: mean nearest-neighbour distance, relative to the size, below which a turn is a symmetry.
    """
    V = np.asarray(V, dtype=np.float64)
    c = V.mean(0)
    P = sample_surface(V - c, np.asarray(F), n_samples, np.random.default_rng(0))
    r = np.linalg.norm(P, axis=1)
    if r.std() < sphere_tol * r.mean():
        return Symmetry.ball()
    size = float((V.max(0) - V.min(0)).max())
    _, vecs = np.linalg.eigh(np.cov((V - c).T))
    for axis in vecs.T[::-1]:  # the largest principal axis first
        if all(_mean_nn(P @ axis_angle_matrix(axis, np.radians(a)).T, P) < axis_tol * size for a in _TEST_ANGLES_DEG):
            axis = axis * (1.0 if axis[np.argmax(np.abs(axis))] > 0 else -1.0)
            return Symmetry(axis=axis)
    return Symmetry.none()


def mesh_keypoints(
    V: np.ndarray, symmetry: Symmetry, n_keypoints: int = 8
) -> tuple[list[str], list[np.ndarray], np.ndarray]:
    """Keypoints and parts by the rules of the module docstring.

    Returns:
        ``names``, ``K`` int64 vertex-index arrays (keypoint ``k`` = the mean of ``V[sets[k]]``) and ``(V,)``
        int64 part labels (the nearest keypoint seed; all 0 for a ball).
    """
    V = np.asarray(V, dtype=np.float64)
    n = len(V)
    c = V.mean(0)
    if symmetry.spherical:
        return ["center"], [np.arange(n, dtype=np.int64)], np.zeros(n, dtype=np.int64)
    if symmetry.axis is not None:
        x = (V - c) @ symmetry.axis
        band = 0.03 * (x.max() - x.min())
        sets = [np.flatnonzero(x >= x.max() - band), np.flatnonzero(x <= x.min() + band)]
        seeds = np.stack([V[s].mean(0) for s in sets])
        names = ["axis_end_pos", "axis_end_neg"]
    else:
        if n_keypoints < 1:
            raise ValueError(f"n_keypoints must be >= 1, got {n_keypoints}")
        picked = [int(np.argmax(np.linalg.norm(V - c, axis=1)))]
        d = np.linalg.norm(V - V[picked[0]], axis=1)
        for _ in range(min(n_keypoints, n) - 1):
            picked.append(int(np.argmax(d)))
            d = np.minimum(d, np.linalg.norm(V - V[picked[-1]], axis=1))
        seeds = V[picked]
        m = max(3, n // (4 * len(picked)))
        sets = [np.argsort(np.linalg.norm(V - s, axis=1), kind="stable")[:m] for s in seeds]
        names = [f"kp_{k}" for k in range(len(picked))]
    part = np.argmin(np.linalg.norm(V[:, None] - seeds[None], axis=2), axis=1).astype(np.int64)
    return names, [np.sort(s).astype(np.int64) for s in sets], part


def template_from_mesh(
    name: str,
    V: np.ndarray,
    F: np.ndarray,
    n_keypoints: int = 8,
    origin_offset: np.ndarray | None = None,
    source: str = "",
) -> ObjectTemplate:
    """An :class:`ObjectTemplate` from a mesh at real size, by the rules of the module docstring.

    Args:
        name: the category name.
        V: ``(V, 3)`` vertices in the template frame (metres; BEHAVE: the scan minus its vertex mean).
        F: ``(F, 3)`` faces.
        n_keypoints: keypoints of an object without a continuous symmetry.
        origin_offset: ``(3,)`` the point of the mesh file that became the origin (recorded only).
        source: the mesh file, for messages.
    """
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    sym = detect_symmetry(V, F)
    names, sets, vpart = mesh_keypoints(V, sym, n_keypoints)
    part_names = ("surface",) if sym.spherical else tuple(f"part_{k}" for k in range(len(names)))
    return ObjectTemplate(
        name=name,
        vertices=V.copy(),
        faces=F.copy(),
        vertex_part=vpart,
        face_part=vpart[F[:, 0]].copy(),
        vertex_body=np.zeros(len(V), dtype=np.int64),
        part_names=part_names,
        keypoint_names=tuple(names),
        keypoint_vertex_sets=tuple(sets),
        keypoint_parts=tuple(part_names[min(k, len(part_names) - 1)] for k in range(len(names))),
        contact_regions={"surface": np.arange(len(V), dtype=np.int64)},
        symmetry=sym,
        keypoint_permutations=np.arange(len(names), dtype=np.int64)[None],
        typical_size=float((V.max(0) - V.min(0)).max()),
        articulation={},
        origin_offset=np.zeros(3) if origin_offset is None else np.asarray(origin_offset, dtype=np.float64),
        source=str(source),
        canonical_frame="the dataset's mesh frame, origin at the vertex mean",
    )


def save_template(template: ObjectTemplate, path: str | os.PathLike) -> Path:
    """Write a template without articulation to a pickle-free ``.npz`` (atomically); returns the path."""
    if template.articulation:
        raise ValueError(f"{template.name}: articulated templates are authored as specs, not template files")
    sym = template.symmetry
    meta = {
        "format": FORMAT[0],
        "version": FORMAT[1],
        "name": template.name,
        "part_names": list(template.part_names),
        "keypoint_names": list(template.keypoint_names),
        "keypoint_parts": list(template.keypoint_parts),
        "contact_regions": list(template.contact_regions),
        "symmetry_names": list(sym.names),
        "spherical": bool(sym.spherical),
        "typical_size": template.typical_size,
        "source": template.source,
        "canonical_frame": template.canonical_frame,
    }
    arrays = {
        "vertices": template.vertices,
        "faces": template.faces,
        "vertex_part": template.vertex_part,
        "face_part": template.face_part,
        "keypoint_permutations": template.keypoint_permutations,
        "origin_offset": template.origin_offset,
        "symmetry_rotations": sym.rotations,
        "symmetry_axis": np.zeros(0) if sym.axis is None else sym.axis,
        "meta": np.array(json.dumps(meta)),
    }
    arrays |= {f"keypoint_set_{k}": s for k, s in enumerate(template.keypoint_vertex_sets)}
    arrays |= {f"contact_{k}": template.contact_regions[r] for k, r in enumerate(template.contact_regions)}
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)
    return path


def read_template(path: str | os.PathLike) -> ObjectTemplate:
    """Read a template file of :func:`save_template` (``allow_pickle=False``).

    Raises:
        ValueError: not such a file, another format or version, or a missing array (naming the file).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
        meta = json.loads(str(a["meta"]))
    except (OSError, ValueError, KeyError) as e:
        raise ValueError(f"{path}: not an object template file ({type(e).__name__}: {e})") from None
    if (meta.get("format"), meta.get("version")) != FORMAT:
        raise ValueError(f"{path}: template format {meta.get('format')!r} v{meta.get('version')}, expected {FORMAT}")
    try:
        axis = a["symmetry_axis"]
        sym = Symmetry(
            rotations=a["symmetry_rotations"],
            names=tuple(meta["symmetry_names"]),
            axis=axis if len(axis) else None,
            spherical=meta["spherical"],
        )
        return ObjectTemplate(
            name=meta["name"],
            vertices=a["vertices"],
            faces=a["faces"],
            vertex_part=a["vertex_part"],
            face_part=a["face_part"],
            vertex_body=np.zeros(len(a["vertices"]), dtype=np.int64),
            part_names=tuple(meta["part_names"]),
            keypoint_names=tuple(meta["keypoint_names"]),
            keypoint_vertex_sets=tuple(a[f"keypoint_set_{k}"] for k in range(len(meta["keypoint_names"]))),
            keypoint_parts=tuple(meta["keypoint_parts"]),
            contact_regions={r: a[f"contact_{k}"] for k, r in enumerate(meta["contact_regions"])},
            symmetry=sym,
            keypoint_permutations=a["keypoint_permutations"],
            typical_size=float(meta["typical_size"]),
            articulation={},
            origin_offset=a["origin_offset"],
            source=meta["source"],
            canonical_frame=meta["canonical_frame"],
        )
    except KeyError as e:
        raise ValueError(f"{path}: template file without {e}") from None
