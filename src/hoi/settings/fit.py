"""A fitting method's settings and the rules derived from them, torch-free (the workflow parses them).

:class:`FitSettings` is the ``fit`` config section merged with one method's entry; :func:`uses_prior`,
:func:`uses_contact`, :func:`fit_needs` (what a fit job reads), :func:`table_settings` (what the tables select its
record by) and :func:`rung_label` are the rules the DAG, the fit and the tables share, written once here
(they also read a metric record's ``settings``, which carry the keys they need).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from hoi.config import dataclass_from_dict

#: reductions of L_prior: ``per_dim`` -log p / D, the authors' code (``ConditionFlow.log_prob`` divides by D);
#: ``full`` -log p of the whole item, as the paper's equation writes it.
PRIOR_REDUCTIONS = ("per_dim", "full")
#: forms of L_contact: ``paper`` (the paper's equation and the authors' ``ContactLoss``: the weights inside the min,
#: plain means over the candidates); ``normalised`` (weights outside the min, weight-normalised sums).
CONTACT_FORMS = ("paper", "normalised")

#: the interaction terms: the paper's prior and contact, PHOSA's, or (a diagnosis on synthetic data only) the true
#: 3D keypoint layout as a fixed target, the upper bound of any layout prior.
INTERACTIONS = ("wildhoi", "phosa", "oracle")
#: the body's global pose (camera rotation and translation) in phase 3: ``free`` with everything else (the default),
#: or ``fixed`` at the estimate, as the authors' code keeps it (``hoi_rot6d`` / ``hoi_trans`` never enter their
#: optimiser).
BODY_GLOBALS = ("fixed", "free")


@dataclass(frozen=True)
class FitSettings:
    """Weights and steps of one fitting method (the ``fit`` config section, merged with the method's entry)."""

    steps_object: int = 100
    steps_relative: int = 160
    steps_all: int = 40
    lr: float = 0.02
    lambda_j: float = 0.01
    lambda_coor: float = 0.1
    lambda_norm: float = 1.0
    lambda_scale: float = 0.1
    #: 10 x the paper's WildHOI value (0.1), chosen for ours on held-out train videos (``validation_fits``); the
    #: config's prior-only method keeps 0.1, its own choice there (docs/measurements.md, "The flow as a density")
    lambda_prior: float = 1.0
    lambda_contact: float = 1.0
    pose_weight: float = 0.05
    shape_weight: float = 0.05
    virtual_cameras: int = 16
    camera_lr_scale: float = 1.0
    eta: float = 0.05
    max_contact_candidates: int = 256
    trim: float = 0.02
    prior_reduction: str = "per_dim"
    contact_form: str = "paper"
    interaction: str = "wildhoi"
    body_global: str = "free"
    lambda_coarse: float = 0.0
    lambda_fine: float = 0.0
    lambda_depth: float = 0.0
    lambda_layout: float = 0.0
    fine_threshold: float = 0.3
    depth_stride: int = 4
    log_every: int = 20

    def __post_init__(self):
        if self.interaction not in INTERACTIONS:
            raise ValueError(f"fit: interaction must be one of {INTERACTIONS}, got {self.interaction!r}")
        if self.prior_reduction not in PRIOR_REDUCTIONS:
            raise ValueError(f"fit: prior_reduction must be one of {PRIOR_REDUCTIONS}, got {self.prior_reduction!r}")
        if self.body_global not in BODY_GLOBALS:
            raise ValueError(f"fit: body_global must be one of {BODY_GLOBALS}, got {self.body_global!r}")
        if self.contact_form not in CONTACT_FORMS:
            raise ValueError(f"fit: contact_form must be one of {CONTACT_FORMS}, got {self.contact_form!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and (not math.isfinite(v) or v < 0):
                raise ValueError(f"fit: {f.name} must be a finite number >= 0, got {v!r}")
        if self.virtual_cameras < 1:
            raise ValueError(f"fit: virtual_cameras must be >= 1, got {self.virtual_cameras}")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FitSettings:
        return dataclass_from_dict(cls, d, "fit settings")

    @property
    def uses_prior(self) -> bool:
        return uses_prior(vars(self))

    @property
    def uses_contact(self) -> bool:
        return uses_contact(vars(self))

    @property
    def needs_vertices(self) -> bool:
        return self.uses_contact or (
            self.interaction == "phosa" and (self.lambda_coarse > 0 or self.lambda_fine > 0 or self.lambda_depth > 0)
        )


def uses_prior(settings: Mapping[str, Any]) -> bool:
    """Whether a method fits with the learned prior: the paper's interaction terms with ``lambda_prior > 0``.

    Args:
        settings: :class:`FitSettings` fields, or a metric record's ``settings`` (``interaction``, ``lambda_prior``).
    """
    return settings["interaction"] == "wildhoi" and settings["lambda_prior"] > 0


def uses_contact(settings: Mapping[str, Any]) -> bool:
    """Whether a method fits with the contact term (the paper's interaction terms with ``lambda_contact > 0``)."""
    return settings["interaction"] == "wildhoi" and settings["lambda_contact"] > 0


#: the settings the tables select a metric record's rows by (a record's ``settings``; :func:`table_settings`)
SETTING_KEYS: tuple[str, ...] = ("lambda_prior", "lambda_contact", "interaction", "virtual_cameras", "flow_supervision")


def fit_needs(settings: Mapping[str, Any], flow_settings: Mapping[str, Any]) -> dict[str, bool]:
    """What a fit job reads besides its test videos' annotations and detections, the workflow turns it into paths:
    ``flow`` (the flow its prior uses) and ``frames`` (the image crops of its condition) for a method with the
    prior, ``mean`` (the mean occlusion maps) for one with the contact term, ``truth`` (the test videos' truth) for
    the prior diagnosis's oracles: the true layout as the target, or a prior from a flow conditioned on the true
    archetype or trained on the true items (fitted with the true intrinsics).

    Args:
        settings: the method's merged settings; flow_settings: those of the flow it uses (:mod:`hoi.settings.flow`).
    """
    prior = uses_prior(settings)
    oracle_flow = flow_settings["condition"] == "archetype" or flow_settings.get("annotations") == "oracle"
    return {
        "flow": prior,
        "frames": prior,
        "mean": uses_contact(settings),
        "truth": settings["interaction"] == "oracle" or (prior and oracle_flow),
    }


def table_settings(
    settings: Mapping[str, Any], flow_supervision: str, train_videos: int | None = None
) -> dict[str, Any]:
    """A metric record's ``settings``, what the tables select its rows by (:data:`SETTING_KEYS`): the method's
    weights, interaction and virtual cameras, the supervision of its flow and, in the data-scale ablation, the
    number of train videos its prior and mean occlusion maps were learned from."""
    out = {k: settings[k] for k in SETTING_KEYS if k != "flow_supervision"} | {"flow_supervision": flow_supervision}
    return out | ({"train_videos": int(train_videos)} if train_videos is not None else {})


def rung_label(defaults: Mapping[str, Any], settings: Mapping[str, Any], variant: Mapping[str, Any] | None) -> str:
    """What a method changes against the default fit, for the prior diagnosis's table.

    Args:
        defaults: the ``fit.defaults`` section; settings: the method's merged settings (``flow``: its flow variant's
            name or None); variant: that flow variant's overrides (``flow.variants[name]``) or None.
    Returns:
        e.g. ``"flow noise-001 (noise 0.01), no contact"``, or ``"ours (default)"``.
    """
    if settings["interaction"] == "oracle":
        return "true 3D layout as a fixed target (upper bound)"
    parts = [f"flow {settings['flow']} (" + ", ".join(f"{k} {v}" for k, v in variant.items()) + ")"] if variant else []
    if settings["lambda_prior"] == 0:
        parts.append("no prior")
    elif settings["lambda_prior"] != defaults["lambda_prior"]:
        parts.append(f"lambda_prior x{settings['lambda_prior'] / defaults['lambda_prior']:g}")
    if settings["lambda_contact"] == 0:
        parts.append("no contact")
    return ", ".join(parts) or "ours (default)"
