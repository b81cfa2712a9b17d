"""The :class:`ObjectTemplate` data type (one per object category) and its articulation."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .symmetry import Symmetry, axis_angle_matrix

__all__ = ["Articulation", "ObjectTemplate"]


@dataclass(frozen=True, eq=False)
class Articulation:
    """A revolute joint: rotates the vertices of some parts about a fixed axis.

    Attributes:
        name: parameter name used by :meth:`ObjectTemplate.vertices_at` (e.g. ``"steer"``).
        parts: names of the parts that move.
        vertex_indices: ``(M,)`` int64 indices of the moving vertices.
        axis_point: ``(3,)`` a point on the axis, template (canonical) frame, metres.
        axis_direction: ``(3,)`` unit axis direction; positive angles turn right-handed about it.
        limits: ``(lo, hi)`` allowed angles in radians (``lo <= 0 <= hi``).
    """

    name: str
    parts: tuple[str, ...]
    vertex_indices: np.ndarray
    axis_point: np.ndarray
    axis_direction: np.ndarray
    limits: tuple[float, float]

    def rotation(self, angle: float) -> np.ndarray:
        """``(3, 3)`` rotation about :attr:`axis_direction` by ``angle`` radians."""
        return axis_angle_matrix(self.axis_direction, float(angle))

    def transform_points(self, points: np.ndarray, angle: float) -> np.ndarray:
        """Rotate ``points (N, 3)`` about the joint axis by ``angle``; returns ``(N, 3)``."""
        R = self.rotation(angle)
        p = self.axis_point
        return (np.asarray(points, dtype=np.float64) - p) @ R.T + p


@dataclass(frozen=True, eq=False)
class ObjectTemplate:
    """A watertight, part-labelled object template in its canonical frame (metres).

    Array attributes are read-only. Shapes: ``V`` vertices, ``F`` faces, ``K`` keypoints,
    ``P`` parts, ``G`` finite symmetry elements.

    Attributes:
        name: category name.
        vertices: ``(V, 3)`` float64 rest-pose vertices (articulations at 0).
        faces: ``(F, 3)`` int64 outward-oriented triangles.
        vertex_part: ``(V,)`` int64 index into :attr:`part_names` for every vertex.
        face_part: ``(F,)`` int64 index into :attr:`part_names` for every face.
        vertex_body: ``(V,)`` int64 rigid body of every vertex (0 = static, ``i`` = the
            ``i``-th articulation); rigid bodies are separate closed shells.
        part_names: ``(P,)`` part names.
        keypoint_names: ``(K,)`` keypoint names.
        keypoint_vertex_sets: ``K`` int64 arrays; keypoint ``k`` is the mean of
            ``vertices[keypoint_vertex_sets[k]]``.
        keypoint_parts: ``(K,)`` the part each keypoint is annotated on.
        contact_regions: name -> int64 vertex indices likely touched by a person.
        symmetry: the rotational :class:`~hoi.objects.symmetry.Symmetry`.
        keypoint_permutations: ``(G, K)`` int64; row ``g`` pairs with
            ``symmetry.rotations[g]`` (= ``S``): ``keypoints @ S.T == keypoints[perm]``. A
            pose ``R`` and its twin ``R @ S`` therefore see keypoint ``k`` where the other
            sees keypoint ``perm[k]``: relabel ``X_twin = X[..., perm, :]``.
        typical_size: real-world size in metres (largest extent); relative scale ``s = 1``.
        articulation: name -> :class:`Articulation`.
        origin_offset: ``(3,)`` the authoring-frame point that became the origin.
        source: path of the spec file.
        canonical_frame: human-readable description of the axes.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    vertex_part: np.ndarray
    face_part: np.ndarray
    vertex_body: np.ndarray
    part_names: tuple[str, ...]
    keypoint_names: tuple[str, ...]
    keypoint_vertex_sets: tuple[np.ndarray, ...]
    keypoint_parts: tuple[str, ...]
    contact_regions: Mapping[str, np.ndarray]
    symmetry: Symmetry
    keypoint_permutations: np.ndarray
    typical_size: float
    articulation: Mapping[str, Articulation]
    origin_offset: np.ndarray
    source: str = ""
    canonical_frame: str = ""

    def __post_init__(self):
        for k in (
            "vertices",
            "faces",
            "vertex_part",
            "face_part",
            "vertex_body",
            "keypoint_permutations",
            "origin_offset",
        ):
            getattr(self, k).setflags(write=False)
        for a in self.keypoint_vertex_sets:
            a.setflags(write=False)
        for a in self.contact_regions.values():
            a.setflags(write=False)
        object.__setattr__(self, "contact_regions", MappingProxyType(dict(self.contact_regions)))
        object.__setattr__(self, "articulation", MappingProxyType(dict(self.articulation)))

    # ------------------------------------------------------------------ sizes
    @property
    def num_vertices(self) -> int:
        """``V``."""
        return int(len(self.vertices))

    @property
    def num_keypoints(self) -> int:
        """``K``."""
        return len(self.keypoint_names)

    @property
    def extents(self) -> np.ndarray:
        """``(3,)`` axis-aligned bounding-box side lengths of the rest pose, metres."""
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    # ------------------------------------------------------------------ parts
    def part_index(self, name: str) -> int:
        """Index of part ``name`` in :attr:`part_names` (``ValueError`` if unknown)."""
        try:
            return self.part_names.index(name)
        except ValueError:
            raise ValueError(f"{self.name}: unknown part {name!r}; parts are {list(self.part_names)}") from None

    def part_vertices(self, name: str) -> np.ndarray:
        """``(M,)`` int64 indices of the vertices labelled ``name`` (``vertex_part == index``)."""
        return np.flatnonzero(self.vertex_part == self.part_index(name)).astype(np.int64)

    def part_faces(self, name: str) -> np.ndarray:
        """``(M,)`` int64 indices of the faces labelled ``name``."""
        return np.flatnonzero(self.face_part == self.part_index(name)).astype(np.int64)

    # ------------------------------------------------------------------ articulation
    def vertices_at(self, **params: float) -> np.ndarray:
        """``(V, 3)`` vertices with articulation parameters applied (radians).

        Parameters are the names in :attr:`articulation` (e.g. ``steer=0.3`` for the
        bicycle); omitted ones stay at 0. Unknown names or values outside the joint limits
        raise ``ValueError``. A category without articulation accepts no parameters.
        """
        V = np.array(self.vertices, dtype=np.float64, copy=True)
        for name, angle in params.items():
            art = self.articulation.get(name)
            if art is None:
                raise ValueError(
                    f"{self.name}: unknown articulation parameter {name!r}; valid: {sorted(self.articulation)}"
                )
            angle = float(angle)
            lo, hi = art.limits
            if not lo - 1e-12 <= angle <= hi + 1e-12:
                raise ValueError(f"{self.name}: {name}={angle} outside limits [{lo}, {hi}]")
            if angle != 0.0:
                idx = art.vertex_indices
                V[idx] = art.transform_points(V[idx], angle)
        return V

    def keypoint_weights(self) -> np.ndarray:
        """``(K, V)`` float64 averaging matrix: ``keypoints == W @ vertices`` (any pose)."""
        W = np.zeros((self.num_keypoints, self.num_vertices))
        for k, idx in enumerate(self.keypoint_vertex_sets):
            W[k, idx] = 1.0 / len(idx)
        return W

    def keypoints_at(self, **params: float) -> np.ndarray:
        """``(K, 3)`` keypoints (means of their vertex sets) of :meth:`vertices_at` ``(**params)``."""
        V = self.vertices_at(**params) if params else self.vertices
        return np.stack([V[idx].mean(axis=0) for idx in self.keypoint_vertex_sets], axis=0)

    @property
    def keypoints(self) -> np.ndarray:
        """``(K, 3)`` rest-pose keypoints, template frame, metres."""
        return self.keypoints_at()

    # ------------------------------------------------------------------ export
    def to_trimesh(self, colored: bool = False, **params: float):
        """A ``trimesh.Trimesh`` of :meth:`vertices_at` ``(**params)`` (``process=False``).

        ``colored=True`` sets per-face colours by part.
        """
        import trimesh

        mesh = trimesh.Trimesh(vertices=self.vertices_at(**params), faces=np.asarray(self.faces), process=False)
        if colored:
            rng = np.random.default_rng(0)
            palette = rng.integers(40, 255, size=(len(self.part_names), 3))
            rgba = np.concatenate([palette[self.face_part], np.full((len(self.faces), 1), 255)], axis=1).astype(
                np.uint8
            )
            mesh.visual.face_colors = rgba
        return mesh

    def __repr__(self) -> str:
        return (
            f"ObjectTemplate({self.name!r}, V={self.num_vertices}, F={len(self.faces)}, "
            f"K={self.num_keypoints}, parts={len(self.part_names)}, "
            f"symmetry={self.symmetry.kind}, articulation={sorted(self.articulation)})"
        )
