"""Surface sampling and chamfer distances (metres in, metres out).

- :func:`sample_surface`: area-weighted uniform points on a triangle mesh.
- :func:`chamfer_distance`: symmetric chamfer between two point sets, ``mean_a d(a, B) + mean_b d(b, A)``
  (Euclidean, not squared), via :class:`scipy.spatial.cKDTree`.
- :func:`mesh_chamfer`: chamfer between surface samples of two meshes with the same faces.

The chamfer of two *independent* samplings of one surface is not zero: with ``n`` samples on a surface of area
``A`` each mean nearest-neighbour distance is about ``0.5 * sqrt(A / n)`` (a planar Poisson process), so the
chamfer has a noise floor of about ``sqrt(A / n)`` (≈1.3 cm for an adult body, ``A ≈ 1.8 m²``, ``n = 10,000``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from . import _checks

__all__ = ["chamfer_distance", "face_areas", "mesh_chamfer", "sample_surface"]


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas.

    Args:
        vertices: ``(V, 3)`` float.
        faces: ``(F, 3)`` int indices into ``vertices``.

    Returns:
        ``(F,)`` float64 areas.
    """
    v = _checks.points(vertices, "vertices")
    f = _checks.faces(faces, "faces", len(v))
    tri = v[f]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform random points on a triangle mesh surface.

    A face is drawn with probability proportional to its area, then a point uniformly inside it with the
    square-root barycentric trick: ``p = (1 - sqrt(r1)) a + sqrt(r1) (1 - r2) b + sqrt(r1) r2 c`` for
    ``r1, r2 ~ U[0, 1)``.

    Args:
        vertices: ``(V, 3)`` float.
        faces: ``(F, 3)`` int indices into ``vertices``.
        n: number of samples (``>= 1``).
        rng: the random generator (consumed: ``n`` face draws and ``2 n`` uniforms).

    Returns:
        ``(n, 3)`` float64 points.

    Raises:
        ValueError: bad shapes, NaNs, ``n < 1``, or a mesh of zero total area.
    """
    v = _checks.points(vertices, "vertices")
    f = _checks.faces(faces, "faces", len(v))
    if isinstance(n, bool) or int(n) != n or int(n) < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    n = int(n)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    tri = v[f]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = area.sum()
    if not total > 0.0:
        raise ValueError("vertices/faces: the mesh has zero surface area")
    cdf = np.cumsum(area)
    face = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(f) - 1)
    r = rng.random((2, n))
    sq = np.sqrt(r[0])
    w = np.stack([1.0 - sq, sq * (1.0 - r[1]), sq * r[1]], axis=1)  # (n, 3)
    return np.einsum("nk,nkd->nd", w, tri[face])


def chamfer_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric chamfer distance ``mean_i min_j |a_i - b_j| + mean_j min_i |b_j - a_i|``.

    Args:
        a: ``(N, 3)`` points.
        b: ``(M, 3)`` points.

    Returns:
        The sum of the two mean nearest-neighbour distances (same unit as the input).
    """
    a = _checks.points(a, "a")
    b = _checks.points(b, "b")
    # Larger leaves: surface samples make a skewed tree; 3x faster queries than the default 16, same exact result.
    d_ab, _ = cKDTree(b, leafsize=64).query(a, k=1)
    d_ba, _ = cKDTree(a, leafsize=64).query(b, k=1)
    return float(d_ab.mean() + d_ba.mean())


def mesh_chamfer(
    pred_vertices: np.ndarray,
    true_vertices: np.ndarray,
    faces: np.ndarray,
    n_samples: int = 10000,
    rng: np.random.Generator | None = None,
) -> float:
    """Chamfer distance between ``n_samples`` surface samples of each of two meshes sharing ``faces``.

    Args:
        pred_vertices: ``(V, 3)`` predicted mesh vertices.
        true_vertices: ``(V, 3)`` ground-truth mesh vertices.
        faces: ``(F, 3)`` the shared triangles.
        n_samples: samples per mesh (10,000 in the paper's protocol).
        rng: random generator; ``None`` uses ``numpy.random.default_rng(0)`` (reproducible). The truth is
            sampled first, then the prediction.

    Returns:
        :func:`chamfer_distance` of the two sample sets (metres for metre input; see the module docstring for
        its sampling noise floor).
    """
    true_vertices = _checks.points(true_vertices, "true_vertices")
    pred_vertices = _checks.points(pred_vertices, "pred_vertices", n=len(true_vertices))
    faces = _checks.faces(faces, "faces", len(true_vertices))
    rng = np.random.default_rng(0) if rng is None else rng
    true_s = sample_surface(true_vertices, faces, n_samples, rng)
    pred_s = sample_surface(pred_vertices, faces, n_samples, rng)
    return chamfer_distance(pred_s, true_s)
