"""The pose model's view of a frame: a square window around the object's box, and what a frame shows in it.

A :class:`CropWindow` is the square of side ``side`` pixels centred at ``(cx, cy)`` in the image, sampled on a
``size x size`` grid: crop pixel ``(i, j)`` (centre ``(j + 0.5, i + 0.5)`` in crop pixels) sees the image point

    u = cx + (j + 0.5 - size / 2) * side / size,      v = cy + (i + 0.5 - size / 2) * side / size

(docs/conventions.md: the centre of the top-left pixel is ``(0.5, 0.5)``), the offsets turned by the window's
``angle`` where it has one (training's rotation jitter, as the authors rotate their crops). The window is the object
box's larger side times ``scale`` (1.5, as the authors' CDPN crops, huochf/WildHOI ``dataset_pipeline/08``), so the
object and some of the hands holding it are in view. The same window renders the training targets
(:meth:`intrinsics`: the camera whose image is the crop, for an unturned window) and maps the model's pixels back to
the image (:meth:`to_image`).

The model's input channels (:func:`frame_channels`), all ``(C, size, size)`` float32 in ``[0, 1]``: the RGB frame,
the detected object mask, the detected person mask, and the body keypoints drawn as Gaussian blobs (``sigma``
1.5 crop pixels, scaled by the keypoint's confidence): what a user's frame has (image, boxes, masks, keypoints).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: input channels: RGB, object mask, person mask, keypoint blobs
NUM_CHANNELS = 6


@dataclass(frozen=True)
class CropWindow:
    """A square window of the image: centre ``(cx, cy)`` and ``side`` in image pixels, ``size`` crop pixels, its
    grid turned by ``angle`` radians about the centre (0 but for training's rotation jitter: a crop axis
    ``(cos a, sin a)`` in the image)."""

    cx: float
    cy: float
    side: float
    size: int
    angle: float = 0.0

    @property
    def step(self) -> float:
        """Image pixels per crop pixel."""
        return self.side / self.size

    def affine(self) -> np.ndarray:
        """``(2, 3)`` the map from crop pixel coordinates to image coordinates (``cv2.warpAffine`` with
        ``WARP_INVERSE_MAP`` samples the image through it; both in OpenCV's index coordinates, pixel centres at
        integers)."""
        s, h = self.step, 0.5 - self.size / 2
        c, n = s * np.cos(self.angle), s * np.sin(self.angle)
        # index coords: crop (j, i) -> image (u, v) - 0.5 = (cx, cy) + s Rot(angle) (j + 0.5 - size/2, i + ...) - 0.5
        return np.array([[c, -n, self.cx + (c - n) * h - 0.5], [n, c, self.cy + (n + c) * h - 0.5]])

    def warp(self, image: np.ndarray, nearest: bool = False) -> np.ndarray:
        """``image`` (``(H, W)`` or ``(H, W, C)``) sampled on the window's grid: ``(size, size[, C])``, zero outside
        the image; bilinear, or nearest for labels and masks."""
        flags = (cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR) | cv2.WARP_INVERSE_MAP
        return cv2.warpAffine(
            image, self.affine(), (self.size, self.size), flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )

    def to_image(self, uv: np.ndarray) -> np.ndarray:
        """``(..., 2)`` crop pixel coordinates (continuous, top-left corner at 0) to image coordinates."""
        uv = np.asarray(uv, dtype=np.float64)
        c, n = self.step * np.cos(self.angle), self.step * np.sin(self.angle)
        du, dv = uv[..., 0] - self.size / 2, uv[..., 1] - self.size / 2
        return np.stack([self.cx + c * du - n * dv, self.cy + n * du + c * dv], -1)

    def to_crop(self, uv: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_image`."""
        uv = np.asarray(uv, dtype=np.float64)
        c, n = np.cos(self.angle) / self.step, np.sin(self.angle) / self.step
        du, dv = uv[..., 0] - self.cx, uv[..., 1] - self.cy
        return np.stack([c * du + n * dv + self.size / 2, -n * du + c * dv + self.size / 2], -1)

    def intrinsics(self, K) -> np.ndarray:
        """``(4,)`` the camera whose ``size x size`` image is this window of an image taken with ``K (4,)``.

        Raises:
            ValueError: a turned window (no pinhole ``(4,)`` camera sees it).
        """
        if self.angle:
            raise ValueError("a turned crop window has no (4,) intrinsics")
        fx, fy, cx, cy = np.asarray(K, dtype=np.float64)
        s = self.step
        return np.array([fx / s, fy / s, (cx - self.cx) / s + self.size / 2, (cy - self.cy) / s + self.size / 2])

    def resized(self, size: int) -> CropWindow:
        """The same square on another grid (the model's output resolution)."""
        return CropWindow(self.cx, self.cy, self.side, int(size), self.angle)

    def jittered(self, shift: tuple[float, float], scale: float, angle: float = 0.0) -> CropWindow:
        """The window moved by ``shift`` (fractions of its side), scaled by ``scale`` and turned by ``angle``
        radians more."""
        return CropWindow(
            self.cx + shift[0] * self.side,
            self.cy + shift[1] * self.side,
            self.side * scale,
            self.size,
            self.angle + float(angle),
        )


def object_window(object_box, size: int, scale: float = 1.5) -> CropWindow:
    """The square around ``object_box (4,) = (x1, y1, x2, y2)`` with side ``scale`` times its larger side.

    Raises:
        ValueError: a box with NaN, a negative size or ``scale <= 0``.
    """
    b = np.asarray(object_box, dtype=np.float64)
    if b.shape != (4,) or not np.isfinite(b).all() or b[2] <= b[0] or b[3] <= b[1]:
        raise ValueError(f"object box must be 4 finite values x1 < x2, y1 < y2, got {b}")
    if not scale > 0:
        raise ValueError(f"crop scale must be > 0, got {scale}")
    side = max(b[2] - b[0], b[3] - b[1]) * float(scale)
    return CropWindow(float(0.5 * (b[0] + b[2])), float(0.5 * (b[1] + b[3])), float(side), int(size))


def frame_channels(
    window: CropWindow,
    image: np.ndarray,
    object_mask: np.ndarray,
    person_mask: np.ndarray,
    keypoints: np.ndarray,
    keypoint_conf: np.ndarray,
    sigma: float = 1.5,
) -> np.ndarray:
    """The model's input for one frame: ``(NUM_CHANNELS, size, size)`` float32 in ``[0, 1]``.

    Args:
        image: ``(H, W, 3)`` uint8 RGB; object_mask, person_mask: ``(H, W)`` bool (empty arrays: none detected);
        keypoints: ``(J, 2)`` pixels; keypoint_conf: ``(J,)`` in ``[0, 1]`` (non-finite keypoints are skipped).
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
    H, W = image.shape[:2]
    S = window.size
    out = np.zeros((NUM_CHANNELS, S, S), np.float32)
    out[:3] = window.warp(image).transpose(2, 0, 1).astype(np.float32) / 255.0
    for c, m in ((3, object_mask), (4, person_mask)):
        m = np.asarray(m)
        if m.size:
            if m.shape != (H, W):
                raise ValueError(f"mask must be ({H}, {W}) like the image, got {m.shape}")
            out[c] = window.warp(m.astype(np.uint8) * 255).astype(np.float32) / 255.0
    kp = window.to_crop(np.asarray(keypoints, dtype=np.float64))
    conf = np.asarray(keypoint_conf, dtype=np.float64)
    grid = np.arange(S) + 0.5
    ok = np.isfinite(kp).all(1) & np.isfinite(conf) & (conf > 0)
    if ok.any():
        du = grid[None, :] - kp[ok, 0, None]  # (J, S)
        dv = grid[None, :] - kp[ok, 1, None]
        g = np.exp(-(dv[:, :, None] ** 2 + du[:, None, :] ** 2) / (2 * sigma**2)) * conf[ok, None, None]
        out[5] = np.clip(g.max(0), 0, 1)
    return out
