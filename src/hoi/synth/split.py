"""The synthetic world's videos and their 4:1 train/test split by video, and the unseen-interaction probe's extra
test videos (``world.unseen_archetype``: docs/evidence.md, "Unseen interactions")."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from importlib import resources

import yaml

from hoi.seeding import rng

#: the fewest archetypes a category needs for the probe to hold one out of every train video (cello and violin
#: have 2: holding one out would leave a single interaction to learn from)
UNSEEN_MIN_ARCHETYPES = 3


def synthetic_videos(counts: Mapping[str, int], seed: int, category: str, unseen: int = 0) -> dict[str, str]:
    """``{video_id: split}`` for a category: ``counts = {"train": n, "test": m}`` videos, split by video, and
    ``unseen`` more test videos (the probe's, :func:`probe_videos`).

    Ids are ``v000 .. v{n+m-1}``; which ids are test is a seeded permutation, so it is stable across runs and
    independent of other categories. The probe's videos continue the ids, ``v{n+m} ..``, all test, so the ordinary
    split is the same with and without them.
    """
    n_train, n_test = int(counts["train"]), int(counts["test"])
    if n_train < 1 or n_test < 1:
        raise ValueError(f"{category}: need at least one train and one test video, got {n_train} and {n_test}")
    if int(unseen) < 0:
        raise ValueError(f"{category}: unseen-interaction videos must be >= 0, got {unseen}")
    n = n_train + n_test
    order = rng(seed, "split", category).permutation(n)
    test = set(order[:n_test].tolist())
    split = {f"v{i:03d}": ("test" if i in test else "train") for i in range(n)}
    split.update({f"v{i:03d}": "test" for i in range(n, n + int(unseen))})
    return split


@cache
def archetype_count(category: str) -> int:
    """How many packaged archetypes ``category`` has (0: none, e.g. a BEHAVE object), read from its file alone
    (the rule files call this when they parse: :mod:`hoi.synth.archetypes` would pay for torch)."""
    res = resources.files("hoi.synth").joinpath("archetypes", f"{category}.yaml")
    if not res.is_file():
        return 0
    return len((yaml.safe_load(res.read_text()) or {}).get("archetypes") or [])


def unseen_count(settings: Mapping, category: str) -> int:
    """The probe's test videos of ``category`` under its world ``settings``: ``unseen_archetype.videos`` where the
    category has at least :data:`UNSEEN_MIN_ARCHETYPES` archetypes, else 0 (the category is as without the probe)."""
    n = int((settings.get("unseen_archetype") or {}).get("videos", 0))
    if n < 0:
        raise ValueError(f"{category}: world.unseen_archetype.videos must be >= 0, got {n}")
    return n if n and archetype_count(category) >= UNSEEN_MIN_ARCHETYPES else 0


def world_videos(settings: Mapping, seed: int, category: str) -> dict[str, str]:
    """``{video: split}`` of a category of the world: the ordinary split (:func:`synthetic_videos`) and the probe's
    test videos after it."""
    return synthetic_videos(settings["videos"], seed, category, unseen_count(settings, category))


def probe_videos(settings: Mapping, category: str) -> list[str]:
    """The ids of the probe's test videos of ``category`` (empty without the probe): after the ordinary ids."""
    n = int(settings["videos"]["train"]) + int(settings["videos"]["test"])
    return [f"v{i:03d}" for i in range(n, n + unseen_count(settings, category))]


def world_job_settings(settings: Mapping, category: str) -> dict:
    """The world job's settings: ``settings`` without ``unseen_archetype`` where it changes nothing of the category
    (off, or too few archetypes), so that a world rendered before the setting existed is not rendered again."""
    out = dict(settings)
    if not unseen_count(settings, category):
        out.pop("unseen_archetype", None)
    return out
