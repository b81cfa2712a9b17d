"""The synthetic world's videos and their 4:1 train/test split by video."""

from __future__ import annotations

from collections.abc import Mapping

from hoi.seeding import rng


def synthetic_videos(counts: Mapping[str, int], seed: int, category: str) -> dict[str, str]:
    """``{video_id: split}`` for a category: ``counts = {"train": n, "test": m}`` videos, split by video.

    Ids are ``v000 .. v{n+m-1}``; which ids are test is a seeded permutation, so it is stable across runs and
    independent of other categories.
    """
    n_train, n_test = int(counts["train"]), int(counts["test"])
    if n_train < 1 or n_test < 1:
        raise ValueError(f"{category}: need at least one train and one test video, got {n_train} and {n_test}")
    n = n_train + n_test
    order = rng(seed, "split", category).permutation(n)
    test = set(order[:n_test].tolist())
    return {f"v{i:03d}": ("test" if i in test else "train") for i in range(n)}
