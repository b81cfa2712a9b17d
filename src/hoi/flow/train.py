"""Training the conditional flow on KNN clusters of 2.5D items (paper eq. 10 and the supplementary's grouping).

Each batch holds ``batch_size`` *anchor* frames. An anchor contributes its own 2.5D item and its KNN neighbours'
items, **all conditioned on the anchor's image** (or the anchor's keypoints, or nothing); each row's NLL is weighted
by ``w(d) = (lambda d^4 + 1) exp(-lambda d^4)`` of its ray distance ``d`` to the anchor (the anchor: ``d = 0``,
``w = 1``, times ``anchor_weight``), and the loss is the weighted mean NLL per dimension
``sum(w * nll) / sum(w)`` with ``nll = -log p / D``. A little Gaussian noise (``noise``, 1e-3) is added to the
items; Adam with ``lr`` 1e-4 and gradient-norm clipping at 1.

Supervision modes. ``2d-knn`` (neighbours from the KNN grouping of 2D keypoints), ``2d-gt`` (neighbours from the
ground-truth grouping: the same interaction seen from other views) and ``3d`` (the anchor's 3D keypoints seen from
virtual cameras, via :func:`hoi.geometry.points_to_25d`) only differ in where the neighbour items come from. The
trainer is agnostic: it consumes the neighbour lists and the item arrays in :class:`FlowData`. For ``3d``, put the
virtual views in ``FlowData.pool`` and point ``neighbours`` at them with distance 0.

Reproducibility and resumption. All randomness of step ``s`` (neighbour subsampling, input noise, augmentation)
comes from a CPU generator seeded with ``(seed, s)``, and the anchor order of epoch ``e`` from ``(seed, e)``, so a
run that resumes from a checkpoint redoes exactly the same steps: on the CPU with the same thread count the result
is bit-identical to an uninterrupted run (tested); on a GPU, cuBLAS/cuDNN kernels are not bitwise deterministic
and runs agree to float rounding only. Checkpoints (model, Adam state, step, history) are written atomically
every ``checkpoint_every`` steps and at the end; a checkpoint whose fingerprint (architecture, the training
settings that change the trajectory, the data) does not match is ignored with a warning and training starts over.
Raising ``epochs`` / ``max_steps`` and rerunning continues a finished run (unless it stopped early).

Model selection. By default the returned model is the last state, trained for ``epochs`` / ``max_steps`` as the
authors train theirs (a fixed 30 epochs): on held-out train videos' fits (``hoi.fit.validation``) those flows beat
the ones selected by validation NLL. With validation data and ``select_best`` the returned model is the state with
the lowest validation NLL (``val_nll``, the held-out anchors' own items) among the logged steps; ``patience`` stops
training after that many logs without a new best. The best state travels in the checkpoints, so a resumed run
selects the same weights.
Optimiser: AdamW (decoupled weight decay ``weight_decay``; with 0 it is Adam).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import pickle
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hoi.config import dataclass_from_dict
from hoi.flow.crop import AugmentConfig, augment_crops, crops_to_tensor
from hoi.flow.model import FlowConfig, HOIFlow
from hoi.io import atomic_path
from hoi.progress import Progress
from hoi.seeding import stable_key

log = logging.getLogger(__name__)

#: lambda of the neighbour weight w(d) = (lambda d^4 + 1) exp(-lambda d^4) (authors' code), d in metres.
NEIGHBOUR_LAMBDA = 1e5
CHECKPOINT_FORMAT, CHECKPOINT_VERSION = "hoi.flow.checkpoint", 2


def neighbour_weight(d, lam: float = NEIGHBOUR_LAMBDA):
    """``w(d) = (lam d^4 + 1) exp(-lam d^4)`` elementwise (numpy or torch, any shape).

    ``w(0) = 1``, decreasing; with ``lam = 1e5`` and ``d`` in metres ``w = 0.5`` at ``d = 6.40 cm``, ``w(5 cm) =
    0.870``, ``w(10 cm) = 5.0e-4``.
    """
    if isinstance(d, torch.Tensor):
        s = lam * d.pow(4)
        return (s + 1) * torch.exp(-s)
    s = lam * np.asarray(d, dtype=np.float64) ** 4
    return (s + 1) * np.exp(-s)


# ---------------------------------------------------------------------------- data
@dataclass
class FlowData:
    """Training or validation items of one category.

    Attributes:
        x: ``(N, n + 1, 3)`` (or flat ``(N, D)``) float32 2.5D items, one per anchor frame.
        crops: ``(N, S, S, 3)`` uint8 crops (:func:`hoi.flow.crop.square_crop`); required for ``condition="image"``.
        labels: ``(N,)`` int64 archetype labels (:func:`hoi.tables.truth.archetype_labels`); required for
            ``condition="archetype"`` (a synthetic-world oracle).
        neighbours: ``(N, k)`` int64 row indices into ``pool`` (default: into ``x``), ``-1`` = no neighbour (e.g.
            dropped beyond the distance threshold). ``(N, 0)``: train on the anchors alone. Required for training.
        distances: ``(N, k)`` float32 ray distances (metres) of the neighbours to their anchor.
        pool: ``(M, n + 1, 3)`` (or ``(M, D)``) items the neighbour indices point into, e.g. the virtual views of
            the ``3d`` mode; ``None``: ``x`` itself.
    """

    x: np.ndarray
    crops: np.ndarray | None = None
    neighbours: np.ndarray | None = None
    distances: np.ndarray | None = None
    pool: np.ndarray | None = None
    labels: np.ndarray | None = None

    def __post_init__(self):
        self.x = _items(self.x, "x")
        n, d = self.x.shape
        if self.pool is not None:
            self.pool = _items(self.pool, "pool")
            if self.pool.shape[1] != d:
                raise ValueError(f"pool items have D = {self.pool.shape[1]}, x has D = {d}")
        if self.crops is not None:
            c = np.asarray(self.crops)
            if c.dtype != np.uint8 or c.ndim != 4 or c.shape[0] != n or c.shape[3] != 3 or c.shape[1] != c.shape[2]:
                raise ValueError(f"crops must be (N={n}, S, S, 3) uint8, got {c.shape} {c.dtype}")
            self.crops = c
        if self.labels is not None:
            lab = np.asarray(self.labels)
            if lab.shape != (n,) or not np.issubdtype(lab.dtype, np.integer) or (lab < 0).any():
                raise ValueError(f"labels must be (N={n},) non-negative integers, got {lab.shape} {lab.dtype}")
            self.labels = lab.astype(np.int64)
        if (self.neighbours is None) != (self.distances is None):
            raise ValueError("neighbours and distances must be given together")
        if self.neighbours is not None:
            nb = np.asarray(self.neighbours)
            dist = np.asarray(self.distances, dtype=np.float32)
            if not np.issubdtype(nb.dtype, np.integer):
                raise ValueError(f"neighbours must be integers, got {nb.dtype}")
            nb = nb.astype(np.int64)
            if nb.ndim != 2 or nb.shape[0] != n or dist.shape != nb.shape:
                raise ValueError(f"neighbours and distances must both be (N={n}, k), got {nb.shape} and {dist.shape}")
            m = self.pool_size
            if nb.size and (nb.min() < -1 or nb.max() >= m):
                raise ValueError(f"neighbour indices must be in [-1, {m}), got [{nb.min()}, {nb.max()}]")
            valid = nb >= 0
            if not np.isfinite(dist[valid]).all() or (dist[valid] < 0).any():
                raise ValueError("distances of valid neighbours must be finite and >= 0")
            self.neighbours, self.distances = nb, np.where(valid, dist, 0).astype(np.float32)

    def __len__(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    @property
    def pool_size(self) -> int:
        return len(self) if self.pool is None else self.pool.shape[0]

    def digest(self) -> str:
        """SHA-256 of the arrays (used in the checkpoint fingerprint)."""
        h = hashlib.sha256()
        arrays = (self.x, self.crops, self.neighbours, self.distances, self.pool)
        for a in arrays + ((self.labels,) if self.labels is not None else ()):  # old fingerprints stay valid
            if a is None:
                h.update(b"none")
            else:
                h.update(str(a.shape).encode())
                h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()


def _items(a, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float32)
    if a.ndim == 3 and a.shape[2] == 3:
        a = a.reshape(a.shape[0], -1)
    if a.ndim != 2 or a.shape[1] < 2:
        raise ValueError(f"{name} must be (N, n + 1, 3) or (N, D) 2.5D items, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} holds NaN or infinite values")
    return np.ascontiguousarray(a)


# ---------------------------------------------------------------------------- config
@dataclass(frozen=True)
class TrainConfig:
    """Training settings (paper: Adam, lr 1e-4, 30 epochs).

    Attributes:
        batch_size: anchors per step (each brings up to ``k`` neighbours).
        epochs: passes over the anchors (the last partial batch of an epoch is dropped); max_steps: optional cap.
        lr, grad_clip, weight_decay: AdamW (decoupled weight decay) and gradient-norm clipping.
        camera_noise: std (metres) of the noise on the camera-centre row ``t_cam`` instead (``None``: ``noise``): a
            smoothing regulariser across the few viewpoints of a small training set.
        val_noise: the noise std of the validation items (``None``: ``noise``); keep it fixed to compare runs
            trained with different noise.
        noise: std of the Gaussian noise added to every item (the 2.5D rays are unit vectors: without it the
            density is degenerate).
        lam: lambda of :func:`neighbour_weight`.
        neighbours_per_anchor: how many valid neighbours to draw at random per anchor per step (``None``: all).
        anchor_weight: weight of the anchor's own row. With ``condition="keypoints"`` the condition *is* the anchor
            item, so its own term is nearly degenerate; ``0`` there trains on the neighbours only.
        augment: crop augmentation (training only).
        log_every, checkpoint_every: in steps; val_batch_size: anchors per validation batch.
        seed: seeds the initialisation and every step's randomness.
        select_best: with validation data, return (and checkpoint as ``best``) the logged state of lowest
            ``val_nll`` instead of the last one.
        patience: stop after this many logs in a row without a new lowest ``val_nll`` (``None``: never; needs
            validation data).
        min_improvement: a new best must beat the old one by more than this (nats per dimension).
    """

    batch_size: int = 16
    epochs: int = 150
    max_steps: int | None = 1500
    lr: float = 5e-4
    grad_clip: float = 1.0
    weight_decay: float = 0.01
    noise: float = 0.04
    camera_noise: float | None = None
    val_noise: float | None = 0.001
    lam: float = NEIGHBOUR_LAMBDA
    neighbours_per_anchor: int | None = 8
    anchor_weight: float = 1.0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    log_every: int = 25
    checkpoint_every: int = 100
    val_batch_size: int = 256
    seed: int = 0
    select_best: bool = False
    patience: int | None = None
    min_improvement: float = 0.0

    #: settings that change neither the steps nor the selected weights (left out of the checkpoint fingerprint).
    _NOT_FINGERPRINTED = ("epochs", "max_steps", "checkpoint_every", "val_batch_size")

    def __post_init__(self):
        for name in ("batch_size", "epochs", "log_every", "checkpoint_every", "val_batch_size"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v}")
        if self.max_steps is not None and (int(self.max_steps) != self.max_steps or self.max_steps < 1):
            raise ValueError(f"max_steps must be a positive integer or None, got {self.max_steps}")
        if self.patience is not None and (int(self.patience) != self.patience or self.patience < 1):
            raise ValueError(f"patience must be a positive integer or None, got {self.patience}")
        if self.neighbours_per_anchor is not None and self.neighbours_per_anchor < 0:
            raise ValueError(f"neighbours_per_anchor must be >= 0 or None, got {self.neighbours_per_anchor}")
        for name in ("lr", "lam"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("grad_clip", "noise", "anchor_weight", "weight_decay", "min_improvement"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("camera_noise", "val_noise"):
            if getattr(self, name) is not None and not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0 or None, got {getattr(self, name)}")
        if isinstance(self.augment, dict):
            object.__setattr__(self, "augment", AugmentConfig(**self.augment))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """Build from a config dict (``augment`` may be a dict); unknown keys raise ValueError."""
        return dataclass_from_dict(cls, d, "training config")


@dataclass
class TrainResult:
    """What :func:`train_flow` returns.

    Attributes:
        model: the trained :class:`HOIFlow` (eval mode, on the training device): the best-validation state when
            ``select_best`` and there is validation data, else the last one.
        history: one dict per log: ``step``, ``epoch``, ``train_nll`` (mean loss since the last log, nats per
            dimension) and, with validation data, ``val_nll`` (the anchors' own items given their own condition)
            and ``val_nll_weighted`` (the training loss on the validation clusters, if they have neighbours).
        steps: steps done in total; resumed_from: the checkpoint step this run started from (``None``: fresh).
        steps_per_epoch, device, seconds (wall time of this call), steps_per_s (of this call's steps).
        best_step, best_val_nll: the logged step of lowest ``val_nll`` and its value (``None`` without validation
            data); stopped_early: whether ``patience`` ended the run before ``epochs`` / ``max_steps``.
    """

    model: HOIFlow
    history: list[dict[str, float]]
    steps: int
    resumed_from: int | None
    steps_per_epoch: int
    device: str
    seconds: float
    steps_per_s: float
    best_step: int | None = None
    best_val_nll: float | None = None
    stopped_early: bool = False


# ---------------------------------------------------------------------------- internals
def _seed_int(*keys) -> int:
    k = stable_key(*keys)
    return ((k[0] << 32) | k[1]) & ((1 << 63) - 1)


def _generator(*keys) -> torch.Generator:
    return torch.Generator().manual_seed(_seed_int(*keys))


class _Tensors:
    """FlowData as tensors: items on the device, crops and neighbour lists on the CPU."""

    def __init__(self, data: FlowData, device: torch.device):
        self.n, self.dim = data.x.shape
        self.x = torch.from_numpy(data.x).to(device)
        self.pool = self.x if data.pool is None else torch.from_numpy(data.pool).to(device)
        self.crops = None if data.crops is None else torch.from_numpy(data.crops)
        self.labels = None if data.labels is None else torch.from_numpy(data.labels)
        if data.neighbours is None:
            self.nb = torch.zeros(self.n, 0, dtype=torch.int64)
            self.dist = torch.zeros(self.n, 0)
        else:
            self.nb = torch.from_numpy(data.neighbours)
            self.dist = torch.from_numpy(data.distances)


def _batch_nll(
    model: HOIFlow, data: _Tensors, idx: torch.Tensor, gen: torch.Generator, cfg: TrainConfig, train: bool
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rows ``(B, 1 + m, D)`` of a batch of anchors -> (per-row NLL per dim ``(B, 1 + m)``, weights, same)."""
    device = data.x.device
    b = idx.shape[0]
    anchors = data.x[idx.to(device)]  # (B, D)
    nb, dist = data.nb[idx], data.dist[idx]  # (B, k) on the CPU
    m = cfg.neighbours_per_anchor
    if train and m is not None and m < nb.shape[1]:
        score = torch.rand(nb.shape, generator=gen, dtype=torch.float64)
        score = torch.where(nb >= 0, score, torch.full_like(score, 2.0))
        sel = score.argsort(1)[:, :m]
        nb, dist = nb.gather(1, sel), dist.gather(1, sel)
    valid = nb >= 0
    w_nb = torch.where(valid, neighbour_weight(dist.double(), cfg.lam), torch.zeros_like(dist, dtype=torch.float64))
    weights = torch.cat([torch.full((b, 1), float(cfg.anchor_weight), dtype=torch.float64), w_nb], 1)
    items = data.pool[nb.clamp_min(0).to(device)]  # (B, m, D)
    rows = torch.cat([anchors[:, None], items], 1)
    std = _noise_std(cfg, data.dim, train)
    if std is not None:
        rows = rows + std.to(device=device, dtype=rows.dtype) * torch.randn(
            rows.shape, generator=gen, dtype=rows.dtype
        ).to(device)
    condition = model.config.condition
    if condition == "image":
        imgs = crops_to_tensor(data.crops[idx]).to(device)
        cond = augment_crops(imgs, gen, cfg.augment) if train else imgs
    elif condition == "keypoints":
        cond = anchors
    elif condition == "archetype":
        cond = data.labels[idx]
    else:
        cond = None
    nll = -model.log_prob(rows, cond) / data.dim
    return nll, weights.to(device=device, dtype=nll.dtype), valid


def _noise_std(cfg: TrainConfig, dim: int, train: bool) -> torch.Tensor | None:
    """Per-dimension std ``(D,)`` of the input noise (``None``: none): ``noise`` on the rays, ``camera_noise`` on the
    last 3 numbers (``t_cam``) in training; ``val_noise`` everywhere in validation."""
    if not train and cfg.val_noise is not None:
        std = torch.full((dim,), float(cfg.val_noise), dtype=torch.float64)
    else:
        std = torch.full((dim,), float(cfg.noise), dtype=torch.float64)
        if train and cfg.camera_noise is not None and dim % 3 == 0:
            std[-3:] = float(cfg.camera_noise)
    return std if bool((std > 0).any()) else None


def _weighted(nll: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    return (weights * nll).sum() / weights.sum().clamp_min(1e-12)


@torch.no_grad()
def _validate(model: HOIFlow, data: _Tensors, cfg: TrainConfig) -> dict[str, float]:
    model.eval()
    gen = _generator(cfg.seed, "flow", "validation-noise")
    own, wsum, wnll = 0.0, 0.0, 0.0
    for s in range(0, data.n, cfg.val_batch_size):
        idx = torch.arange(s, min(s + cfg.val_batch_size, data.n))
        nll, w, _ = _batch_nll(model, data, idx, gen, cfg, train=False)
        own += float(nll[:, 0].double().sum())
        wsum += float(w.double().sum())
        wnll += float((w * nll).double().sum())
    out = {"val_nll": own / data.n}
    if data.nb.shape[1] > 0 and wsum > 0:
        out["val_nll_weighted"] = wnll / wsum
    model.train()
    return out


def _fingerprint(model_config: FlowConfig, cfg: TrainConfig, train: FlowData, val: FlowData | None) -> str:
    tc = {k: v for k, v in cfg.to_dict().items() if k not in TrainConfig._NOT_FINGERPRINTED}
    blob = json.dumps(
        {
            "model": model_config.to_dict(),
            "train": tc,
            "data": train.digest(),
            "val": None if val is None else val.digest(),
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def _save_checkpoint(
    path: Path, model, opt, step: int, history, window, fingerprint: str, best: dict | None, stopped: bool
) -> None:
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "fingerprint": fingerprint,
        "step": step,
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "history": history,
        "window": [float(window[0]), int(window[1])],
        "config": model.config.to_dict(),
        "best": best,
        "stopped": bool(stopped),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def _state_copy(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in model.state_dict().items()}


def _logs_since_best(history: list[dict[str, float]], best_step: int | None) -> int:
    """Validation logs after the best one (the patience counter, recomputed from the history)."""
    return sum(1 for h in history if h.get("val_nll") is not None and best_step is not None and h["step"] > best_step)


def _check_training_data(train: FlowData, val: FlowData | None, mc: FlowConfig, cfg: TrainConfig) -> None:
    if len(train) < 2:
        raise ValueError(f"training needs at least 2 items, got {len(train)}")
    if len(train) < cfg.batch_size:
        raise ValueError(
            f"training needs at least batch_size = {cfg.batch_size} anchors, got {len(train)}"
            " (lower batch_size or supply more frames)"
        )
    for name, d in (("train", train), ("val", val)):
        if d is None:
            continue
        if len(d) < 1:
            raise ValueError(f"{name} FlowData is empty")
        if d.dim != mc.dim:
            raise ValueError(f"{name} items have D = {d.dim}, the flow config says dim = {mc.dim}")
        if mc.condition == "image":
            if d.crops is None:
                raise ValueError(f"condition='image' needs {name} crops (N, S, S, 3) uint8")
            if d.crops.shape[1] != mc.image_size:
                raise ValueError(
                    f"{name} crops are {d.crops.shape[1]} px, the flow config says image_size = {mc.image_size}"
                )
        if mc.condition == "archetype":
            if d.labels is None:
                raise ValueError(f"condition='archetype' needs {name} labels (N,) int64")
            if d.labels.size and d.labels.max() >= 2 * mc.n_archetypes:
                raise ValueError(
                    f"{name} labels reach {d.labels.max()}, the flow has {2 * mc.n_archetypes} "
                    f"archetype classes (n_archetypes = {mc.n_archetypes})"
                )
    if train.neighbours is None:
        raise ValueError(
            "training FlowData has no neighbours: pass the KNN lists (N, k) with their distances, or"
            " (N, 0) arrays to train on the anchors alone"
        )
    if train.neighbours.shape[1] > 0 and not (train.neighbours >= 0).any():
        raise ValueError(
            "training FlowData has neighbour lists but every entry is -1 (no neighbour at all):"
            " check the KNN table / the join of neighbour ids to items"
        )
    if cfg.anchor_weight == 0 and train.neighbours.shape[1] == 0:
        raise ValueError("anchor_weight = 0 with no neighbours leaves nothing to train on")
    if cfg.patience is not None and val is None:
        raise ValueError("patience (early stopping) needs validation data")


# ---------------------------------------------------------------------------- public
def train_flow(
    train: FlowData,
    val: FlowData | None,
    model_config: FlowConfig,
    config: TrainConfig = TrainConfig(),
    *,
    checkpoint_path: str | os.PathLike | None = None,
    curve_path: str | os.PathLike | None = None,
    callback: Callable[[int, dict[str, float]], None] | None = None,
    device: str | torch.device | None = None,
    num_threads: int | None = None,
    encoder_weights: str | os.PathLike | None = None,
    progress_desc: str = "flow",
) -> TrainResult:
    """Train one category's flow (see the module docstring for the loss and the resumption rules).

    Args:
        train, val: :class:`FlowData` (``val`` may be ``None``; its neighbours are optional).
        model_config: the architecture; ``model_config.dim`` must match the items' ``D``.
        config: :class:`TrainConfig`.
        checkpoint_path: where to write / resume the checkpoint (``None``: no checkpoints).
        curve_path: a PNG of the training and validation NLL (``None``: none).
        callback: ``callback(step, metrics)`` at every log (e.g. ``mlflow.log_metrics(metrics, step=step)``); after
            a resume, logs between the checkpoint and the interruption are sent again (same values).
        device: default ``"cuda"`` when ``torch.cuda.is_available()``, else ``"cpu"``.
        num_threads: torch CPU threads for this call (restored afterwards).
        encoder_weights: a torchvision ResNet state dict file, the pretrained start of a ResNet image encoder
            (:meth:`hoi.flow.encoders.ResNetEncoder.load_backbone`); None: random initialisation.
        progress_desc: what the progress bar or log lines (:mod:`hoi.progress`) call this training.
    Returns:
        :class:`TrainResult`; save the model with :func:`hoi.flow.save_flow`.
    Raises:
        ValueError: too few items (< 2 or < ``batch_size``), no neighbour lists, only ``-1`` neighbours, missing
            crops for the image condition, mismatched dimensions.

    (Over 100 lines with this documentation; the code, under 100, is the set-up and the step loop, whose logging,
    best-weights tracking, early stopping and checkpoints share its state.)
    """
    _check_training_data(train, val, model_config, config)
    t0 = time.perf_counter()
    old_threads = torch.get_num_threads()
    if num_threads is not None:
        if num_threads < 1:
            raise ValueError(f"num_threads must be >= 1, got {num_threads}")
        torch.set_num_threads(int(num_threads))
    try:
        dev = torch.device(device if device is not None else ("cuda" if torch.cuda.is_available() else "cpu"))
        model = _new_model(model_config, config, encoder_weights).to(dev)
        model.train()
        opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        fingerprint = _fingerprint(model_config, config, train, val)
        ckpt = Path(checkpoint_path) if checkpoint_path is not None else None
        step, history, window, best, stopped = 0, [], [0.0, 0], None, False
        # best: {"step", "val_nll", "state"} of the lowest validation NLL so far
        resumed = _resume(ckpt, dev, model, opt, fingerprint) if ckpt is not None and ckpt.exists() else None
        if resumed is not None:
            step, history, window, best, stopped = resumed
        resumed_from = step if resumed is not None else None
        tr = _Tensors(train, dev)
        va = None if val is None else _Tensors(val, dev)
        spe = len(train) // config.batch_size
        total = config.epochs * spe
        if config.max_steps is not None:
            total = min(total, config.max_steps)
        first = step
        perm_epoch, perm = -1, None
        track = va is not None and (config.select_best or config.patience is not None)
        bar = Progress(total, progress_desc, unit="step")
        bar.update(step)  # a resumed run starts where it stopped
        while step < total and not stopped:
            epoch = step // spe
            if epoch != perm_epoch:
                perm = torch.randperm(tr.n, generator=_generator(config.seed, "flow", "epoch", epoch))
                perm_epoch = epoch
            j = step % spe
            idx = perm[j * config.batch_size : (j + 1) * config.batch_size]
            window[0] += _train_step(model, opt, tr, idx, step, config, dev)
            window[1] += 1
            step += 1
            bar.update(1)
            if step % config.log_every == 0 or step == total:
                metrics = {"train_nll": window[0] / max(window[1], 1), "epoch": step / spe}
                if va is not None:
                    metrics.update(_validate(model, va, config))
                history.append({"step": step, **metrics})
                bar.postfix.update({k: metrics[k] for k in ("train_nll", "val_nll") if k in metrics})
                window = [0.0, 0]
                if track:
                    v = float(metrics["val_nll"])
                    if best is None or v < float(best["val_nll"]) - config.min_improvement:
                        best = {"step": step, "val_nll": v, "state": _state_copy(model)}
                    metrics.update(best_val_nll=float(best["val_nll"]), best_step=float(best["step"]))
                    if config.patience is not None and _logs_since_best(history, int(best["step"])) >= config.patience:
                        stopped = True
                        log.info(
                            "early stop at step %d: no better validation NLL for %d logs since step %d",
                            step,
                            config.patience,
                            best["step"],
                        )
                if callback is not None:
                    callback(step, dict(metrics))
            if ckpt is not None and (step % config.checkpoint_every == 0 or step == total or stopped):
                _save_checkpoint(ckpt, model, opt, step, history, window, fingerprint, best, stopped)
        bar.close()
        if curve_path is not None:
            plot_curve(history, curve_path, best_step=None if best is None else int(best["step"]))
        seconds = time.perf_counter() - t0
        if best is not None and config.select_best:
            model.load_state_dict(best["state"])
        return TrainResult(
            model=model.eval(),
            history=history,
            steps=step,
            resumed_from=resumed_from,
            steps_per_epoch=spe,
            device=str(dev),
            seconds=seconds,
            steps_per_s=(step - first) / seconds if step > first else 0.0,
            best_step=None if best is None else int(best["step"]),
            best_val_nll=None if best is None else float(best["val_nll"]),
            stopped_early=stopped,
        )
    finally:
        torch.set_num_threads(old_threads)


def _new_model(model_config: FlowConfig, config: TrainConfig, encoder_weights) -> HOIFlow:
    """The flow at its seeded initialisation, with a ResNet encoder's pretrained start where given (a resumed run
    loads its own weights over it)."""
    model = HOIFlow(model_config, seed=_seed_int(config.seed, "flow", "init") % (2**31))
    if encoder_weights is not None:
        if not hasattr(model.encoder, "load_backbone"):
            raise ValueError(
                f"encoder weights {encoder_weights} given, but the flow's encoder is {model_config.encoder!r}"
                f" (condition {model_config.condition!r}): pretrained weights need a ResNet image encoder"
            )
        model.encoder.load_backbone(encoder_weights)
    return model


def _resume(ckpt: Path, dev, model, opt, fingerprint: str) -> tuple | None:
    """Load a checkpoint into ``model`` and ``opt``: ``(step, history, window, best, stopped)``, or None (starting
    over, with a warning) when it cannot be read, is of another format or version, or was written for other
    settings or data."""
    try:
        payload = torch.load(ckpt, map_location=dev, weights_only=True)
    except (RuntimeError, EOFError, OSError, pickle.UnpicklingError) as e:
        log.warning("cannot read the checkpoint %s (%s); starting over", ckpt, e)
        return None
    if not payload:
        return None
    if payload.get("format") != CHECKPOINT_FORMAT or payload.get("version") != CHECKPOINT_VERSION:
        log.warning("%s is not a flow checkpoint of this version; starting over", ckpt)
        return None
    if payload.get("fingerprint") != fingerprint:
        log.warning("%s was written for other settings or data; starting over", ckpt)
        return None
    model.load_state_dict(payload["model"])
    opt.load_state_dict(payload["optimizer"])
    step = int(payload["step"])
    log.info("resuming flow training from %s at step %d", ckpt, step)
    window = [float(payload["window"][0]), int(payload["window"][1])]
    return step, list(payload["history"]), window, payload.get("best"), bool(payload.get("stopped", False))


def _train_step(model, opt, tr, idx, step: int, config: TrainConfig, dev) -> float:
    """One optimiser step on the anchors ``idx``; returns the batch's weighted NLL. Its draws (the input noise, the
    neighbours, dropout) are seeded by the step, so a resumed run repeats them."""
    gen = _generator(config.seed, "flow", "step", step)
    # dropout draws from torch's global generators: seed them per step too (and leave the caller's alone)
    with torch.random.fork_rng(devices=[dev] if dev.type == "cuda" else []):
        torch.manual_seed(_seed_int(config.seed, "flow", "dropout", step))
        nll, w, _ = _batch_nll(model, tr, idx, gen, config, train=True)
        loss = _weighted(nll, w)
    if not torch.isfinite(loss):
        raise FloatingPointError(f"non-finite training loss at step {step}")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    if config.grad_clip > 0:
        torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
    opt.step()
    return float(loss.detach())


def plot_curve(
    history: list[dict[str, float]], path: str | os.PathLike, title: str | None = None, best_step: int | None = None
) -> None:
    """Training curve PNG (matplotlib, Agg canvas): ``train_nll`` and, if logged, ``val_nll`` / ``val_nll_weighted``
    against the step, with a vertical line at ``best_step`` (the selected weights); written atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    steps = [h["step"] for h in history]
    for key, label in (
        ("train_nll", "train (weighted)"),
        ("val_nll", "validation (own item)"),
        ("val_nll_weighted", "validation (weighted clusters)"),
    ):
        ys = [h.get(key, math.nan) for h in history]
        if any(math.isfinite(y) for y in ys):
            ax.plot(steps, ys, marker="." if len(steps) < 50 else None, label=label)
    if best_step is not None:
        ax.axvline(best_step, color="0.4", ls="--", lw=1, label=f"selected (best validation), step {best_step}")
    ax.set_xlabel("step")
    ax.set_ylabel("NLL per dimension (nats)")
    ax.set_title(title or "flow training")
    ax.grid(True, alpha=0.3)
    if history:
        ax.legend()
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
