"""The conditional flow prior ``p(X_2.5D | I)`` (paper sec. "Prior Learning with Normalizing Flow").

A 2.5D item ``(n + 1, 3)`` (22 SMPL joints + the category's object keypoints as unit rays, then the camera centre
``t_cam``; see :func:`hoi.geometry.pixels_to_25d` / :func:`hoi.geometry.points_to_25d`) is flattened to
``D = 3 (n + 1)`` numbers (81 for the barbell, 111 for the cello and violin). The flow maps it to ``z`` of a
learned Gaussian through ``depth`` Glow steps (actnorm, LU-parameterised invertible linear, coupling); the
coupling networks see a feature of the condition from one of the encoders in :mod:`hoi.flow.encoders`.

``log_prob`` is the full log-density in nats of the ``D``-dimensional vector (not divided by ``D``; the training
loop reports NLL per dimension). The 2.5D directions lie on unit spheres, so the density is only proper thanks to
the small input noise added in training (``TrainConfig.noise``); the numbers are comparable between models trained
with the same noise only.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import nn

from hoi.body import NUM_JOINTS
from hoi.config import dataclass_from_dict
from hoi.flow.encoders import ENCODERS, ArchetypeEncoder, ImageEncoder, KeypointEncoder, ResNetEncoder
from hoi.flow.layers import ConditionalFlow
from hoi.io import atomic_path

#: human keypoints in a 2.5D item (the 22 SMPL body joints, docs/conventions.md).
CONDITIONS = ("image", "keypoints", "archetype", "none")
COUPLINGS = ("affine", "additive")
FORMAT, FORMAT_VERSION = "hoi.flow", 1


def item_dim(n_object_keypoints: int) -> int:
    """``D = 3 (22 + n_object_keypoints + 1)``: 81 for the barbell (4 keypoints), 111 for the cello / violin (14)."""
    if int(n_object_keypoints) != n_object_keypoints or n_object_keypoints < 0:
        raise ValueError(f"n_object_keypoints must be a non-negative integer, got {n_object_keypoints}")
    return 3 * (NUM_JOINTS + int(n_object_keypoints) + 1)


@dataclass(frozen=True)
class FlowConfig:
    """Architecture of a :class:`HOIFlow`. The defaults are the config schema's (``flow.defaults``): the authors'
    depth 4, half their width (256 against 512) and condition (128 against 256), chosen on held-out train videos
    (docs/measurements.md, "The flow as a density"); the authors' encoder is a fine-tuned ResNet-50 on 256 px crops
    (``encoder="resnet50"``, a GPU budget), ours by default a small CNN on 32 px crops.

    Attributes:
        dim: ``D = 3 (n + 1)``, the flattened 2.5D size (any ``D >= 2`` works; items need ``D % 3 == 0``).
        condition: ``"image"`` (CNN on the crop), ``"keypoints"`` (MLP on a 2.5D item), ``"archetype"`` (an
            embedding of the true archetype and mirroring: a synthetic-world oracle) or ``"none"``.
        n_archetypes: the category's number of archetypes (``condition="archetype"``: ``2 n_archetypes`` classes).
        coupling: ``"affine"`` (paper; log-scale bounded by ``scale_bound`` via tanh) or ``"additive"`` (authors'
            code).
        conditional_actnorm: add a condition-dependent scale/shift to each actnorm (authors' code). ``None``: on
            whenever there is a condition (it learns the conditioning several times faster than the couplings
            alone, for both coupling types, on the toy tests we ran); ``False``: the paper's plain Glow actnorm.
        depth, width, hidden_layers: flow steps; hidden width and number of hidden layers of each coupling MLP.
        cond_dim: size of the condition feature; image_size, cnn_width: crop side and first CNN width;
        cnn_norm: the CNN's normalisation, ``"group"`` (default: an item's feature is independent of its batch,
            train and eval agree), ``"batch"`` or ``"none"``;
        cond_dropout: dropout probability on the image encoder's pooled features (training only; a regulariser
            against memorising the few hundred train crops of a category);
        keypoint_width: hidden width of the keypoint encoder.
        encoder: the image encoder, ``"cnn"`` (the small CNN, ``cnn_width``, ``cnn_norm``) or ``"resnet18"``,
            ``"resnet34"``, ``"resnet50"`` (torchvision's layout; the authors use a fine-tuned ImageNet ResNet-50;
            a pretrained start is a weights file given to :func:`hoi.flow.train.train_flow`).
    """

    dim: int
    condition: str = "image"
    coupling: str = "affine"
    depth: int = 4
    width: int = 256
    hidden_layers: int = 2
    scale_bound: float = 2.0
    conditional_actnorm: bool | None = None
    cond_dim: int = 128
    image_size: int = 32
    cnn_width: int = 8
    cnn_norm: str = "group"
    cond_dropout: float = 0.3
    keypoint_width: int = 256
    n_archetypes: int = 0
    encoder: str = "cnn"

    def __post_init__(self):
        if int(self.dim) != self.dim or self.dim < 2:
            raise ValueError(f"dim must be an integer >= 2, got {self.dim}")
        if self.condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {CONDITIONS}, got {self.condition!r}")
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {self.coupling!r}")
        for name in ("depth", "width", "hidden_layers", "cond_dim", "cnn_width", "keypoint_width"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if not 0.0 <= self.cond_dropout < 1.0:
            raise ValueError(f"cond_dropout must be in [0, 1), got {self.cond_dropout}")
        if not self.scale_bound > 0:
            raise ValueError(f"scale_bound must be > 0, got {self.scale_bound}")
        if self.condition == "archetype" and (int(self.n_archetypes) != self.n_archetypes or self.n_archetypes < 1):
            raise ValueError(f"condition 'archetype' needs n_archetypes >= 1, got {self.n_archetypes}")
        if self.encoder not in ENCODERS:
            raise ValueError(f"encoder must be one of {ENCODERS}, got {self.encoder!r}")
        if self.cnn_norm not in ("batch", "group", "none"):
            raise ValueError(f"cnn_norm must be 'batch', 'group' or 'none', got {self.cnn_norm!r}")

    @property
    def actnorm_conditional(self) -> bool:
        if self.condition == "none":
            return False
        return True if self.conditional_actnorm is None else bool(self.conditional_actnorm)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FlowConfig:
        """Build from a config dict; unknown keys raise ValueError."""
        return dataclass_from_dict(cls, d, "flow config")


class HOIFlow(nn.Module):
    """Condition encoder + conditional flow over flattened 2.5D items.

    Inputs ``x`` are 2.5D items ``(B, n + 1, 3)`` or flat ``(B, D)``; with several items per condition (e.g. the
    ``m`` virtual cameras of one image) ``(B, m, n + 1, 3)`` or ``(B, m, D)``. The condition ``cond`` is, per
    ``config.condition``:

    - ``image``: crops ``(B, S, S, 3)`` uint8, or ``(B, 3, S, S)`` float in ``[0, 1]``;
    - ``keypoints``: 2.5D items ``(B, n + 1, 3)`` or ``(B, D)``;
    - ``archetype``: ``(B,)`` int64 labels ``2 a + mirrored`` (:func:`hoi.tables.truth.archetype_labels`);
    - ``none``: ``None`` (then ``x`` may have any batch shape).

    Precomputed ``features (B, cond_dim)`` (from :meth:`encode`) may replace ``cond``, e.g. to reuse one image
    feature over many optimisation steps.
    """

    def __init__(self, config: FlowConfig, seed: int = 0):
        super().__init__()
        self.config = config
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            gen = torch.Generator().manual_seed(seed)
            c = config
            if c.condition == "image" and c.encoder != "cnn":
                self.encoder: nn.Module | None = ResNetEncoder(c.encoder, c.image_size, c.cond_dim, c.cond_dropout)
            elif c.condition == "image":
                self.encoder = ImageEncoder(c.image_size, c.cond_dim, c.cnn_width, c.cnn_norm, c.cond_dropout)
            elif c.condition == "keypoints":
                self.encoder = KeypointEncoder(c.dim, c.cond_dim, c.keypoint_width)
            elif c.condition == "archetype":
                self.encoder = ArchetypeEncoder(2 * c.n_archetypes, c.cond_dim)
            else:
                self.encoder = None
            cond_dim = 0 if self.encoder is None else c.cond_dim
            self.flow = ConditionalFlow(
                c.dim,
                cond_dim,
                c.depth,
                c.width,
                c.hidden_layers,
                c.coupling,
                c.scale_bound,
                c.actnorm_conditional,
                gen,
            )

    # ------------------------------------------------------------------ helpers
    @property
    def dim(self) -> int:
        return self.config.dim

    def _ref(self) -> torch.Tensor:
        return self.flow.base.mean

    def _flat(self, x, name: str = "x") -> tuple[torch.Tensor, tuple[int, ...]]:
        ref = self._ref()
        x = torch.as_tensor(x, device=ref.device)
        x = x.to(ref.dtype)
        d = self.dim
        if x.ndim >= 1 and x.shape[-1] == d:
            batch = tuple(x.shape[:-1])
        elif x.ndim >= 2 and x.shape[-1] == 3 and 3 * x.shape[-2] == d:
            batch = tuple(x.shape[:-2])
        else:
            raise ValueError(f"{name} must be (..., {d}) or (..., {d // 3}, 3), got {tuple(x.shape)}")
        return x.reshape(-1, d), batch

    @staticmethod
    def to_items(x: torch.Tensor) -> torch.Tensor:
        """``(..., D)`` -> ``(..., D / 3, 3)`` 2.5D items (rays then ``t_cam``)."""
        return x.reshape(*x.shape[:-1], x.shape[-1] // 3, 3)

    def encode(self, cond) -> torch.Tensor | None:
        """Condition -> features ``(B, cond_dim)``; ``None`` for ``condition="none"``."""
        if self.encoder is None:
            if cond is not None:
                raise ValueError("this flow is unconditional (condition='none'): pass cond=None")
            return None
        if cond is None:
            raise ValueError(f"this flow is conditioned on {self.config.condition!r}: cond is required")
        ref = self._ref()
        cond = torch.as_tensor(cond, device=ref.device)
        if self.config.condition == "archetype":
            cond = cond.to(torch.int64)
        elif cond.dtype != torch.uint8:
            cond = cond.to(ref.dtype)
        return self.encoder(cond)

    def _rows(self, batch: tuple[int, ...], cond, features) -> torch.Tensor | None:
        """Condition features, one row per flattened item."""
        if features is None:
            features = self.encode(cond)
        elif self.encoder is None:
            raise ValueError("this flow is unconditional (condition='none'): pass features=None")
        if features is None:
            return None
        features = torch.as_tensor(features, device=self._ref().device).to(self._ref().dtype)
        if features.ndim != 2 or features.shape[1] != self.config.cond_dim:
            raise ValueError(f"features must be (B, {self.config.cond_dim}), got {tuple(features.shape)}")
        b = features.shape[0]
        if len(batch) == 0:
            batch = (1,)
        if len(batch) not in (1, 2) or batch[0] != b:
            raise ValueError(f"x must be (B, ...) or (B, m, ...) with B = {b} conditions, got batch shape {batch}")
        if len(batch) == 2:
            features = features[:, None].expand(b, batch[1], -1).reshape(-1, features.shape[1])
        return features

    # ------------------------------------------------------------------ API
    def forward(self, x, cond=None, *, features=None) -> tuple[torch.Tensor, torch.Tensor]:
        """``x -> (z, logdet)``: ``z`` of shape ``batch + (D,)``, ``logdet = log|det dz/dx|`` of shape ``batch``."""
        xf, batch = self._flat(x)
        z, logdet = self.flow(xf, self._rows(batch, cond, features))
        return z.reshape(*batch, self.dim), logdet.reshape(batch)

    def inverse(self, z, cond=None, *, features=None) -> tuple[torch.Tensor, torch.Tensor]:
        """``z -> (x, logdet)``, as the layers' inverses: ``x`` of shape ``batch + (D,)`` (flat; see
        :meth:`to_items`), ``logdet = log|det dx/dz|`` of shape ``batch``; same batch rules as :meth:`forward`."""
        zf, batch = self._flat(z, "z")
        x, logdet = self.flow.inverse(zf, self._rows(batch, cond, features))
        return x.reshape(*batch, self.dim), logdet.reshape(batch)

    def log_prob(self, x, cond=None, *, features=None) -> torch.Tensor:
        """``log p(x | cond)`` in nats, shape ``batch`` (``(B,)`` or ``(B, m)``)."""
        xf, batch = self._flat(x)
        return self.flow.log_prob(xf, self._rows(batch, cond, features)).reshape(batch)

    def sample(
        self,
        n: int,
        cond=None,
        *,
        features=None,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
        return_log_prob: bool = False,
    ):
        """Draw ``n`` items per condition.

        Returns:
            ``x (B, n, D)`` (``B = 1`` for ``condition="none"``); with ``return_log_prob`` also ``log p(x | cond)``
            ``(B, n)``, computed on the inverse path (``temperature`` scales the base std; the returned density is
            the untempered model's).
        """
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n}")
        feats = self.encode(cond) if features is None else features
        b = 1 if feats is None else torch.as_tensor(feats).shape[0]
        h = self._rows((b, int(n)), None, feats) if feats is not None else None
        z = self.flow.base.sample(b * int(n), generator=generator, temperature=temperature)
        x, ld = self.flow.inverse(z, h)
        x = x.reshape(b, int(n), self.dim)
        if not return_log_prob:
            return x
        # inverse returns log|det dx/dz|, so log p(x) = log q(z) - log|det dx/dz|.
        return x, (self.flow.base.log_prob(z) - ld).reshape(b, int(n))


def save_flow(model: HOIFlow, path: str | os.PathLike, metadata: dict[str, Any] | None = None) -> None:
    """Write ``{"format", "version", "config", "state_dict", "metadata"}`` with ``torch.save``, atomically.

    The ``state_dict`` carries the actnorm data-dependent initialisation (``initialized`` buffers) and LU
    permutations; ``metadata`` must hold plain Python values (it is read back with ``weights_only=True``).
    """
    sd = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    payload = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "config": model.config.to_dict(),
        "state_dict": sd,
        "metadata": dict(metadata or {}),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def load_flow(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> HOIFlow:
    """Read a :func:`save_flow` file (``torch.load(weights_only=True)``) into a :class:`HOIFlow` in eval mode."""
    payload = torch.load(path, map_location=map_location, weights_only=True)
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path} is not a hoi flow file")
    if payload.get("version") != FORMAT_VERSION:
        raise ValueError(f"{path}: flow file version {payload.get('version')}, expected {FORMAT_VERSION}")
    model = HOIFlow(FlowConfig.from_dict(payload["config"]))
    model.load_state_dict(payload["state_dict"])
    return model.to(map_location).eval()


def flow_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The ``metadata`` dict of a :func:`save_flow` file."""
    return dict(torch.load(path, map_location="cpu", weights_only=True).get("metadata", {}))
