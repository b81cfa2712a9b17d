"""The dataset of a run, chosen once by ``config.data.source`` (the workflow's one choice of producer): its checks
and the videos each category has, with their splits. Where a producer's files lie under the results root is the
workflow's (``workflow/rules/common.smk``); which videos exist and how they split is decided here.

- ``synthetic``: the world the pipeline renders (:func:`hoi.synth.split.synthetic_videos`).
- ``manifest``: your videos, listed in a manifest (:func:`hoi.tables.read_manifest`).
- ``behave``: the BEHAVE release, one video per Kinect view of a sequence (:func:`hoi.data.behave.behave_videos`).
- ``wildhoi``: the WildHOI release, one video per track (:func:`hoi.data.wildhoi.wildhoi_videos`).
"""

from __future__ import annotations

from hoi.config import world_settings
from hoi.data.behave import BEHAVE_OBJECTS, behave_videos
from hoi.data.wildhoi import wildhoi_videos
from hoi.objects import CATEGORIES as TEMPLATE_CATEGORIES
from hoi.seeding import rng
from hoi.synth.split import synthetic_videos

SOURCES = ("synthetic", "manifest", "behave", "wildhoi")
#: the config key each source reads its data from (None: nothing outside the run)
ROOT_KEYS = {"synthetic": None, "manifest": "manifest", "behave": "behave_root", "wildhoi": "wildhoi_root"}


def check_source(config: dict) -> str:
    """The run's source after checking it against the categories: ValueError for an unknown source, a source
    without its path (``data.manifest``, ``data.behave_root``, ``data.wildhoi_root``), a category without a
    packaged template (outside BEHAVE) or one that BEHAVE does not have."""
    source, categories = config["data"]["source"], list(config["categories"])
    if source not in SOURCES:
        raise ValueError(f"config: data.source must be one of {list(SOURCES)}, got {source!r}")
    key = ROOT_KEYS[source]
    if key is not None and not config["data"].get(key):
        raise ValueError(f"config: data.source is {source!r} but data.{key} is not set")
    if source != "behave" and (unknown := [c for c in categories if c not in TEMPLATE_CATEGORIES]):
        raise ValueError(
            f"config: categories {unknown} have no packaged template (hoi.objects: {list(TEMPLATE_CATEGORIES)}); "
            "BEHAVE's objects need data.source: behave"
        )
    if source == "behave" and (other := [c for c in categories if c not in BEHAVE_OBJECTS]):
        raise ValueError(f"config: data.source 'behave' has no object {other}; its objects: {list(BEHAVE_OBJECTS)}")
    return source


def source_videos(config: dict, category: str) -> dict[str, str]:
    """``{video: split}`` of a category for the synthetic world and the two releases (a manifest lists its own)."""
    source = config["data"]["source"]
    if source == "synthetic":
        return synthetic_videos(world_settings(config, category)["videos"], config["seed"], category)
    if source == "behave":
        return behave_videos(config["data"]["behave_root"], category)
    if source == "wildhoi":
        return wildhoi_videos(config["data"]["wildhoi_root"], category)
    raise ValueError(f"source_videos: a {source!r} dataset lists its videos itself (hoi.tables.read_manifest)")


def train_subset(train: list[str], n: int, seed: int, category: str) -> list[str]:
    """The data-scale ablation's ``n`` train videos of a category: the first ``n`` of a seeded order of ``train``
    (nested: a larger subset holds every smaller one), sorted. ValueError when the category has fewer."""
    if n > len(train):
        raise ValueError(
            f"data scale: {category} has {len(train)} train videos, fewer than the {n} asked for "
            "(render more: world.per_category.<category>.videos.train, as config/data_scale.yaml does)"
        )
    order = rng(seed, "data-scale", category).permutation(len(train))
    return sorted(train[int(i)] for i in order[:n])
