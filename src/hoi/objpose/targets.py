"""The pose model's targets: the object's surface coordinates seen at each pixel (a correspondence map, CDPN's
"xyz" map), rendered from a labelled pose, and their symmetric twins.

**Coordinates** are template coordinates ``v`` normalised by the template's bounding box,
``(v - centre) / half_extent`` in ``[-1, 1]`` per axis (:class:`CoordinateFrame`; the authors divide by a
per-category constant, ``CORR_NORM``).

**Twins.** A pose ``R`` and ``R' = R S`` (``S`` a symmetry) render the same image; the pixel that sees template
point ``v`` under ``R`` sees ``v' = R'^T R v = S^T v`` under ``R'``. The model cannot tell the twins apart, so a
target is a set of twins and the loss takes the better (:func:`twin_rotations`):

- a finite group ``{S_g}`` (the skateboard's nose/tail, the barbell's ends): one twin per element, as the authors'
  "coor_sym" twin of the two symmetric objects they treat (huochf/WildHOI, ``dataset_pipeline/08``);
- a continuous axis ``a`` (the bat, the barbell's bar): the rotation about ``a`` is not seen, so each twin is first
  made canonical: turned about ``a`` until the camera centre, in template coordinates, lies in the half-plane
  spanned by ``a`` and ``+e2`` (``e1, e2`` a fixed basis of the plane normal to ``a``, ``e1 x e2 = a``). Any two
  poses that differ by a turn about ``a`` then have the same target (the authors have no such rule for the bat);
- spherical (the ball): the one twin ``R' = I``, so the target is ``R v``, the surface in camera axes.

PnP on predicted coordinates then gives one twin; :func:`hoi.objects.rotation_error_deg` compares poses up to
the symmetry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi.objects import ObjectTemplate
from hoi.objects.symmetry import Symmetry, axis_angle_matrix
from hoi.render import interpolate, rasterize


@dataclass(frozen=True)
class CoordinateFrame:
    """The normalisation of template coordinates: ``(v - centre) / half`` (``(3,)`` each, metres)."""

    centre: np.ndarray
    half: np.ndarray

    @classmethod
    def of(cls, template: ObjectTemplate) -> CoordinateFrame:
        v = np.asarray(template.vertices, dtype=np.float64)
        lo, hi = v.min(0), v.max(0)
        return cls(0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 1e-6))

    def normalise(self, v: np.ndarray) -> np.ndarray:
        return (np.asarray(v, dtype=np.float64) - self.centre) / self.half

    def denormalise(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=np.float64) * self.half + self.centre


def _plane_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``e1, e2`` orthonormal, normal to ``axis``, with ``e1 x e2 = axis`` (fixed per axis)."""
    a = np.asarray(axis, dtype=np.float64)
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    e1 = np.cross(helper, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(a, e1)


def canonical_about_axis(R: np.ndarray, t: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``R @ Rot(axis, theta)``: the pose turned about the template axis until the camera centre
    ``c = -R'^T t`` (template coordinates) has no ``e1`` component and a positive ``e2`` one (see the module
    docstring). ``R (3, 3)``, ``t (3,)``."""
    e1, e2 = _plane_basis(axis)
    c = -np.asarray(R).T @ np.asarray(t)
    alpha = np.arctan2(c @ e2, c @ e1)  # c's angle in the plane, from e1 towards e2
    return np.asarray(R) @ axis_angle_matrix(axis, alpha - np.pi / 2)


def twin_rotations(R: np.ndarray, t: np.ndarray, symmetry: Symmetry) -> np.ndarray:
    """``(G', 3, 3)`` the canonical twins ``R'`` of the pose ``(R (3, 3), t (3,))`` (module docstring); element 0
    is ``R`` itself where the category has no continuous or spherical symmetry."""
    if symmetry.spherical:
        return np.eye(3)[None]
    twins = np.asarray(R, dtype=np.float64)[None] @ symmetry.rotations
    if symmetry.axis is not None:
        twins = np.stack([canonical_about_axis(Rg, t, symmetry.axis) for Rg in twins])
    return twins


def render_coordinates(
    template: ObjectTemplate, R: np.ndarray, t: np.ndarray, K, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """The template at camera-frame pose ``X = V R^T + t`` rendered with ``K (4,)``: its mask ``(H, W)`` bool and
    the template coordinates ``v`` it shows ``(H, W, 3)`` float64 (metres, 0 outside the mask)."""
    V = np.asarray(template.vertices, dtype=np.float64)
    frag = rasterize([(V @ np.asarray(R).T + np.asarray(t), template.faces)], *np.asarray(K, float), width, height)
    return frag.mask(0), interpolate(frag, 0, V)


def twin_targets(coords: np.ndarray, R: np.ndarray, twins: np.ndarray, frame: CoordinateFrame) -> np.ndarray:
    """``(G', ..., 3)`` the normalised coordinates each twin pose sees at the pixels of ``coords (..., 3)``
    (template coordinates under pose ``R``): ``v' = R'^T R v``."""
    M = np.swapaxes(twins, -1, -2) @ np.asarray(R)  # (G', 3, 3)
    return frame.normalise(np.einsum("gij,...j->g...i", M, coords))
