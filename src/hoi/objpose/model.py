"""The object pose model's network: a small U-Net in CDPN's role (dense 2D-3D correspondences, then PnP).

Input ``(B, NUM_CHANNELS, S, S)``: the frame's channels in the object's crop window (:mod:`hoi.objpose.crop`).
Output ``(B, 4, S / out_stride, S / out_stride)``: per output pixel the normalised template coordinates the object
shows there (channels 0-2, :class:`hoi.objpose.targets.CoordinateFrame`, no activation, as the authors' head) and
the logit of "the object is seen here" (channel 3).

Where it departs from the authors' (huochf/WildHOI ``dataset_pipeline/08``): they put a CDPN head on a DINOv2
ViT-L backbone (224 px in, 64 x 64 out) pretrained on LVD-142M. No pretrained weights are reachable on a fresh
machine, and the model must train on a CPU from a few hundred frames, so here it is a four-level U-Net
(GroupNorm or BatchNorm, SiLU; ``width`` channels at full resolution, about 0.3 M parameters at width 16) whose
output is at the input resolution (``out_stride`` 1) or, as the authors' head, coarser than the input (``out_stride``
2: the full-resolution decoder level, the costliest, left out; what :mod:`hoi.objpose.train` uses by default, as it
trained better in the same CPU time). Where a user has weights for it, :meth:`ObjectPoseNet.load_encoder` loads the
encoder's.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import torch
from torch import nn

from hoi.objpose.crop import NUM_CHANNELS

#: output channels: xyz, mask logit
NUM_OUTPUTS = 4


NORMS = ("group", "batch")


def _norm(kind: str, c: int) -> nn.Module:
    if kind == "batch":
        return nn.BatchNorm2d(c)
    return nn.GroupNorm(8 if c % 8 == 0 else 1, c)


def _block(c_in: int, c_out: int, norm: str = "group") -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=1),
        _norm(norm, c_out),
        nn.SiLU(),
        nn.Conv2d(c_out, c_out, 3, padding=1),
        _norm(norm, c_out),
        nn.SiLU(),
    )


class ObjectPoseNet(nn.Module):
    """U-Net: ``(B, NUM_CHANNELS, S, S) -> (B, NUM_OUTPUTS, S / out_stride, S / out_stride)``, ``S`` a multiple of 8.

    Args:
        width: channels at full resolution (then ``2w, 4w, 4w`` at 1/2, 1/4, 1/8).
        out_stride: 1 (output at the input's resolution) or 2 (the decoder stops at 1/2, as CDPN's 64 x 64 out of
            a larger input: the full-resolution decoder level, the costliest, is left out).
        norm: ``"group"`` (GroupNorm, 8 groups) or ``"batch"`` (BatchNorm).
    """

    def __init__(self, width: int = 32, in_channels: int = NUM_CHANNELS, out_stride: int = 1, norm: str = "group"):
        super().__init__()
        if width < 1:
            raise ValueError(f"width must be >= 1, got {width}")
        if out_stride not in (1, 2):
            raise ValueError(f"out_stride must be 1 or 2, got {out_stride}")
        if norm not in NORMS:
            raise ValueError(f"norm must be one of {NORMS}, got {norm!r}")
        w = int(width)
        self.width, self.in_channels, self.out_stride, self.norm = w, int(in_channels), int(out_stride), norm
        self.encoder = nn.ModuleList([_block(in_channels, w, norm), _block(w, 2 * w, norm), _block(2 * w, 4 * w, norm)])
        self.bottleneck = _block(4 * w, 4 * w, norm)
        self.up = nn.ModuleList([nn.ConvTranspose2d(4 * w, 4 * w, 2, 2), nn.ConvTranspose2d(4 * w, 2 * w, 2, 2)])
        self.decoder = nn.ModuleList([_block(8 * w, 4 * w, norm), _block(4 * w, 2 * w, norm)])
        if out_stride == 1:
            self.up.append(nn.ConvTranspose2d(2 * w, w, 2, 2))
            self.decoder.append(_block(2 * w, w, norm))
        self.head = nn.Conv2d(w if out_stride == 1 else 2 * w, NUM_OUTPUTS, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != self.in_channels or x.shape[2] % 8 or x.shape[3] % 8:
            raise ValueError(f"expected (B, {self.in_channels}, S, S) with S a multiple of 8, got {tuple(x.shape)}")
        skips = []
        for enc in self.encoder:
            x = enc(x)
            skips.append(x)
            x = nn.functional.max_pool2d(x, 2)
        x = self.bottleneck(x)
        for up, dec, skip in zip(self.up, self.decoder, skips[::-1]):
            x = dec(torch.cat([up(x), skip], 1))
        return self.head(x)

    def load_encoder(self, path: str | Path) -> None:
        """Load the encoder's weights from a ``torch.save`` state dict (keys ``encoder.*`` and ``bottleneck.*``, as
        :meth:`state_dict` names them; ``weights_only=True``).

        Raises:
            ValueError: the file names no encoder weight, or a shape does not match (the message names the file).
        """
        state = torch.load(path, map_location="cpu", weights_only=True)
        if isinstance(state, dict) and "model" in state and isinstance(state["model"], dict):
            state = state["model"]
        keys = {k: v for k, v in state.items() if k.startswith(("encoder.", "bottleneck."))}
        if not keys:
            raise ValueError(f"{path}: no encoder weights (keys 'encoder.*', 'bottleneck.*')")
        own = self.state_dict()
        for k, v in keys.items():
            if k not in own or own[k].shape != v.shape:
                raise ValueError(f"{path}: encoder weight {k} {tuple(v.shape)} does not fit this model")
        self.load_state_dict(keys, strict=False)


def save_model(model: ObjectPoseNet, path: str | Path, meta: dict) -> None:
    """``torch.save`` of the weights, the architecture and ``meta`` (plain values: the category, the coordinate
    frame, the training figures) in one file that :func:`load_model` reads with ``weights_only=True``."""
    torch.save(
        {
            "model": model.state_dict(),
            "width": model.width,
            "out_stride": model.out_stride,
            "norm": model.norm,
            "meta": meta,
        },
        path,
    )


def load_model(path: str | Path) -> tuple[ObjectPoseNet, dict]:
    """The model and the ``meta`` that :func:`save_model` wrote.

    Raises:
        ValueError: not a pose model file (the message names the file).
    """
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        model = ObjectPoseNet(
            int(blob["width"]), out_stride=int(blob.get("out_stride", 1)), norm=str(blob.get("norm", "group"))
        )
        model.load_state_dict(blob["model"])
    except (KeyError, TypeError, RuntimeError, EOFError, OSError, pickle.UnpicklingError) as e:
        raise ValueError(f"{path}: not an object pose model ({type(e).__name__}: {e})") from None
    model.eval()
    return model, dict(blob.get("meta", {}))
