"""Conditional normalizing-flow prior over 2.5D human-object keypoints (paper: "Prior Learning with Normalizing Flow").

- :class:`FlowConfig`, :class:`HOIFlow` — the model: ``log_prob(x, cond) -> (B,)``, ``sample(n, cond) -> (B, n, D)``,
  ``forward(x, cond) -> (z, logdet)``, ``inverse(z, cond) -> (x, logdet)``; :func:`save_flow` / :func:`load_flow`.
- :mod:`hoi.flow.layers` — actnorm (data-dependent init), LU invertible linear, affine / additive coupling.
- :mod:`hoi.flow.encoders` — ``image`` (small CNN from scratch), ``keypoints`` (MLP), ``none``.
- :func:`square_crop`, :func:`augment_crops` — the image condition's input.
- :class:`FlowData`, :class:`TrainConfig`, :func:`train_flow`, :func:`neighbour_weight` — KNN-weighted training,
  AdamW, optional best-validation selection and early stopping.

A model library, as :mod:`hoi.body` is: the prior stage (:mod:`hoi.prior`, the DAG's flow job) trains it, the fit
evaluates it. Where the training neighbours come from (``2d-knn``, ``2d-gt``, ``3d``) and which settings go to the
model and which to the training are :mod:`hoi.settings.flow`'s.

Choices where the paper is silent (or differs from the authors' code):

- Coupling: ``affine`` (the paper, Glow) by default, with the log-scale bounded as ``2 tanh(raw / 2)``, or
  ``additive`` (the authors' code). The condition enters every coupling network and, by default, every actnorm as a
  scale/shift drift (the authors' code; ``conditional_actnorm=False`` gives the paper's plain Glow). Coupling nets:
  plain ReLU MLPs (no
  BatchNorm, so a row's density does not depend on its batch), last layer zero-initialised (each step starts as
  actnorm + rotation). LU linear layers start from a random rotation (Glow). The base is a learned diagonal
  Gaussian (not conditioned).
- ``log_prob`` is in nats for the whole ``D``-vector; training / validation report the NLL *per dimension*
  (``-log p / D``, as the authors' code does), and the loss is ``sum(w * nll) / sum(w)`` over the anchors and
  their neighbours, ``w = (lambda d^4 + 1) exp(-lambda d^4)``, lambda = 1e5 (``w = 0.5`` at 6.4 cm).
- Validation: ``val_nll`` is each held-out anchor's own item given its own (unaugmented) condition,
  ``val_nll_weighted`` the training loss on the held-out clusters; the same input noise as in training, from a
  fixed seed, so the two curves are comparable.
- Image condition: a small CNN trained from scratch on 64 px crops (1.2x the union of the person and object
  boxes) with shift / scale / rotation / colour augmentation. The paper's pretrained backbone (a torchvision
  ResNet in the authors' code) is not offered: torchvision cannot be installed alongside this torch build, and the
  default pipeline downloads no weights.
- Resumption: bit-identical on the CPU with the same thread count; to float rounding on a GPU.
- Small data (the default synthetic world: 80-350 train items per category, 2 test videos): a big flow memorises
  the train items within a few hundred steps (validation NLL rising from about -0.6 to +8 nats/dim, even
  unconditional). The defaults counter it with input noise 0.04 on the items (validation at a fixed 1e-3), a small
  flow (depth 4, width 64) and CNN (32 px crops, 8 channels, 32 features, dropout 0.3), AdamW, and returning the
  best-validation weights; with them the validation NLL falls to about -1.4 nats/dim and tracks the training NLL.
  (The defaults have since changed: width 256, and the last weights after 150 epochs or 1500 steps, which fit the
  held-out train videos better than the best-validation ones; docs/measurements.md, "The flow as a density".)
  When a category's test videos have no kept frame, the flow job validates on a held-out train video instead.
"""

from hoi.flow.crop import AugmentConfig, augment_crops, crops_to_tensor, square_box, square_crop
from hoi.flow.model import FlowConfig, HOIFlow, flow_metadata, item_dim, load_flow, save_flow
from hoi.flow.train import (
    NEIGHBOUR_LAMBDA,
    FlowData,
    TrainConfig,
    TrainResult,
    neighbour_weight,
    plot_curve,
    train_flow,
)

__all__ = [
    "NEIGHBOUR_LAMBDA",
    "AugmentConfig",
    "FlowConfig",
    "FlowData",
    "HOIFlow",
    "TrainConfig",
    "TrainResult",
    "augment_crops",
    "crops_to_tensor",
    "flow_metadata",
    "item_dim",
    "load_flow",
    "neighbour_weight",
    "plot_curve",
    "save_flow",
    "square_box",
    "square_crop",
    "train_flow",
]
