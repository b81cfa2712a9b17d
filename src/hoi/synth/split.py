"""Video lists: the synthetic world's videos and their 4:1 train/test split, or a user's manifest of real videos."""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hoi.seeding import rng

SPLITS = ("train", "test")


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


@dataclass
class Manifest:
    """Real videos: ``category -> {video: split}`` and their file paths."""

    splits: dict[str, dict[str, str]] = field(default_factory=dict)
    paths: dict[tuple[str, str], str] = field(default_factory=dict)

    def __getitem__(self, category: str) -> dict[str, str]:
        return self.splits.get(category, {})

    def path(self, category: str, video: str) -> str:
        return self.paths[(category, video)]


def read_manifest(path: str | os.PathLike, categories) -> Manifest:
    """Read a CSV manifest with columns ``category,video,path,split`` (relative paths are relative to the CSV)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"manifest not found: {path}")
    m = Manifest()
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = {"category", "video", "path", "split"} - set(reader.fieldnames or [])
        if missing:
            raise ValueError(f"{path}: manifest lacks columns {sorted(missing)}")
        for line, row in enumerate(reader, start=2):
            cat, vid, split = row["category"].strip(), row["video"].strip(), row["split"].strip()
            if cat not in categories:
                continue
            if split not in SPLITS:
                raise ValueError(f"{path}:{line}: split must be one of {SPLITS}, got {split!r}")
            if vid in m.splits.get(cat, {}):
                raise ValueError(f"{path}:{line}: duplicate video {cat}/{vid}")
            p = Path(row["path"].strip())
            m.splits.setdefault(cat, {})[vid] = split
            m.paths[(cat, vid)] = str(p if p.is_absolute() else (path.parent / p))
    return m
