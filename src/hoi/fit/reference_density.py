"""The perfect density: a reference for the learned prior that reads the test frames' truth (a diagnostic).

:class:`TrueLayoutDensity` is what a flow trained with input noise ``sigma`` on the true layout of each test frame
would be if it were learned perfectly: for a 2.5D item ``x = (d_1 .. d_n, t_cam)`` of frame ``b``,

    log p(x | b) = sum_k log N(d_k; normalize(X_bk - t_cam), sigma^2 I_3),

flat in ``t_cam``, with ``X_b (n, 3)`` the frame's true joints and object keypoints in the body frame. It goes
through the fit's own ``L_prior`` path (:func:`hoi.fit.losses.prior_loss`, virtual cameras drawn by
:func:`hoi.fit.optimize.draw_virtual_cameras`, then optimised), so a fit with it measures the best any density at
this noise could do through that path. It reads test truth: it is a labelled diagnostic, never a method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from hoi.geometry import points_to_25d

__all__ = ["TrueLayoutDensity", "ring_cameras"]


@dataclass(frozen=True)
class _DensityConfig:
    """What the fit asks of a prior's config: it has no condition (the frame's truth is built in)."""

    condition: str = "none"
    image_size: int = 32


def ring_cameras(m: int, distance: float, elevation_deg: float = 15.0) -> np.ndarray:
    """``m`` camera centres ``(m, 3)`` on a ring around the body's vertical axis (``y`` up), evenly spaced in
    azimuth from the body's front (``+z``), at ``distance`` metres and ``elevation_deg`` above the pelvis."""
    if int(m) != m or m < 1:
        raise ValueError(f"ring_cameras: m must be a positive integer, got {m}")
    if not distance > 0:
        raise ValueError(f"ring_cameras: distance must be > 0, got {distance}")
    az = 2 * np.pi * np.arange(m) / m
    el = np.radians(elevation_deg)
    return distance * np.stack([np.sin(az) * np.cos(el), np.full(m, np.sin(el)), np.cos(az) * np.cos(el)], 1)


class TrueLayoutDensity(nn.Module):
    """A Gaussian around each frame's true 2.5D rays, at noise ``sigma`` (see the module docstring).

    Args:
        layouts: ``(B, n, 3)`` the true layouts of the ``B`` frames being fitted (body frame), in the fit's order.
        sigma: the std of each ray coordinate (the flow's training input noise, e.g. 0.04).
        camera_distance: metres, the radius of the ring the virtual cameras start on (:func:`ring_cameras`).

    ``log_prob(x)`` takes ``x (B * m, D)`` (the fit's flat rows, frame-major, ``m`` views per frame) or
    ``(B, m, D)`` and returns ``(B * m,)`` or ``(B, m)`` nats; ``sample(m)`` returns ``(1, m, D)`` items whose
    ``t_cam`` rows are the ring's cameras (the rays are zero: only the cameras are used by the fit).
    """

    def __init__(self, layouts, sigma: float, camera_distance: float):
        super().__init__()
        L = torch.as_tensor(np.asarray(layouts), dtype=torch.float64)
        if L.ndim != 3 or L.shape[-1] != 3 or L.shape[1] < 1:
            raise ValueError(f"TrueLayoutDensity: layouts must be (B, n, 3), got {tuple(L.shape)}")
        if not torch.isfinite(L).all():
            raise ValueError("TrueLayoutDensity: layouts hold NaN or infinite values")
        if not sigma > 0:
            raise ValueError(f"TrueLayoutDensity: sigma must be > 0, got {sigma}")
        self.config = _DensityConfig()
        self.register_buffer("layouts", L)
        self.sigma = float(sigma)
        self.camera_distance = float(camera_distance)
        ring_cameras(1, self.camera_distance)  # validates the distance

    @property
    def dim(self) -> int:
        return 3 * (self.layouts.shape[1] + 1)

    def log_prob(self, x, cond=None, *, features=None) -> torch.Tensor:
        if cond is not None or features is not None:
            raise ValueError("TrueLayoutDensity is unconditional: the frame's truth is built in")
        x = torch.as_tensor(x)
        B, n = self.layouts.shape[:2]
        D = self.dim
        if x.shape[-1] != D or x.numel() % (B * D):
            raise ValueError(
                f"TrueLayoutDensity: x must be (B * m, {D}) or (B, m, {D}) with B = {B}, got {tuple(x.shape)}"
            )
        shape = x.shape[:-1]
        items = x.reshape(B, -1, n + 1, 3).to(self.layouts.dtype)
        m = items.shape[1]
        ref = points_to_25d(self.layouts[:, None].expand(B, m, n, 3), items[:, :, -1])
        r2 = ((items[:, :, :-1] - ref[:, :, :-1]) ** 2).sum((-1, -2))
        lp = -0.5 * r2 / self.sigma**2 - 3 * n * (math.log(self.sigma) + 0.5 * math.log(2 * math.pi))
        return lp.reshape(shape).to(x.dtype)

    def sample(self, n: int, cond=None, *, features=None, generator=None, **_) -> torch.Tensor:
        if features is not None or cond is not None:
            raise ValueError("TrueLayoutDensity is unconditional: the frame's truth is built in")
        x = torch.zeros(1, int(n), self.dim, dtype=self.layouts.dtype)
        x[0, :, -3:] = torch.as_tensor(ring_cameras(int(n), self.camera_distance), dtype=self.layouts.dtype)
        return x
