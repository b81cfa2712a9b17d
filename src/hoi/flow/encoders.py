"""Condition encoders: what the flow is conditioned on.

- ``image``: a small CNN, trained from scratch end to end with the flow, on the square crop around the person and
  the object (:func:`hoi.flow.crop.square_crop`). The paper uses a pretrained backbone (the authors' code: a
  torchvision ResNet-50); a torchvision option is **not** provided because torchvision cannot be installed
  alongside this project's torch build (and the default pipeline downloads no weights).
- ``keypoints``: an MLP over a 2.5D item (the anchor's own), for ablations or when no image is at hand.
- ``archetype``: a learned embedding of the frame's true interaction archetype and whether the item is mirrored
  (synthetic world only: an oracle condition for the prior diagnosis, which tells how much of the prior's error
  is the image encoder's failure to recognise the interaction).
- ``none``: no condition (an unconditional prior), for ablations.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from hoi.flow.crop import crops_to_tensor
from hoi.flow.layers import ActNorm

NORMS = ("batch", "group", "none")


def _norm(kind: str, c: int) -> nn.Module:
    if kind == "batch":
        return nn.BatchNorm2d(c)
    if kind == "group":
        return nn.GroupNorm(min(8, c), c)
    return nn.Identity()


#: images are fed as ``(x - IMAGE_MEAN) / IMAGE_STD`` with ``x`` in ``[0, 1]``.
IMAGE_MEAN, IMAGE_STD = 0.45, 0.25


class ImageEncoder(nn.Module):
    """Strided 3x3 convolutions (GroupNorm, ReLU), global average pooling and a linear layer.

    ``max(1, min(4, floor(log2(size)) - 2))`` stride-2 stages with ``width, 2 width, 4 width, 8 width`` channels
    (64 px: 4 stages down to 4 x 4), each followed by a stride-1 convolution. ``norm="group"`` (default) rather
    than BatchNorm, so an item's feature does not depend on the rest of the batch (and train and eval modes
    agree); ``"batch"`` and ``"none"`` are there for comparison. ``dropout`` acts on the pooled features in
    training mode.

    Shapes: ``(B, 3, S, S)`` float in ``[0, 1]`` or ``(B, S, S, 3)`` uint8 -> ``(B, cond_dim)``.
    """

    def __init__(self, size: int, cond_dim: int, width: int = 32, norm: str = "group", dropout: float = 0.0):
        super().__init__()
        if size < 8:
            raise ValueError(f"image_size must be >= 8, got {size}")
        if norm not in NORMS:
            raise ValueError(f"cnn_norm must be one of {NORMS}, got {norm!r}")
        self.size = size
        n = max(1, min(4, int(math.log2(size)) - 2))
        layers: list[nn.Module] = []
        c_in = 3
        for i in range(n):
            c = width * 2**i
            for stride in (2, 1):
                layers += [
                    nn.Conv2d(c_in, c, 3, stride=stride, padding=1, bias=norm == "none"),
                    _norm(norm, c),
                    nn.ReLU(),
                ]
                c_in = c
        self.features = nn.Sequential(*layers)
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.head = nn.Linear(c_in, cond_dim)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        if images.dtype == torch.uint8:
            images = crops_to_tensor(images, device=self.head.weight.device, dtype=self.head.weight.dtype)
        if images.ndim != 4 or images.shape[1] != 3 or images.shape[2] != self.size or images.shape[3] != self.size:
            raise ValueError(
                f"images must be (B, 3, {self.size}, {self.size}) float or (B, {self.size}, {self.size}, 3)"
                f" uint8, got {tuple(images.shape)} {images.dtype}"
            )
        x = (images.to(self.head.weight.dtype) - IMAGE_MEAN) / IMAGE_STD
        return self.head(self.drop(self.features(x).mean((2, 3))))


class KeypointEncoder(nn.Module):
    """An MLP over a flattened 2.5D item; its input is standardised by a data-initialised actnorm.

    Shapes: ``(B, D)`` or ``(B, n + 1, 3)`` -> ``(B, cond_dim)``.
    """

    def __init__(self, dim: int, cond_dim: int, width: int = 256):
        super().__init__()
        self.dim = dim
        self.norm = ActNorm(dim)
        self.net = nn.Sequential(
            nn.Linear(dim, width), nn.ReLU(), nn.Linear(width, width), nn.ReLU(), nn.Linear(width, cond_dim)
        )

    def forward(self, items: torch.Tensor) -> torch.Tensor:
        x = items.reshape(items.shape[0], -1).to(self.net[0].weight.dtype)
        if x.shape[1] != self.dim:
            raise ValueError(f"keypoint condition must flatten to (B, {self.dim}), got {tuple(items.shape)}")
        return self.net(self.norm(x)[0])


class ArchetypeEncoder(nn.Module):
    """A learned embedding of a class label: ``2 a + mirrored`` for archetype ``a`` of the category's archetype
    list (:func:`hoi.flow.supervision.archetype_labels`); an oracle condition of the synthetic world.

    Shapes: ``(B,)`` int64 labels in ``[0, n_classes)`` -> ``(B, cond_dim)``.
    """

    def __init__(self, n_classes: int, cond_dim: int):
        super().__init__()
        if int(n_classes) != n_classes or n_classes < 1:
            raise ValueError(f"n_classes must be a positive integer, got {n_classes}")
        self.n_classes = int(n_classes)
        self.embed = nn.Embedding(self.n_classes, cond_dim)

    def forward(self, labels: torch.Tensor) -> torch.Tensor:
        if labels.ndim != 1 or labels.dtype.is_floating_point or labels.dtype == torch.bool:
            raise ValueError(f"archetype labels must be (B,) integers, got {tuple(labels.shape)} {labels.dtype}")
        labels = labels.to(torch.int64)
        if labels.numel() and (labels.min() < 0 or labels.max() >= self.n_classes):
            raise ValueError(
                f"archetype labels must be in [0, {self.n_classes}), got [{int(labels.min())}, {int(labels.max())}]"
            )
        return self.embed(labels.to(self.embed.weight.device))
