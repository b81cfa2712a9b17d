"""Training the object pose model on annotated frames (the paper's step "train a 6D pose model on them").

A training frame is what a user's frame has (image, boxes, masks, keypoints) with a **labelled pose**: one solved
from a person's clicks (:mod:`hoi.objpose.clicks`), never a true pose. Its target is the template rendered at that
pose (:func:`hoi.objpose.targets.render_coordinates`) where the detected object mask sees it, in each symmetric
twin's coordinates (:func:`hoi.objpose.targets.twin_targets`).

Each step draws ``batch`` frames (with replacement, from the run's seed) and a jittered crop window of each, as the
authors do (shift ``N(0, shift)`` of the side, scale ``1 + N(0, scale)``, RGB gain ``U[1 - colour, 1 + colour]``);
they also rotate the crop (``N(0, 10 deg)`` half the time), here ``rotate_deg`` with probability ``rotate_prob``
(off by default: not measured yet), and add 30% tiny negative crops, which are left out here (the box always holds
the object). The targets are sampled on the model's output grid (``crop_size / out_stride``; 32 x 32 out of a 64 x 64
crop by default, where the authors put 64 x 64 out of 224 px in).

**Loss** (per frame, then the batch mean): the coordinate L1 of the better twin, ``min_g mean_{p in M} |x_p -
y^g_p|_1 / 3`` over the target's pixels ``M`` (with ``loss_scales`` k, plus the same L1 of the masked means over
``2^j x 2^j`` blocks, ``j = 1..k``; 0 by default), plus ``mask_weight`` times the binary cross-entropy of the mask
logit against ``M`` (the authors use an L1 on the raw mask output; a logit with cross-entropy gives a confidence
:mod:`hoi.objpose.predict` can threshold). AdamW, a fixed number of steps at a constant learning rate by default
(``lr_schedule`` "cosine" or "onecycle" otherwise; a cosine decay measured no better in the same steps) where the
authors run until stopped, and their loader also draws test frames, which this never sees.

The defaults (width 16, output stride 2, 1600 steps of 16 crops) are sized to a few minutes of one CPU thread on
~40-150 frames; the authors' backbone would not train there.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch.nn import functional as nn_f

from hoi.objects import ObjectTemplate
from hoi.objpose.crop import NUM_CHANNELS, object_window
from hoi.objpose.crop import frame_channels as crop_channels
from hoi.objpose.model import ObjectPoseNet
from hoi.objpose.targets import CoordinateFrame, render_coordinates, twin_rotations, twin_targets
from hoi.progress import Progress

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainSettings:
    """The pose model's training settings (every one changes results)."""

    crop_size: int = 64
    crop_scale: float = 1.5
    width: int = 16
    steps: int = 1600
    batch: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-4
    mask_weight: float = 1.0
    shift: float = 0.033
    scale: float = 0.1
    colour: float = 0.2
    seed: int = 0
    #: the learning rate over the run: "constant", "cosine" (to 0 after ``warmup`` linear steps) or "onecycle"
    lr_schedule: str = "constant"
    warmup: int = 0
    #: crop rotation jitter: ``N(0, rotate_deg)`` degrees with probability ``rotate_prob``
    rotate_deg: float = 0.0
    rotate_prob: float = 0.5
    #: the model's output grid: ``crop_size / out_stride`` (:class:`hoi.objpose.model.ObjectPoseNet`)
    out_stride: int = 2
    norm: str = "group"
    #: coarser scales of the coordinate L1 (the masked means over 2x2, 4x4, ... blocks), each weighted ``1``
    loss_scales: int = 0

    def __post_init__(self):
        if self.crop_size % 8 or self.crop_size < 8:
            raise ValueError(f"crop_size must be a positive multiple of 8, got {self.crop_size}")
        if self.steps < 0 or self.batch < 1:
            raise ValueError(f"steps must be >= 0 and batch >= 1, got {self.steps}, {self.batch}")
        if self.lr_schedule not in ("constant", "cosine", "onecycle"):
            raise ValueError(f"lr_schedule must be constant, cosine or onecycle, got {self.lr_schedule!r}")
        if self.out_stride not in (1, 2) or (self.crop_size // self.out_stride) % 8:
            raise ValueError(f"out_stride must be 1 or 2, crop_size / out_stride a multiple of 8: {self.out_stride}")


@dataclass(frozen=True)
class TrainingFrame:
    """One annotated frame: its inputs at full resolution and its twins' targets.

    Attributes:
        image: ``(H, W, 3)`` uint8; object_mask, person_mask: ``(H, W)`` bool; keypoints ``(J, 2)``,
        keypoint_conf ``(J,)``; box: ``(4,)`` object box; target_mask: ``(H, W)`` bool, the pixels where the
        labelled pose's render and the detected object mask agree; twins: ``(G, H, W, 3)`` float32 normalised
        coordinates of each twin (0 off the target).
    """

    image: np.ndarray
    object_mask: np.ndarray
    person_mask: np.ndarray
    keypoints: np.ndarray
    keypoint_conf: np.ndarray
    box: np.ndarray
    target_mask: np.ndarray
    twins: np.ndarray


def training_frame(
    template: ObjectTemplate,
    image: np.ndarray,
    object_mask: np.ndarray,
    person_mask: np.ndarray,
    keypoints: np.ndarray,
    keypoint_conf: np.ndarray,
    box: np.ndarray,
    R: np.ndarray,
    t: np.ndarray,
    K: np.ndarray,
    frame: CoordinateFrame,
    max_twins: int,
) -> TrainingFrame:
    """A :class:`TrainingFrame` for the labelled camera-frame pose ``X = V R^T + t`` (``R (3, 3)``, ``t (3,)``)
    seen with ``K (4,)``. ``max_twins`` pads the twin stack (by repeating twins) so a category's frames batch."""
    H, W = image.shape[:2]
    seen, coords = render_coordinates(template, R, t, K, W, H)
    target = seen & np.asarray(object_mask, bool)
    twins_R = twin_rotations(R, t, template.symmetry)
    y = twin_targets(coords, R, twins_R, frame).astype(np.float32)
    y[:, ~target] = 0.0
    reps = -(-max_twins // len(y))
    y = np.concatenate([y] * reps)[:max_twins]
    return TrainingFrame(
        np.asarray(image),
        np.asarray(object_mask, bool),
        np.asarray(person_mask, bool),
        np.asarray(keypoints, np.float64),
        np.asarray(keypoint_conf, np.float64),
        np.asarray(box, np.float64),
        target,
        y,
    )


def max_twins(template: ObjectTemplate) -> int:
    """The number of twin targets of a category's frames (:func:`hoi.objpose.targets.twin_rotations`)."""
    return 1 if template.symmetry.spherical else len(template.symmetry.rotations)


def sample_batch(
    frames: list[TrainingFrame], settings: TrainSettings, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One training batch: inputs ``(B, NUM_CHANNELS, S, S)``, twin targets ``(B, G, 3, S, S)`` and target masks
    ``(B, S, S)``, float32, from jittered crop windows (module docstring)."""
    S, B = settings.crop_size, settings.batch
    So = S // settings.out_stride
    G = frames[0].twins.shape[0]
    x = np.zeros((B, NUM_CHANNELS, S, S), np.float32)
    y = np.zeros((B, G, 3, So, So), np.float32)
    m = np.zeros((B, So, So), np.float32)
    for b, i in enumerate(rng.integers(len(frames), size=B)):
        f = frames[i]
        shift = rng.normal(0.0, settings.shift, 2)
        scale = 1.0 + float(rng.normal(0.0, settings.scale))
        angle = 0.0
        if settings.rotate_deg > 0 and rng.random() < settings.rotate_prob:
            angle = np.radians(float(rng.normal(0.0, settings.rotate_deg)))
        win = object_window(f.box, S, settings.crop_scale).jittered((shift[0], shift[1]), max(scale, 0.5), angle)
        x[b] = crop_channels(win, f.image, f.object_mask, f.person_mask, f.keypoints, f.keypoint_conf)
        x[b, :3] = np.clip(x[b, :3] * rng.uniform(1 - settings.colour, 1 + settings.colour, (3, 1, 1)), 0, 1)
        out = win.resized(So)
        m[b] = out.warp(f.target_mask.astype(np.uint8), nearest=True)
        for g in range(G):
            y[b, g] = out.warp(f.twins[g], nearest=True).transpose(2, 0, 1)
    return x, y, m


def _masked_l1(coords: torch.Tensor, twins: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """``(B, G)`` the mean over the mask of ``|coords - twin|_1 / 3``."""
    n = mask.sum((1, 2)).clamp(min=1.0)  # (B,)
    return ((coords - twins).abs().mean(2) * mask[:, None]).sum((2, 3)) / n[:, None]


def pose_loss(
    out: torch.Tensor, twins: torch.Tensor, mask: torch.Tensor, mask_weight: float, scales: int = 0
) -> tuple[torch.Tensor, torch.Tensor]:
    """The training loss (module docstring): ``out (B, 4, S, S)``, ``twins (B, G, 3, S, S)``, ``mask (B, S, S)``.
    ``scales`` adds the L1 of the masked block means over ``2^k x 2^k`` blocks, ``k = 1..scales``, to each twin's
    term. Returns ``(loss, coordinate L1 of the better twin per frame (B,))``."""
    coords = out[:, None, :3]  # (B, 1, 3, S, S)
    l1 = _masked_l1(coords, twins, mask)  # (B, G)
    if scales:
        B, G, _, S, _ = twins.shape
        c, y, m = coords[:, 0] * mask[:, None], (twins * mask[:, None, None]).flatten(1, 2), mask[:, None]
        for k in range(1, int(scales) + 1):
            p = 2**k
            if S % p:
                break
            mp = nn_f.avg_pool2d(m, p)  # (B, 1, s, s)
            den = mp.clamp(min=1e-6)
            cp = nn_f.avg_pool2d(c, p) / den
            yp = (nn_f.avg_pool2d(y, p) / den).unflatten(1, (G, 3))
            l1 = l1 + _masked_l1(cp[:, None], yp, (mp[:, 0] > 0).float())
    best = l1.min(1).values
    has = (mask.sum((1, 2)) > 0).float()
    coord = (best * has).sum() / has.sum().clamp(min=1.0)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(out[:, 3], mask)
    return coord + mask_weight * bce, best


def _schedule(opt: torch.optim.Optimizer, settings: TrainSettings):
    """The learning-rate scheduler of ``settings.lr_schedule`` (None: constant), stepped once per step."""
    n, warm = max(settings.steps, 1), min(max(settings.warmup, 0), max(settings.steps - 1, 0))
    if settings.lr_schedule == "constant":
        return None
    if settings.lr_schedule == "onecycle":
        return torch.optim.lr_scheduler.OneCycleLR(opt, settings.lr, total_steps=n + 1, pct_start=0.3)

    def factor(step: int) -> float:
        if step < warm:
            return (step + 1) / warm
        return 0.5 * (1.0 + np.cos(np.pi * min(step - warm, n - warm) / max(n - warm, 1)))

    return torch.optim.lr_scheduler.LambdaLR(opt, factor)


def train_pose_model(
    frames: list[TrainingFrame], settings: TrainSettings, encoder_weights=None, desc: str = "pose model"
) -> tuple[ObjectPoseNet, dict]:
    """Train a fresh :class:`ObjectPoseNet` on ``frames`` (at least one), reporting its steps and the loss of the
    last 50 as ``desc`` (:mod:`hoi.progress`). Returns the model (eval mode) and figures (final loss, seconds,
    frames)."""
    if not frames:
        raise ValueError("the pose model needs at least one annotated frame to train on")
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    model = ObjectPoseNet(settings.width, out_stride=settings.out_stride, norm=settings.norm)
    if encoder_weights:
        model.load_encoder(encoder_weights)
    opt = torch.optim.AdamW(model.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
    sched = _schedule(opt, settings)
    t0 = time.perf_counter()
    losses = []
    model.train()
    bar = Progress(settings.steps, f"{desc} ({len(frames)} frames)", unit="step")
    for step in range(settings.steps):
        x, y, m = (torch.from_numpy(a) for a in sample_batch(frames, settings, rng))
        loss, _ = pose_loss(model(x), y, m, settings.mask_weight, settings.loss_scales)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if sched is not None:
            sched.step()
        losses.append(loss.item())
        if (step + 1) % 50 == 0 or step + 1 == settings.steps:
            bar.postfix["loss"] = float(np.mean(losses[-50:]))
        bar.update(1)
    bar.close()
    model.eval()
    tail = losses[-50:] if losses else [float("nan")]
    return model, {"frames": len(frames), "final_loss": float(np.mean(tail)), "seconds": time.perf_counter() - t0}
