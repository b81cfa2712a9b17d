"""Where the training neighbours of the flow come from: the paper's supervision ablation (BEHAVE table).

- ``2d-knn`` (the paper's method): each train item's neighbours are its KNN neighbours by ray distance, from the
  KNN table built in the ``paper`` (or ``plain``) mode; weight ``w(d)`` of the ray distance.
- ``2d-gt``: the same, from the KNN table built in the ``gt`` mode (synthetic world: the frames of the same
  interaction archetype in other videos, nearest by true 3D layout; ``knn/gt/{category}.parquet``); still 2D
  supervision (the neighbours' own annotated 2.5D items), weight ``w(d)`` of their ray distance. Its rows are the
  ``2d-knn`` table's (flips and relabellings included), so the three supervisions train on the same anchors.
- ``3d``: the anchors of the ``2d-knn`` table, each with ``n_views`` virtual views of its *true* 3D keypoints
  (the world's ``joints_3d`` and ``obj_kps_3d`` in the body frame, relabelled and mirrored like the anchor row:
  :func:`anchor_layouts`), seen from the annotated camera centres of random train items (the camera distribution
  of the train annotations, :func:`hoi.flow.stage.virtual_view_data`) and turned into 2.5D items by
  :func:`hoi.geometry.points_to_25d`; weight 1 (distance 0).

Two oracles of the synthetic world, for the prior diagnosis (they tell annotation error and recognition error from
learning error), each a flow setting:

- ``annotations: oracle`` (:func:`hoi.tables.truth.true_items`): the train items are the frames' true 2.5D items
  (the true camera centre, intrinsics and body and object poses) instead of the annotated ones (the assumed 55°
  field of view, the refitted body, the object pose from clicks); the same frames are kept, and the KNN grouping
  of the flow (``knn/oracle/{category}.parquet``) is built on the true items too.
- ``condition: archetype`` (:func:`hoi.tables.truth.archetype_labels`): the flow is conditioned on the true
  archetype (and whether the item is mirrored) instead of the image.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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


def anchor_layouts(
    layouts: np.ndarray, kind: Sequence[str], keypoint_names: Sequence[str], permutations=None
) -> np.ndarray:
    """The true 3D keypoints of KNN-table rows, relabelled / mirrored as the row's ``kind`` says.

    A row of kind ``perm{g}`` is the frame relabelled by permutation ``g``, ``flip`` its mirror image (see
    :mod:`hoi.knn.augment`): the same transforms apply to 3D points (``X'_k = M X_sigma(k)``), so the virtual views
    of the transformed layout are the transformed virtual views.

    Args:
        layouts: ``(N, n, 3)`` the true keypoints of each row's source frame.
        kind: ``(N,)`` the rows' kinds (``orig``, ``perm{g}``, ``flip``, ``flip+perm{g}``).
        keypoint_names: ``(n,)`` names; permutations: as given to :func:`hoi.knn.augment.augment` for the table.
    """
    from hoi.knn.augment import augment

    L = np.asarray(layouts, dtype=np.float64)
    kind = np.asarray(kind).astype(str)
    if L.ndim != 3 or L.shape[0] != len(kind):
        raise ValueError(f"layouts must be (N={len(kind)}, n, 3), got {L.shape}")
    # points as pseudo-items: a zero camera row, which permutations keep and the mirror leaves at zero
    pseudo = np.concatenate([L, np.zeros((len(L), 1, 3))], 1)
    aug, src, kinds = augment(pseudo, keypoint_names, permutations, flip=bool(np.char.startswith(kind, "flip").any()))
    lookup = {(str(k), int(s)): i for i, (k, s) in enumerate(zip(kinds, src))}
    missing = sorted({k for k in kind if (k, 0) not in lookup})
    if missing:
        raise ValueError(
            f"KNN rows of kinds {missing} cannot be rebuilt from the permutations given "
            f"(known kinds: {sorted(set(kinds.tolist()))})"
        )
    rows = np.array([lookup[(k, i)] for i, k in enumerate(kind)])
    return aug[rows, :-1]


def virtual_views(layouts: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """2.5D items of each layout seen from each of its camera centres.

    Args:
        layouts: ``(N, n, 3)`` 3D keypoints (body frame); centres: ``(N, V, 3)`` camera centres.
    Returns:
        ``(N, V, n + 1, 3)`` float32 (:func:`hoi.geometry.points_to_25d`: unit rays towards the points, then the
        centre).
    """
    import torch

    from hoi.geometry import points_to_25d

    L = torch.as_tensor(np.asarray(layouts, dtype=np.float64))
    C = torch.as_tensor(np.asarray(centres, dtype=np.float64))
    if L.ndim != 3 or C.ndim != 3 or C.shape[0] != L.shape[0] or C.shape[-1] != 3:
        raise ValueError(f"layouts (N, n, 3) and centres (N, V, 3) expected, got {tuple(L.shape)}, {tuple(C.shape)}")
    items = points_to_25d(L[:, None].expand(-1, C.shape[1], -1, -1), C)
    return items.numpy().astype(np.float32)


# ---------------------------------------------------------------------------- the DAG's view (no Snakemake import)
def variant_settings(config: dict, category: str, variant: str | None = None) -> dict:
    """A flow job's settings: ``flow.defaults``, the category's ``per_category`` entry, then (for
    ``flow/{variant}/{category}.pt``) the overrides of ``flow.variants.<variant>``. ValueError for an unknown
    variant or supervision."""
    from hoi.config import deep_merge, stage_settings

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
