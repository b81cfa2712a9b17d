"""Lambertian shading of :class:`~hoi.render.raster.Fragments` into RGB images."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .raster import DEFAULT_NEAR, Fragments, _gather, rasterize

# Direction *towards* the light in the camera frame (x right, y down, z forward):
# a key light above the camera, slightly to the left, shining into the scene.
DEFAULT_LIGHT_DIR = (-0.3, -0.6, -1.0)
DEFAULT_AMBIENT = 0.35
DEFAULT_BACKGROUND = (255, 255, 255)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) unit vertex normals: area-weighted mean of the incident face normals.

    Vertices used by no (non-degenerate) face get a zero normal.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n = np.zeros_like(v)
    if len(f):
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 area
        idx = f.ravel()
        for c in range(3):
            n[:, c] = np.bincount(idx, weights=np.repeat(fn[:, c], 3), minlength=len(v))
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def _colour_array(c, nv: int, k: int) -> np.ndarray:
    """A mesh colour as float (3,) or (V, 3) in [0, 1]."""
    a = np.asarray(c)
    if a.dtype == np.uint8:
        a = a.astype(np.float64) / 255.0
    elif np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float64)
    else:
        raise ValueError(f"colour of mesh {k} must be numeric, got dtype {a.dtype}")
    if a.shape not in ((3,), (nv, 3)):
        raise ValueError(f"colour of mesh {k} must have shape (3,) or ({nv}, 3), got {a.shape}")
    if not np.isfinite(a).all() or a.min() < 0 or a.max() > 1:
        raise ValueError(
            f"colour of mesh {k} must be RGB in [0, 1] (float) or 0..255 (uint8), got values in [{a.min()}, {a.max()}]"
        )
    return a


def _background(background, height: int, width: int) -> np.ndarray:
    if background is None:
        background = DEFAULT_BACKGROUND
    b = np.asarray(background)
    if b.shape == (height, width, 3):
        if b.dtype != np.uint8:
            raise ValueError(f"background image must be uint8, got {b.dtype}")
        return b.copy()
    if b.shape == (3,):
        if b.dtype == np.uint8 or np.issubdtype(b.dtype, np.integer):
            if b.min() < 0 or b.max() > 255:
                raise ValueError(f"background colour must be 0..255, got {background!r}")
            col = b.astype(np.uint8)
        elif np.issubdtype(b.dtype, np.floating):
            if not np.isfinite(b).all() or b.min() < 0 or b.max() > 1:
                raise ValueError(f"float background colour must be in [0, 1], got {background!r}")
            col = np.round(b * 255).astype(np.uint8)
        else:
            raise ValueError(f"background must be numeric, got dtype {b.dtype}")
        return np.broadcast_to(col, (height, width, 3)).copy()
    raise ValueError(f"background must be an ({height}, {width}, 3) uint8 image or an RGB colour, got shape {b.shape}")


def shade(
    fragments: Fragments,
    meshes: Sequence,
    colors: Sequence,
    light_dir=DEFAULT_LIGHT_DIR,
    ambient: float = DEFAULT_AMBIENT,
    background=None,
    normals: Sequence | None = None,
) -> np.ndarray:
    """Shade fragments into an (H, W, 3) uint8 **RGB** image (convert to BGR for cv2).

    Parameters
    ----------
    fragments : the output of :func:`rasterize` for exactly these ``meshes``.
    meshes : the meshes given to :func:`rasterize` (camera frame).
    colors : one entry per mesh: an RGB colour (3,) or per-vertex colours (V_k, 3);
        floats in [0, 1], or uint8 in 0..255.
    light_dir : (3,) direction *towards* the light in the camera frame (normalised
        here); the default lights from above-left of the camera.
    ambient : in [0, 1]; intensity = ambient + (1 - ambient) * max(0, n . l).
    background : None (white), an RGB colour, or an (H, W, 3) uint8 image; shown
        where no mesh is visible.
    normals : optional per-mesh (V_k, 3) vertex normals; default: smooth
        area-weighted vertex normals of each mesh.

    Shading is two-sided: where a face is seen from its back (its geometric normal
    points away from the camera), its interpolated normal is flipped, so open
    meshes (and their insides) are lit like their outsides.
    """
    if not isinstance(fragments, Fragments):
        raise ValueError(f"fragments must be a Fragments, got {type(fragments).__name__}")
    verts, faces = _gather(meshes)
    if len(verts) != fragments.num_meshes or any(
        len(v) != n or f.shape != g.shape for v, f, n, g in zip(verts, faces, fragments.num_vertices, fragments.faces)
    ):
        raise ValueError("meshes do not match the meshes the fragments were rasterised from")
    colors = list(colors) if not isinstance(colors, np.ndarray) or colors.ndim > 1 else [colors]
    if len(colors) != len(verts):
        raise ValueError(f"need one colour per mesh: {len(verts)} meshes, {len(colors)} colours")
    cols = [_colour_array(c, len(v), k) for k, (c, v) in enumerate(zip(colors, verts))]
    if normals is not None:
        normals = list(normals)
        if len(normals) != len(verts):
            raise ValueError(f"need one normal array per mesh: {len(verts)} meshes, {len(normals)}")
    light = np.asarray(light_dir, dtype=np.float64)
    if light.shape != (3,) or not np.isfinite(light).all() or np.linalg.norm(light) == 0:
        raise ValueError(f"light_dir must be a finite non-zero (3,) vector, got {light_dir!r}")
    light = light / np.linalg.norm(light)
    ambient = float(ambient)
    if not 0.0 <= ambient <= 1.0:
        raise ValueError(f"ambient must be in [0, 1], got {ambient}")

    h, w = fragments.height, fragments.width
    image = _background(background, h, w)
    inst = fragments.instance_id.ravel()
    for k, (v, f) in enumerate(zip(verts, faces)):
        flat = np.flatnonzero(inst == k)
        if len(flat) == 0:
            continue
        col = cols[k]
        if normals is None:
            vn = vertex_normals(v, f)
        else:
            vn = np.asarray(normals[k], dtype=np.float64)
            if vn.shape != (len(v), 3) or not np.isfinite(vn).all():
                raise ValueError(f"normals of mesh {k} must be finite with shape ({len(v)}, 3)")
        fid = fragments.face_id.ravel()[flat]
        b = fragments.bary.reshape(-1, 3)[flat].astype(np.float64)
        tri = f[fid]
        p0, p1, p2 = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
        n = vn[tri[:, 0]] * b[:, 0:1] + vn[tri[:, 1]] * b[:, 1:2] + vn[tri[:, 2]] * b[:, 2:3]
        fn = np.cross(p1 - p0, p2 - p0)
        # two-sided: where the face is seen from its back (its normal points away
        # from the camera at the origin), shade with the flipped normal
        back = np.einsum("ij,ij->i", fn, p0) > 0
        n[back] = -n[back]
        # fall back to the (camera-facing) face normal where vertex normals cancel
        ln = np.linalg.norm(n, axis=1)
        bad = ln < 1e-8
        if bad.any():
            fb = fn[bad]
            fb[np.einsum("ij,ij->i", fb, p0[bad]) > 0] *= -1
            n[bad] = fb
            ln[bad] = np.linalg.norm(fb, axis=1)
        lam = np.clip((n @ light) / np.maximum(ln, 1e-300), 0.0, None)
        inten = ambient + (1.0 - ambient) * lam
        if col.ndim == 1:
            rgb = inten[:, None] * col[None, :]
        else:
            vc = col[tri[:, 0]] * b[:, 0:1] + col[tri[:, 1]] * b[:, 1:2] + col[tri[:, 2]] * b[:, 2:3]
            rgb = inten[:, None] * vc
        image.reshape(-1, 3)[flat] = np.clip(np.round(rgb * 255.0), 0, 255).astype(np.uint8)
    return image


def render(
    meshes: Sequence,
    colors: Sequence,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    *,
    light_dir=DEFAULT_LIGHT_DIR,
    ambient: float = DEFAULT_AMBIENT,
    background=None,
    supersample: int = 1,
    near: float = DEFAULT_NEAR,
    backend: str = "auto",
) -> np.ndarray:
    """Rasterise and shade in one call: (H, W, 3) uint8 RGB.

    ``supersample = s > 1`` renders at ``s`` times the resolution (intrinsics
    scaled so the image plane is the same: ``fx*s, fy*s, cx*s, cy*s``) and
    box-filters down, which anti-aliases silhouette edges. The background image,
    if given, stays at the output resolution.
    """
    if isinstance(supersample, bool) or not isinstance(supersample, (int, np.integer)) or supersample < 1:
        raise ValueError(f"supersample must be a positive integer, got {supersample!r}")
    s = int(supersample)
    if s == 1:
        frags = rasterize(meshes, fx, fy, cx, cy, width, height, near=near, backend=backend)
        return shade(frags, meshes, colors, light_dir=light_dir, ambient=ambient, background=background)
    frags = rasterize(meshes, fx * s, fy * s, cx * s, cy * s, width * s, height * s, near=near, backend=backend)
    bg = _background(background, height, width)
    big_bg = np.repeat(np.repeat(bg, s, axis=0), s, axis=1)
    big = shade(frags, meshes, colors, light_dir=light_dir, ambient=ambient, background=big_bg)
    small = big.reshape(height, s, width, s, 3).astype(np.float32).mean(axis=(1, 3))
    return np.round(small).astype(np.uint8)


__all__ = ["shade", "render", "vertex_normals", "DEFAULT_LIGHT_DIR", "DEFAULT_AMBIENT"]
