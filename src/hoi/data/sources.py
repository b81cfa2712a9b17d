"""The dataset of a run, chosen once by ``config.data.source`` (the workflow's one choice of producer): its checks
and the videos each category has, with their splits (:func:`run_dataset`: the run's manifest). A producer's
files lie under the results root as :data:`PRODUCED` says; the producer's rule declares the same paths as outputs.

- ``synthetic``: the world the pipeline renders (:func:`hoi.synth.split.world_videos`: the ordinary split and the
  unseen-interaction probe's test videos, if any).
- ``manifest``: your videos, listed in a manifest (:func:`hoi.tables.read_manifest`).
- ``behave``: the BEHAVE release, one video per Kinect view of a sequence (:func:`hoi.data.behave.behave_videos`).
- ``wildhoi``: the WildHOI release, one video per track (:func:`hoi.data.wildhoi_layout.wildhoi_videos`).
"""

from __future__ import annotations

from pathlib import Path

from hoi.config import world_settings
from hoi.data.behave import BEHAVE_OBJECTS, behave_videos
from hoi.data.wildhoi_layout import wildhoi_frames_folder, wildhoi_videos
from hoi.objects import CATEGORIES as TEMPLATE_CATEGORIES
from hoi.synth.split import world_videos
from hoi.tables.manifest import Manifest, VideoEntry, read_manifest
from hoi.tables.manifest import train_subset as train_subset  # the sources' API too

SOURCES = ("synthetic", "manifest", "behave", "wildhoi")
#: the config key each source reads its data from (None: nothing outside the run)
ROOT_KEYS = {"synthetic": None, "manifest": "manifest", "behave": "behave_root", "wildhoi": "wildhoi_root"}
#: where a producer writes under the results root ({c} category, {v} video, {s} split): the video file (None: the
#: release's own frame folders), the detections table and the truth table (without {s}: the test videos' only)
PRODUCED = {
    "synthetic": ("world/{c}/videos/{v}.mp4", "world/{c}/{s}.detections.parquet", "world/{c}/{s}.truth.parquet"),
    "behave": ("behave/{c}/frames/{v}.frames.csv", "behave/{c}/{s}.detections.parquet", "behave/{c}/{s}.truth.parquet"),
    "wildhoi": (None, "wildhoi/{c}/{s}.detections.parquet", "wildhoi/{c}/test.truth.parquet"),
}
#: the folder a producer writes a category's videos to in one job (a frames job's input); absent: the video's file
VIDEO_FOLDERS = {"synthetic": "world/{c}/videos", "behave": "behave/{c}/frames"}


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
        return world_videos(world_settings(config, category), config["seed"], category)
    if source == "behave":
        return behave_videos(config["data"]["behave_root"], category)
    if source == "wildhoi":
        return wildhoi_videos(config["data"]["wildhoi_root"], category)
    raise ValueError(f"source_videos: a {source!r} dataset lists its videos itself (hoi.tables.read_manifest)")


def run_dataset(config: dict, results: str | Path) -> Manifest:
    """The run's dataset as a manifest: a user's manifest as given, else one entry per video of each category
    (:func:`source_videos`) at the paths :data:`PRODUCED` gives under ``results``. Call :func:`check_source` first."""
    source, categories = config["data"]["source"], list(config["categories"])
    if source == "manifest":
        return read_manifest(config["data"]["manifest"], categories)
    video_file, detections, truth = PRODUCED[source]
    root = Path(results)

    def entry(category: str, video: str, split: str) -> VideoEntry:
        if video_file is None:  # a WildHOI track's folder of frame images, where the release has them
            images = wildhoi_frames_folder(config["data"]["wildhoi_root"], category, video)
            path = images if Path(images).is_dir() else ""
        else:
            path = str(root / video_file.format(c=category, v=video))
        own_truth = "{s}" in truth or split == "test"
        return VideoEntry(
            category,
            video,
            path,
            split,
            str(root / detections.format(c=category, s=split)),
            str(root / truth.format(c=category, s=split)) if own_truth else None,
        )

    return Manifest({c: {v: entry(c, v, s) for v, s in source_videos(config, c).items()} for c in categories})
