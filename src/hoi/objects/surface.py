"""Area-uniform sampling of triangle-mesh surfaces, the one sampler of the project (numpy, torch-free): the metrics'
chamfer distances and the template builder's symmetry detection both draw their points here."""

from __future__ import annotations

import numpy as np

__all__ = ["as_faces", "as_points", "face_areas", "sample_surface"]


def as_points(x, name: str, n: int | None = None, min_rows: int = 1) -> np.ndarray:
    """``x`` as a finite float64 ``(N, 3)`` array (``N == n`` if given, ``N >= min_rows``), else ``ValueError``."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric (N, 3) array ({e})") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
    if a.shape[0] < min_rows:
        raise ValueError(
            f"{name} is empty" if min_rows == 1 else f"{name} needs at least {min_rows} points, got {a.shape[0]}"
        )
    if not np.isfinite(a).all():
        raise ValueError(f"{name} holds NaN or infinite values")
    return a


def as_faces(f, name: str, num_vertices: int) -> np.ndarray:
    """``f`` as an int64 ``(F, 3)`` index array into ``num_vertices`` vertices, else ``ValueError``."""
    a = np.asarray(f)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (F, 3), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    if not np.issubdtype(a.dtype, np.integer):
        if not np.issubdtype(a.dtype, np.floating) or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
            raise ValueError(f"{name} must hold integer vertex indices, got dtype {a.dtype}")
    a = a.astype(np.int64)
    if a.min() < 0 or a.max() >= num_vertices:
        raise ValueError(f"{name} indexes vertices outside [0, {num_vertices}): range [{a.min()}, {a.max()}]")
    return a


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas.

    Args:
        vertices: ``(V, 3)`` float.
        faces: ``(F, 3)`` int indices into ``vertices``.

    Returns:
        ``(F,)`` float64 areas.
    """
    v = as_points(vertices, "vertices")
    f = as_faces(faces, "faces", len(v))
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
    v = as_points(vertices, "vertices")
    f = as_faces(faces, "faces", len(v))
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
