"""What the object annotator is asked to click: the click protocol shared by whoever clicks (a person in Label
Studio, the synthetic world's simulated annotator, the pose model's proposals) and the click solver
(:func:`hoi.objpose.clicks.solve_object_poses`), so that the clicks mean what the solver assumes.

Two protocols (config ``clicks.protocol``):

- ``keypoints``, **the paper's** (supplementary, "Object Keypoint Set"): every part of the object mesh has a few
  predefined 3D keypoints, "most of them on the edge of the mesh"; the annotator clicks the image position of each
  one that is visible and labels the click with its part only (not with which keypoint it is). The solver's point
  set ``P_l`` of the objective (*) is then the part's keypoints, and (*) is exact: a click *is* the projection of
  one of them. The paper's authors pick the keypoints by hand and do not publish the sets; ``hoi`` picks
  ``per_part`` of each part's vertices by farthest-point sampling from the vertex farthest from the part's
  centroid (:func:`annotation_keypoints`): the part's extremes (ends, corners, rims) first, which is where a
  person would put them. A person annotating real frames is shown the same points (docs/loop.md).
- ``outline``: points anywhere on the visible outline of each part (:mod:`hoi.objpose.outline`). A click then
  matches no fixed 3D point, so the solver needs its contour stage. Measured on the larger loop world
  (``config/loop.yaml``; ``benchmarks/diagnose_click_protocol.py``: the world's own clicks of 60 random train frames,
  solved from no start): 4 outline clicks a part left the median rotation error at 35.3 deg on skateboard and
  15.6 deg on cello, 73% and 42% of frames over 20 deg, though the poses fit their clicks to 0.4-0.8 px; clicked
  in the paper's protocol (6 keypoints a part): 8.3 and 5.7 deg, 20% and 2% over 20 deg (docs/measurements.md).
  Kept as the comparison.

A spherical object (the basketball) is clicked on its outline in either protocol (:meth:`ClickProtocol.for_template`):
no point of a ball tells one view from another, and a hemisphere shows too few of a few predefined points.

A keypoint is **visible** when the surface the image shows at its pixel is not in front of it by more than
``visibility_tol`` (a fraction of the object's size): the object's own other side hides it, and so does the person
where the render holds the person; a keypoint outside the image is not clicked. Clicks are at most ``max_clicks``,
taken round-robin over the parts in each part's keypoint order (the most spread-out first), parts with more
visible keypoints first: ``(max_clicks, 3)`` rows ``[u, v, part]`` sorted by part, padded with ``[nan, nan, -1]``.

What a person is shown (:func:`keypoint_sheet`, each Label Studio round's reference image, in the part labels'
colours :data:`PART_COLOURS`): ``python -m hoi.objpose.protocol --category cello --out cello.keypoints.png``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: one colour per part, cycled: the keypoint sheet's and the Label Studio part labels' (hoi.review.tasks), so a
#: person matches a label to its keypoints by colour
PART_COLOURS = ("#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45", "#9a6324")

__all__ = [
    "PART_COLOURS",
    "PROTOCOLS",
    "ClickProtocol",
    "annotation_keypoint_vertices",
    "annotation_keypoints",
    "keypoint_clicks",
    "keypoint_sheet",
    "pose_keypoint_clicks",
    "visible_keypoints",
]

PROTOCOLS = ("keypoints", "outline")


@dataclass(frozen=True)
class ClickProtocol:
    """``kind``: ``"keypoints"`` (the paper's) or ``"outline"``; ``per_part``: keypoints a part (``keypoints``) or
    clicks a visible part (``outline``); ``max_clicks``: rows of a frame's clicks; ``visibility_tol``: how far
    (a fraction of the template's typical size) a surface may lie in front of a keypoint that still counts as
    visible (the depth of a rim seen edge-on)."""

    kind: str = "keypoints"
    per_part: int = 6
    max_clicks: int = 24
    visibility_tol: float = 0.02

    def __post_init__(self):
        if self.kind not in PROTOCOLS:
            raise ValueError(f"click protocol must be one of {PROTOCOLS}, got {self.kind!r}")
        if int(self.per_part) != self.per_part or self.per_part < 1:
            raise ValueError(f"click protocol per_part must be an integer >= 1, got {self.per_part!r}")
        if int(self.max_clicks) != self.max_clicks or self.max_clicks < 1:
            raise ValueError(f"click protocol max_clicks must be an integer >= 1, got {self.max_clicks!r}")
        if not (np.isfinite(self.visibility_tol) and self.visibility_tol >= 0):
            raise ValueError(f"click protocol visibility_tol must be finite and >= 0, got {self.visibility_tol!r}")

    @classmethod
    def from_settings(cls, settings: dict | None) -> ClickProtocol:
        """From the config's ``clicks`` block (``{"protocol": ..., "per_part": ...}``); None: the outline protocol
        with 4 clicks a part, what ``hoi`` clicked before the paper's protocol (kept for old callers)."""
        if settings is None:
            return cls("outline", 4)
        unknown = sorted(set(settings) - {"protocol", "per_part", "max_clicks", "visibility_tol"})
        if unknown:
            raise ValueError(f"clicks: unknown keys {unknown}")
        return cls(
            str(settings.get("protocol", "keypoints")),
            int(settings.get("per_part", 6)),
            int(settings.get("max_clicks", 24)),
            float(settings.get("visibility_tol", 0.02)),
        )

    def for_template(self, template) -> ClickProtocol:
        """The protocol as it applies to ``template``: a spherical object (a ball) has no point that tells one
        view from another, so every protocol clicks its outline there (the solver only finds its translation)."""
        if self.kind == "keypoints" and bool(template.symmetry.spherical):
            return ClickProtocol("outline", self.per_part, self.max_clicks, self.visibility_tol)
        return self

    @property
    def refine(self) -> str:
        """The solver's refinement: the contour stage for outline clicks, none for keypoints (objective (*) is
        exact there)."""
        return "contour" if self.kind == "outline" else "none"


@lru_cache(maxsize=64)
def annotation_keypoint_vertices(template, per_part: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """The keypoints of the paper's click protocol as template vertices: ``index (N,)`` int64 into
    ``template.vertices`` and ``part (N,)`` int64, up to ``per_part`` a part, each part's in farthest-point order
    (the first is the part's vertex farthest from its centroid). Vertex indices, so that an articulated object's
    keypoints move with its mesh (``template.vertices_at``). Deterministic; read-only, cached."""
    if int(per_part) != per_part or per_part < 1:
        raise ValueError(f"per_part must be an integer >= 1, got {per_part!r}")
    V = np.asarray(template.vertices, dtype=np.float64)
    vp = np.asarray(template.vertex_part, dtype=np.int64)
    index, part = [], []
    for p in range(len(template.part_names)):
        ids = np.flatnonzero(vp == p)
        if not len(ids):
            continue
        P = V[ids]
        order = [int(np.argmax(np.linalg.norm(P - P.mean(0), axis=1)))]
        d = np.linalg.norm(P - P[order[0]], axis=1)
        while len(order) < min(int(per_part), len(P)):
            j = int(np.argmax(d))
            if d[j] <= 0:
                break
            order.append(j)
            d = np.minimum(d, np.linalg.norm(P - P[j], axis=1))
        index.append(ids[order])
        part.append(np.full(len(order), p, dtype=np.int64))
    index, part = np.concatenate(index), np.concatenate(part)
    index.setflags(write=False)
    part.setflags(write=False)
    return index, part


def annotation_keypoints(template, per_part: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """The protocol's keypoints at the template's rest pose: ``points (N, 3)`` float64 (template frame, before
    scale) and ``point_part (N,)`` int64 (:func:`annotation_keypoint_vertices`)."""
    index, part = annotation_keypoint_vertices(template, per_part)
    return np.asarray(template.vertices, dtype=np.float64)[index], part


def visible_keypoints(points_cam, K, depth, tol_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Projections ``uv (N, 2)`` (pixel centres at ``+0.5``) of camera-frame points ``points_cam (N, 3)`` with
    ``K (4,)`` ``(fx, fy, cx, cy)``, and which are visible ``(N,)`` bool: in front of the camera, inside the
    ``depth (H, W)`` image (a render's depth, ``+inf`` where nothing is), and not behind the surface seen at their
    pixel by more than ``tol_m`` metres."""
    X = np.asarray(points_cam, dtype=np.float64)
    fx, fy, cx, cy = np.asarray(K, dtype=np.float64).reshape(4)
    depth = np.asarray(depth)
    H, W = depth.shape
    z = X[:, 2]
    front = z > 1e-6
    zs = np.where(front, z, 1.0)
    uv = np.stack([fx * X[:, 0] / zs + cx, fy * X[:, 1] / zs + cy], axis=1)
    inside = front & (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
    col = np.clip(np.floor(uv[:, 0]), 0, W - 1).astype(np.int64)
    row = np.clip(np.floor(uv[:, 1]), 0, H - 1).astype(np.int64)
    seen = depth[row, col].astype(np.float64)
    return uv, inside & (seen >= z - float(tol_m))


def keypoint_clicks(points_cam, parts, K, depth, tol_m: float, max_clicks: int, rng=None, noise_px: float = 0.0):
    """The paper's clicks on one frame: of the keypoints ``points_cam (N, 3)`` (camera frame) of parts
    ``parts (N,)`` (each part's in the protocol's order), those visible in ``depth (H, W)`` (:func:`visible_keypoints`;
    the render the clicker sees: the person included for the world's annotator, the object alone for the pose
    model's proposal) are clicked at their projections with ``K (4,)``, ``noise_px`` isotropic Gaussian noise drawn
    from ``rng`` and clipped to the image. Returns ``(max_clicks, 3)`` rows ``[u, v, part]`` (module docstring)."""
    parts = np.asarray(parts, dtype=np.int64)
    uv, vis = visible_keypoints(points_cam, K, depth, tol_m)
    idx = np.flatnonzero(vis)
    per = np.bincount(parts[idx], minlength=int(parts.max(initial=0)) + 1)
    rank = np.zeros(len(parts), dtype=np.int64)  # position among its part's visible keypoints
    for p in np.unique(parts[idx]):
        sel = idx[parts[idx] == p]
        rank[sel] = np.arange(len(sel))
    chosen = sorted(idx.tolist(), key=lambda i: (rank[i], -per[parts[i]], parts[i]))[: int(max_clicks)]
    chosen.sort(key=lambda i: (parts[i], rank[i]))
    out = np.full((int(max_clicks), 3), np.nan)
    out[:, 2] = -1.0
    if chosen:
        c = np.asarray(chosen)
        u, v = uv[c, 0].copy(), uv[c, 1].copy()
        if noise_px > 0:
            if rng is None:
                raise ValueError("keypoint_clicks: noise_px > 0 needs an rng")
            noise = rng.standard_normal((len(c), 2)) * float(noise_px)
            H, W = np.asarray(depth).shape
            u, v = np.clip(u + noise[:, 0], 0.0, W), np.clip(v + noise[:, 1], 0.0, H)
        out[: len(c)] = np.stack([u, v, parts[c].astype(np.float64)], axis=1)
    return out


def pose_keypoint_clicks(template, R, t, scale, K, depth, protocol: ClickProtocol, rng=None, noise_px: float = 0.0):
    """:func:`keypoint_clicks` of ``template``'s rest-pose keypoints at the camera-frame pose ``(R (3, 3), t (3,))``
    and relative ``scale``; the visibility tolerance is ``protocol.visibility_tol`` of the scaled typical size."""
    pts, parts = annotation_keypoints(template, protocol.per_part)
    X = float(scale) * pts @ np.asarray(R, dtype=np.float64).T + np.asarray(t, dtype=np.float64)
    tol = protocol.visibility_tol * float(template.typical_size) * float(scale)
    return keypoint_clicks(X, parts, K, depth, tol, protocol.max_clicks, rng, noise_px)


def keypoint_sheet(template, per_part: int = 6, size: int = 360) -> np.ndarray:
    """``(size, 3 size, 3)`` uint8 RGB: the template from the front, the side and above, each part's keypoints
    drawn in the part's colour and numbered by part: what a person annotating in the ``keypoints`` protocol is shown
    (the paper's figure of its keypoint sets)."""
    import cv2

    from hoi.geometry import look_at
    from hoi.render import rasterize, shade

    V = np.asarray(template.vertices, dtype=np.float64)
    centre = 0.5 * (V.min(0) + V.max(0))
    radius = float(np.linalg.norm(V.max(0) - V.min(0))) / 2 + 1e-9
    pts, parts = annotation_keypoints(template, per_part)
    n = len(template.part_names)
    colours = np.array([[int(h[i : i + 2], 16) for i in (1, 3, 5)] for h in PART_COLOURS], dtype=np.uint8)
    colours = colours[np.arange(n) % len(colours)]
    f = size * 1.2
    K = np.array([f, f, size / 2, size / 2])
    panels = []
    for eye_dir, up in (((0, 0, 1), (0, 1, 0)), ((1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, -1))):
        eye = centre + 3.2 * radius * np.asarray(eye_dir, float)
        R = np.asarray(look_at(eye, centre, up), dtype=np.float64)
        Vc = (V - eye) @ R.T
        frag = rasterize([(Vc, template.faces)], *K, size, size)
        img = shade(frag, [(Vc, template.faces)], [np.full((len(V), 3), 0.8)], background=(255, 255, 255))
        img = np.ascontiguousarray(img)
        Xc = (pts - eye) @ R.T
        uv, vis = visible_keypoints(Xc, K, frag.depth, 0.02 * float(template.typical_size))
        for (u, v), p, seen in zip(uv, parts, vis):
            c = tuple(int(x) for x in colours[p])
            cv2.circle(img, (int(u), int(v)), 5 if seen else 3, c, -1 if seen else 1, cv2.LINE_AA)
        panels.append(img)
    sheet = np.concatenate(panels, 1)
    for p, name in enumerate(template.part_names):
        c = tuple(int(x) for x in colours[p])
        cv2.putText(sheet, name, (8, 18 + 16 * p), cv2.FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv2.LINE_AA)
    return sheet


def main(argv=None) -> None:
    """``python -m hoi.objpose.protocol --category C --out keypoints.png``: the keypoint sheet of a category."""
    import argparse

    import cv2

    from hoi.objects import load_template

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--category", required=True)
    ap.add_argument("--per-part", type=int, default=6)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    sheet = keypoint_sheet(load_template(a.category), a.per_part)
    if not cv2.imwrite(a.out, cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
        raise SystemExit(f"{a.out}: could not write the image")
    print(a.out)


if __name__ == "__main__":
    main()
