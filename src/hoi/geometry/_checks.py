"""Input checks shared by the geometry functions: clear errors for wrong shapes and non-finite values."""

from __future__ import annotations

import torch


def as_tensor(x, name: str, dtype: torch.dtype | None = None) -> torch.Tensor:
    """Return ``x`` as a floating torch tensor, keeping dtype/device of tensors; numpy arrays are converted."""
    if not isinstance(x, torch.Tensor):
        x = torch.as_tensor(x)
    if not torch.is_floating_point(x):
        x = x.to(torch.get_default_dtype() if dtype is None else dtype)
    elif dtype is not None:
        x = x.to(dtype)
    return x


def check_last_dims(x: torch.Tensor, dims: tuple[int, ...], name: str) -> None:
    """Raise ValueError unless the trailing dimensions of ``x`` equal ``dims``."""
    if x.ndim < len(dims) or tuple(x.shape[-len(dims) :]) != dims:
        want = "(..., " + ", ".join(map(str, dims)) + ")"
        raise ValueError(f"{name} must have shape {want}, got {tuple(x.shape)}")


def check_finite(x: torch.Tensor, name: str) -> None:
    """Raise ValueError if ``x`` holds NaN or infinite values."""
    if not bool(torch.isfinite(x).all()):
        raise ValueError(f"{name} holds NaN or infinite values")
