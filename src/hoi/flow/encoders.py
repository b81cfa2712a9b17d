"""Condition encoders: what the flow is conditioned on.

- ``image``: a CNN on the square crop around the person and the object (:func:`hoi.flow.crop.square_crop`),
  trained end to end with the flow: the small :class:`ImageEncoder` (default), or :class:`ResNetEncoder`, the
  torchvision ResNet family (18, 34, 50) written out here with torchvision's parameter names, so that a user's
  torchvision state dict (e.g. ImageNet weights, the authors' start for their ResNet-50) loads as the pretrained
  start (:meth:`ResNetEncoder.load_backbone`). torchvision itself is not a dependency: its PyPI wheels are built
  against CUDA torch and do not load with this project's CPU torch. Nothing downloads weights.
- ``keypoints``: an MLP over a 2.5D item (the anchor's own), for ablations or when no image is at hand.
- ``archetype``: a learned embedding of the frame's true interaction archetype and whether the item is mirrored
  (synthetic world only: an oracle condition for the prior diagnosis, which tells how much of the prior's error
  is the image encoder's failure to recognise the interaction).
- ``none``: no condition (an unconditional prior), for ablations.
"""

from __future__ import annotations

import math
import os

import torch
from torch import nn

from hoi.flow.crop import crops_to_tensor
from hoi.flow.layers import ActNorm

NORMS = ("batch", "group", "none")
#: image encoders: the small CNN, or a ResNet of torchvision's layout (blocks per stage, bottleneck or basic).
ENCODERS = ("cnn", "resnet18", "resnet34", "resnet50")
_RESNET = {"resnet18": ((2, 2, 2, 2), False), "resnet34": ((3, 4, 6, 3), False), "resnet50": ((3, 4, 6, 3), True)}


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
    list (:func:`hoi.tables.truth.archetype_labels`); an oracle condition of the synthetic world.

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


class _BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, c_in: int, c: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, c, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = _downsample(c_in, c, stride)

    def forward(self, x):
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return self.relu(y + (x if self.downsample is None else self.downsample(x)))


class _Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, c_in: int, c: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, c, 3, stride, 1, bias=False)  # stride on the 3x3, as torchvision's v1.5
        self.bn2 = nn.BatchNorm2d(c)
        self.conv3 = nn.Conv2d(c, 4 * c, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(4 * c)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = _downsample(c_in, 4 * c, stride)

    def forward(self, x):
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        return self.relu(y + (x if self.downsample is None else self.downsample(x)))


def _downsample(c_in: int, c_out: int, stride: int) -> nn.Module | None:
    if stride == 1 and c_in == c_out:
        return None
    return nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out))


class _ResNetBackbone(nn.Module):
    """torchvision's ResNet up to the global pooling, with its parameter names (``conv1``, ``bn1``, ``layer1``..
    ``layer4``), so its state dicts load."""

    def __init__(self, blocks: tuple[int, ...], bottleneck: bool):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        block = _Bottleneck if bottleneck else _BasicBlock
        c_in = 64
        for i, n in enumerate(blocks):
            c = 64 * 2**i
            layers = []
            for j in range(n):
                layers.append(block(c_in, c, 2 if (j == 0 and i > 0) else 1))
                c_in = c * block.expansion
            setattr(self, f"layer{i + 1}", nn.Sequential(*layers))
        self.out_channels = c_in

    def forward(self, x):
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        for i in range(1, 5):
            x = getattr(self, f"layer{i}")(x)
        return x.mean((2, 3))


#: ImageNet normalisation (torchvision's weights expect it; the authors' code uses it).
IMAGENET_MEAN, IMAGENET_STD = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)


class ResNetEncoder(nn.Module):
    """A ResNet (torchvision's layout) on the crop, global pooling, dropout and a linear layer to ``cond_dim``
    (the authors' code: a fine-tuned ImageNet ResNet-50 on 256 px crops, ``cond_dim`` 256).

    Shapes: ``(B, 3, S, S)`` float in ``[0, 1]`` or ``(B, S, S, 3)`` uint8 -> ``(B, cond_dim)``.
    """

    def __init__(self, kind: str, size: int, cond_dim: int, dropout: float = 0.0):
        super().__init__()
        if kind not in _RESNET:
            raise ValueError(f"ResNetEncoder: kind must be one of {sorted(_RESNET)}, got {kind!r}")
        if size < 32:
            raise ValueError(f"a ResNet encoder needs image_size >= 32, got {size}")
        self.size, self.kind = size, kind
        self.backbone = _ResNetBackbone(*_RESNET[kind])
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.head = nn.Linear(self.backbone.out_channels, cond_dim)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def load_backbone(self, path: str | os.PathLike) -> None:
        """Load a torchvision ResNet state dict (``torch.load(weights_only=True)``; a plain state dict, or one
        under ``"state_dict"``; the classifier ``fc.*`` is ignored) into the backbone. ValueError naming the file
        when its keys or shapes do not match this ResNet."""
        try:
            sd = torch.load(path, map_location="cpu", weights_only=True)
        except (RuntimeError, OSError, EOFError, ValueError) as e:
            raise ValueError(f"{path}: cannot read the encoder weights ({e})") from None
        if isinstance(sd, dict) and isinstance(sd.get("state_dict"), dict):
            sd = sd["state_dict"]
        if not isinstance(sd, dict) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
            raise ValueError(f"{path}: not a state dict of tensors")
        sd = {k.removeprefix("module."): v for k, v in sd.items() if not k.removeprefix("module.").startswith("fc.")}
        own = self.backbone.state_dict()
        missing, unexpected = sorted(set(own) - set(sd)), sorted(set(sd) - set(own))
        bad = [k for k in set(own) & set(sd) if own[k].shape != sd[k].shape]
        if missing or unexpected or bad:
            raise ValueError(
                f"{path}: not a torchvision {self.kind} state dict (missing {missing[:3]}, unexpected "
                f"{unexpected[:3]}, wrong shapes {sorted(bad)[:3]})"
            )
        self.backbone.load_state_dict({k: v.to(own[k].dtype) for k, v in sd.items()})

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        w = self.head.weight
        if images.dtype == torch.uint8:
            images = crops_to_tensor(images, device=w.device, dtype=w.dtype)
        if images.ndim != 4 or images.shape[1] != 3 or images.shape[2] != self.size or images.shape[3] != self.size:
            raise ValueError(
                f"images must be (B, 3, {self.size}, {self.size}) float or (B, {self.size}, {self.size}, 3)"
                f" uint8, got {tuple(images.shape)} {images.dtype}"
            )
        x = (images.to(w.dtype) - self.mean.to(w.dtype)) / self.std.to(w.dtype)
        return self.head(self.drop(self.backbone(x)))
