"""A KNN job's settings, torch-free (the workflow parses them): the oracle groupings' variants and what a job reads.

The default grouping is ``knn/{category}.parquet`` (the ``knn`` config section with the category's overrides); the
oracle groupings, ``knn/{variant}/{category}.parquet``, override it with :data:`VARIANTS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hoi.config import stage_settings

#: the oracle groupings (synthetic world only): ``gt`` (the ``2d-gt`` flow supervision: each frame's neighbours are
#: the frames of the same archetype in other videos, nearest by true 3D layout) and ``oracle`` (the prior diagnosis:
#: the paper's grouping of the frames' true 2.5D items instead of the annotated ones)
VARIANTS: dict[str, dict[str, str]] = {"gt": {"mode": "gt"}, "oracle": {"annotations": "oracle"}}


def knn_settings(config: Mapping[str, Any], category: str, variant: str | None = None) -> dict:
    """A KNN job's settings: the ``knn`` section with the category's overrides, then a variant's (:data:`VARIANTS`).
    ValueError for an unknown variant."""
    settings = stage_settings(config, "knn", category)
    if variant is None:
        return settings
    if variant not in VARIANTS:
        raise ValueError(f"unknown knn variant {variant!r}; choose one of {list(VARIANTS)}")
    return {**settings, **VARIANTS[variant]}


def knn_needs(settings: Mapping[str, Any]) -> dict[str, bool]:
    """What a KNN job must read besides the train videos' annotations and frames: ``truth``, the train videos'
    truth, for the ``gt`` mode and the true items (``annotations: oracle``). Any other grouping reads it where the
    dataset has it, for its purity figures."""
    return {"truth": settings.get("mode") == "gt" or settings.get("annotations", "annotated") == "oracle"}
