"""A flow job's settings, torch-free (the workflow parses them): where its training neighbours come from, what it
reads, and which settings go to the model and which to the training.

Supervision, the paper's ablation (BEHAVE table):

- ``2d-knn`` (the paper's method): each train item's neighbours are its KNN neighbours by ray distance, from the
  KNN table built in the ``paper`` (or ``plain``) mode; weight ``w(d)`` of the ray distance.
- ``2d-gt``: the same, from the KNN table built in the ``gt`` mode (synthetic world: the frames of the same
  interaction archetype in other videos, nearest by true 3D layout; ``knn/gt/{category}.parquet``); still 2D
  supervision (the neighbours' own annotated 2.5D items), weight ``w(d)`` of their ray distance. Its rows are the
  ``2d-knn`` table's (flips and relabellings included), so the three supervisions train on the same anchors.
- ``3d``: the anchors of the ``2d-knn`` table, each with ``n_views`` virtual views of its *true* 3D keypoints
  (the world's ``joints_3d`` and ``obj_kps_3d`` in the body frame, relabelled and mirrored like the anchor row:
  :func:`hoi.items.augment.anchor_layouts`), seen from the annotated camera centres of random train items (the
  camera distribution of the train annotations, :func:`hoi.prior.stage.virtual_view_data`) and turned into 2.5D items by
  :func:`hoi.geometry.points_to_25d`; weight 1 (distance 0).

Two oracles of the synthetic world, for the prior diagnosis (they tell annotation error and recognition error from
learning error), each a flow setting:

- ``annotations: oracle`` (:func:`hoi.items.views.true_items`): the train items are the frames' true 2.5D items
  (the true camera centre, intrinsics and body and object poses) instead of the annotated ones (the assumed 55°
  field of view, the refitted body, the object pose from clicks); the same frames are kept, and the KNN grouping
  of the flow (``knn/oracle/{category}.parquet``) is built on the true items too.
- ``condition: archetype`` (:func:`hoi.tables.truth.archetype_labels`): the flow is conditioned on the true
  archetype (and whether the item is mirrored) instead of the image.
"""

from __future__ import annotations

from hoi.config import deep_merge, stage_settings

SUPERVISIONS = ("2d-knn", "2d-gt", "3d")
#: where the train items come from: the annotation stage (the paper) or the world's truth (an oracle).
ANNOTATIONS = ("annotated", "oracle")
#: which KNN table mode each supervision needs (``3d`` takes its anchors from the ``2d-knn`` table).
KNN_MODES = {"2d-knn": ("paper", "plain"), "2d-gt": ("gt",), "3d": ("paper", "plain")}


def check_supervision(supervision: str, knn_mode: str | None, where: str = "") -> None:
    """ValueError unless ``supervision`` is known and the KNN table's mode fits it."""
    if supervision not in SUPERVISIONS:
        raise ValueError(f"{where}unknown flow supervision {supervision!r}; choose one of {list(SUPERVISIONS)}")
    if knn_mode not in KNN_MODES[supervision]:
        need = " or ".join(repr(m) for m in KNN_MODES[supervision])
        hint = (
            " (the knn stage's gt variant, knn/gt/{category}.parquet)"
            if supervision == "2d-gt"
            else " (the default knn table, knn/{category}.parquet)"
        )
        raise ValueError(
            f"{where}supervision {supervision!r} needs a KNN table built in mode {need}{hint}, "
            f"got one built in mode {knn_mode!r}"
        )


def variant_settings(config: dict, category: str, variant: str | None = None) -> dict:
    """A flow job's settings: ``flow.defaults``, the category's ``per_category`` entry, then (for
    ``flow/{variant}/{category}.pt``) the overrides of ``flow.variants.<variant>``. ValueError for an unknown
    variant or supervision."""
    settings = stage_settings(config, "flow", category)
    if variant is not None:
        variants = config["flow"].get("variants") or {}
        if variant not in variants:
            raise ValueError(f"unknown flow variant {variant!r}; configured (config flow.variants): {sorted(variants)}")
        settings = deep_merge(settings, variants[variant])
    if settings.get("supervision") not in SUPERVISIONS:
        raise ValueError(
            f"unknown flow supervision {settings.get('supervision')!r}; choose one of {list(SUPERVISIONS)}"
        )
    return settings


def supervision_needs(settings: dict) -> dict:
    """What a flow job's supervision and oracles read besides the default KNN table and the train annotations:
    ``{"knn": None | "gt" | "oracle", "truth": [reasons]}``. ``2d-gt`` reads the ``gt`` grouping, ``annotations:
    oracle`` the grouping of the true items; ``3d``, ``annotations: oracle`` and ``condition: archetype`` read the
    train videos' truth tables (``truth`` lists why, empty when none is needed). The rule files turn this into
    paths. ValueError for an unknown setting or a combination that is not built."""
    supervision = settings["supervision"]
    check_supervision(supervision, KNN_MODES[supervision][0] if supervision in KNN_MODES else None)
    annotations = settings.get("annotations", "annotated")
    if annotations not in ANNOTATIONS:
        raise ValueError(f"unknown flow annotations {annotations!r}; choose one of {list(ANNOTATIONS)}")
    oracle = annotations == "oracle"
    if supervision == "2d-gt" and oracle:
        raise ValueError(
            "flow supervision '2d-gt' with annotations 'oracle' is not built (the gt grouping already uses the "
            "true layouts)"
        )
    truth = [
        w
        for w, on in (
            (f"supervision {supervision!r}", supervision in ("2d-gt", "3d")),
            ("annotations 'oracle'", oracle),
            ("condition 'archetype'", settings.get("condition") == "archetype"),
        )
        if on
    ]
    return {"knn": "gt" if supervision == "2d-gt" else ("oracle" if oracle else None), "truth": truth}


#: flow settings (config ``flow.defaults``) that go to :class:`hoi.flow.FlowConfig` / :class:`hoi.flow.TrainConfig`
#: when present.
MODEL_KEYS = (
    "condition",
    "coupling",
    "depth",
    "width",
    "hidden_layers",
    "cond_dim",
    "cnn_width",
    "cnn_norm",
    "cond_dropout",
    "image_size",
    "keypoint_width",
    "conditional_actnorm",
    "encoder",
)
TRAIN_KEYS = (
    "batch_size",
    "epochs",
    "max_steps",
    "lr",
    "weight_decay",
    "grad_clip",
    "noise",
    "camera_noise",
    "val_noise",
    "neighbours_per_anchor",
    "anchor_weight",
    "augment",
    "log_every",
    "checkpoint_every",
    "select_best",
    "patience",
    "min_improvement",
)
#: settings that choose the data rather than the model or the training.
DATA_KEYS = ("supervision", "virtual_views", "validation_videos", "annotations")


def split_settings(settings: dict) -> tuple[dict, dict]:
    """A flow settings dict -> (:class:`hoi.flow.FlowConfig` kwargs without ``dim``, :class:`hoi.flow.TrainConfig`
    kwargs without ``seed``); unknown keys raise ValueError."""
    extra = set(settings) - set(MODEL_KEYS) - set(TRAIN_KEYS) - set(DATA_KEYS)
    if extra:
        raise ValueError(f"unknown flow settings: {sorted(extra)}")
    return (
        {k: settings[k] for k in MODEL_KEYS if k in settings},
        {k: settings[k] for k in TRAIN_KEYS if k in settings},
    )
