"""The image condition's input: a square crop around the person and the object, and its batched augmentation.

Boxes are ``(x1, y1, x2, y2)`` in pixels (x right, y down, the pixel ``(i, j)`` covering ``[j, j+1) x [i, i+1)``).
The crop is the square centred on the union of the person and object boxes with side ``scale`` (1.2, as the
authors) times the larger side of the union, resized to ``size x size``; outside the image it is black.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
import torch
import torch.nn.functional as F


def _box(b, name: str) -> np.ndarray:
    b = np.asarray(b, dtype=np.float64)
    if b.shape != (4,):
        raise ValueError(f"{name} must have shape (4,) = (x1, y1, x2, y2), got {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError(f"{name} holds NaN or infinite values: {b}")
    if b[2] < b[0] or b[3] < b[1]:
        raise ValueError(f"{name} must have x2 >= x1 and y2 >= y1, got {b}")
    return b


def square_box(person_box, object_box=None, scale: float = 1.2) -> tuple[float, float, float]:
    """The crop square ``(cx, cy, side)`` in pixels for ``(4,)`` boxes; ``object_box=None`` uses the person only."""
    if not scale > 0:
        raise ValueError(f"scale must be > 0, got {scale}")
    p = _box(person_box, "person_box")
    u = p if object_box is None else _box(object_box, "object_box")
    x1, y1 = min(p[0], u[0]), min(p[1], u[1])
    x2, y2 = max(p[2], u[2]), max(p[3], u[3])
    side = max(x2 - x1, y2 - y1) * scale
    if not side > 0:
        raise ValueError(f"the union of the boxes is empty: person {p}, object {u}")
    return 0.5 * (x1 + x2), 0.5 * (y1 + y2), float(side)


def square_crop(image: np.ndarray, person_box, object_box=None, size: int = 64, scale: float = 1.2) -> np.ndarray:
    """Crop the square around the person and object boxes and resize it.

    Args:
        image: ``(H, W, 3)`` uint8.
        person_box, object_box: ``(4,)`` ``(x1, y1, x2, y2)`` pixels (``object_box=None``: person only).
        size: output side in pixels; scale: square side over the larger side of the boxes' union.
    Returns:
        ``(size, size, 3)`` uint8. The square is rounded to whole pixels (``x0 = round(cx - side / 2)``,
        ``side = round(side)``), padded with black where it leaves the image, then resized (area averaging when
        shrinking, bilinear when enlarging).
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
    if int(size) != size or size < 1:
        raise ValueError(f"size must be a positive integer, got {size}")
    size = int(size)
    cx, cy, side = square_box(person_box, object_box, scale)
    s = max(1, int(round(side)))
    x0, y0 = int(round(cx - 0.5 * s)), int(round(cy - 0.5 * s))
    h, w = image.shape[:2]
    patch = np.zeros((s, s, 3), dtype=np.uint8)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + s, w), min(y0 + s, h)
    if sx1 > sx0 and sy1 > sy0:
        patch[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = image[sy0:sy1, sx0:sx1]
    if s == size:
        return patch
    interp = cv2.INTER_AREA if s > size else cv2.INTER_LINEAR
    return cv2.resize(patch, (size, size), interpolation=interp)


def crops_to_tensor(crops, device=None, dtype=torch.float32) -> torch.Tensor:
    """``(B, S, S, 3)`` uint8 (numpy or torch) -> ``(B, 3, S, S)`` float in ``[0, 1]``."""
    t = torch.as_tensor(crops)
    if t.dtype != torch.uint8 or t.ndim != 4 or t.shape[-1] != 3:
        raise ValueError(f"crops must be (B, S, S, 3) uint8, got {tuple(t.shape)} {t.dtype}")
    return t.to(device=device).permute(0, 3, 1, 2).to(dtype) / 255.0


@dataclass(frozen=True)
class AugmentConfig:
    """Augmentation of the crops (ProHMR / the authors' ranges by default).

    Shift: normal with std ``shift / 3`` of the crop side per axis; scale: ``1 + N(0, (scale / 3)^2)``; rotation:
    ``N(0, (rotation / 3)^2)`` degrees with probability ``rotation_prob``; colour: per-channel gain uniform in
    ``[1 - colour, 1 + colour]``. Normal draws are clipped to 3 std. ``enabled=False`` turns it all off.
    """

    enabled: bool = True
    shift: float = 0.1
    scale: float = 0.3
    rotation: float = 30.0
    rotation_prob: float = 0.5
    colour: float = 0.2

    def to_dict(self) -> dict:
        return asdict(self)


def augment_crops(
    images: torch.Tensor, generator: torch.Generator | None = None, config: AugmentConfig = AugmentConfig()
) -> torch.Tensor:
    """Random shift / scale / rotation / colour gain, one draw per image, in one batched ``grid_sample``.

    Args:
        images: ``(B, 3, S, S)`` float in ``[0, 1]`` (see :func:`crops_to_tensor`).
        generator: a CPU ``torch.Generator`` (the draws are made on the CPU, so they do not depend on the device).
    Returns:
        ``(B, 3, S, S)`` float in ``[0, 1]``; black where the transformed crop leaves the stored one.
    """
    if images.ndim != 4 or images.shape[1] != 3:
        raise ValueError(f"images must be (B, 3, S, S), got {tuple(images.shape)}")
    if not config.enabled:
        return images
    b = images.shape[0]

    def normal(std):
        return torch.randn(b, generator=generator, dtype=torch.float64).clamp(-3, 3) * std

    tx, ty = normal(config.shift / 3), normal(config.shift / 3)
    sc = (1.0 + normal(config.scale / 3)).clamp_min(0.1)
    rot = torch.deg2rad(normal(config.rotation / 3))
    rot = torch.where(
        torch.rand(b, generator=generator, dtype=torch.float64) < config.rotation_prob, rot, torch.zeros_like(rot)
    )
    gain = 1.0 + (2 * torch.rand(b, 3, generator=generator, dtype=torch.float64) - 1) * config.colour
    cos, sin = torch.cos(rot) * sc, torch.sin(rot) * sc
    # output normalised coords p -> input coords A p + t (affine_grid's theta); the shift is a fraction of the side.
    theta = torch.stack([torch.stack([cos, -sin, 2 * tx], -1), torch.stack([sin, cos, 2 * ty], -1)], -2)
    theta = theta.to(device=images.device, dtype=images.dtype)
    grid = F.affine_grid(theta, list(images.shape), align_corners=False)
    out = F.grid_sample(images, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    out = out * gain.to(device=images.device, dtype=images.dtype)[:, :, None, None]
    return out.clamp(0.0, 1.0)
