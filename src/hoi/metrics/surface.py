"""Surface sampling and chamfer distances (metres in, metres out).

- :func:`sample_surface` (:mod:`hoi.objects.surface`, shared with the template builder): area-weighted uniform
  points on a triangle mesh.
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

from hoi.objects.surface import face_areas, sample_surface

from . import _checks

__all__ = ["chamfer_distance", "face_areas", "mesh_chamfer", "sample_surface"]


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
    # Trees for surface samples: larger leaves than the default 16 (3x faster queries) and sliding-midpoint splits
    # instead of median ones, kept unshrunk (balanced_tree, compact_nodes False): on the 88 chamfers of a default-world
    # cello metrics job, the initial estimate's took 47% less CPU and a fit's 10% less (alternated, 4 runs each),
    # every value equal to the median-split trees' (the nearest distances are exact either way).
    d_ab, _ = _tree(b).query(a, k=1)
    d_ba, _ = _tree(a).query(b, k=1)
    return float(d_ab.mean() + d_ba.mean())


def _tree(points: np.ndarray) -> cKDTree:
    return cKDTree(points, leafsize=64, balanced_tree=False, compact_nodes=False)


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
