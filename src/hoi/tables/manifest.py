"""The manifest: the list of a dataset's videos, the one file that says what a run reads.

A CSV with one row per video and the columns

==========  ========  =======================================================================================
column      required  meaning
==========  ========  =======================================================================================
category    yes       the object category (a name of ``hoi.objects``; rows of other categories are ignored)
video       yes       the video's id, unique within its category (letters, digits, ``_ - .``)
path        yes       the video file (anything OpenCV decodes)
split       yes       ``train`` or ``test`` (split by video: a video's frames are all train or all test)
detections  no        its detections table (:mod:`hoi.tables.detections`); several videos may share one file
truth       no        its truth table (:mod:`hoi.tables.truth`), for the metrics; may be shared likewise
fx, fy,     no        the video's intrinsics in pixels (all four; ``cx, cy`` with the top-left pixel's centre
cx, cy                at ``(0.5, 0.5)``, docs/conventions.md), for the annotation camera
fov_deg     no        or its horizontal field of view in degrees (square pixels, the principal point at the
                      image centre)
==========  ========  =======================================================================================

A video without intrinsics or a field of view (the columns absent, or its cells empty) gets the annotation camera
of the config (``annotate.defaults.fov_deg``), as before; :meth:`Manifest.cameras` gives the videos' own, which
the annotation and the loop use (:func:`hoi.geometry.camera.annotation_intrinsics`). Relative paths are relative
to the manifest's folder. The synthetic world writes one (``world/manifest.csv``); a
user writes one for their own videos; the WildHOI converter writes one for the release.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hoi.io import atomic_path
from hoi.seeding import rng

SPLITS = ("train", "test")
COLUMNS = ("category", "video", "path", "split", "detections", "truth")
REQUIRED = COLUMNS[:4]
#: the optional camera columns: the intrinsics (all four) or a horizontal field of view
INTRINSICS, FOV = ("fx", "fy", "cx", "cy"), "fov_deg"
CAMERA_COLUMNS = (*INTRINSICS, FOV)
_VIDEO_ID = re.compile(r"[A-Za-z0-9_\-\.]+")


@dataclass(frozen=True)
class VideoEntry:
    """One video of a manifest (absolute paths; ``detections`` / ``truth`` None when not given)."""

    category: str
    video: str
    path: str
    split: str
    detections: str | None = None
    truth: str | None = None
    intrinsics: tuple[float, float, float, float] | None = None  # (fx, fy, cx, cy) pixels
    fov_deg: float | None = None  # horizontal field of view (where no intrinsics are given)

    @property
    def camera(self) -> dict[str, float] | None:
        """The video's own annotation camera, ``{"fx", "fy", "cx", "cy"}`` or ``{"fov_deg"}``, or None (the
        config's field of view): what :func:`hoi.geometry.camera.annotation_intrinsics` takes."""
        if self.intrinsics is not None:
            return dict(zip(INTRINSICS, (float(x) for x in self.intrinsics)))
        return None if self.fov_deg is None else {FOV: float(self.fov_deg)}


@dataclass
class Manifest:
    """A dataset's videos, by category, in file order."""

    entries: dict[str, dict[str, VideoEntry]] = field(default_factory=dict)

    def __getitem__(self, category: str) -> dict[str, str]:
        """``{video: split}`` of a category (empty when the manifest has none of it)."""
        return {v: e.split for v, e in self.entries.get(category, {}).items()}

    def entry(self, category: str, video: str) -> VideoEntry:
        return self.entries[category][video]

    def path(self, category: str, video: str) -> str:
        return self.entries[category][video].path

    def videos(self, category: str, split: str | None = None) -> list[str]:
        """Video ids of a category (optionally of one split), in manifest order."""
        return [v for v, e in self.entries.get(category, {}).items() if split is None or e.split == split]

    def splits(self, category: str) -> list[str]:
        """The split of each of the category's videos, in the order of :meth:`videos`."""
        return [e.split for e in self.entries.get(category, {}).values()]

    def has_videos(self, category: str) -> bool:
        """Whether every video of the category has a video file or folder (frames, crops and figures can be
        made; the WildHOI release without its frame images has none)."""
        return all(e.path for e in self.entries.get(category, {}).values())

    def has_detections(self, category: str, videos: Iterable[str] | None = None) -> bool:
        """Whether the category has videos (all of them, or ``videos``) and each has a detections table."""
        vids = self.videos(category) if videos is None else list(videos)
        return bool(vids) and all(self.entry(category, v).detections for v in vids)

    def has_truth(self, category: str, videos: Iterable[str] | None = None) -> bool:
        """Whether the videos (default: the test videos) exist and each has a truth table."""
        vids = self.videos(category, "test") if videos is None else list(videos)
        return bool(vids) and all(self.entry(category, v).truth for v in vids)

    def detections(self, category: str, videos: Iterable[str]) -> list[str]:
        """The detections tables of the videos, one per video (repeated where videos share a file)."""
        return [self.entry(category, v).detections for v in videos]

    def cameras(self, category: str) -> dict[str, dict]:
        """The stages' settings of the category's per-video cameras: ``{"cameras": {video: camera}}`` for the videos
        with intrinsics or a field of view in the manifest (:attr:`VideoEntry.camera`), ``{}`` where none has one
        (the settings, and so the jobs' parameters, stay as they were)."""
        own = {v: e.camera for v, e in self.entries.get(category, {}).items() if e.camera is not None}
        return {"cameras": own} if own else {}

    def truth(self, category: str, videos: Iterable[str], why: str) -> list[str]:
        """The truth tables of the videos, one per video; ValueError naming ``why`` (what needs them) and the
        first videos without one."""
        entries = [self.entry(category, v) for v in videos]
        if missing := [e.video for e in entries if not e.truth]:
            raise ValueError(f"config: {why} needs truth tables, and {category} videos {missing[:5]} have none")
        return [e.truth for e in entries]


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


def read_manifest(path: str | os.PathLike, categories: Iterable[str]) -> Manifest:
    """Read a manifest CSV (module docstring), keeping the rows of ``categories``.

    Raises:
        FileNotFoundError: no such file.
        ValueError: a missing column, a bad split or video id, a duplicate video, an empty path, or a bad camera
            (some of ``fx, fy, cx, cy`` without the others, both intrinsics and a field of view, a value that is
            not a finite positive number, a field of view outside (0, 180) degrees); the message names the file
            and the line.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"manifest not found: {path}")
    categories = set(categories)
    m = Manifest()
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = set(REQUIRED) - set(reader.fieldnames or [])
        if missing:
            raise ValueError(f"{path}: manifest lacks columns {sorted(missing)}")
        for line, row in enumerate(reader, start=2):
            cat, vid, split = (str(row[k] or "").strip() for k in ("category", "video", "split"))
            if cat not in categories:
                continue
            if split not in SPLITS:
                raise ValueError(f"{path}:{line}: split must be one of {SPLITS}, got {split!r}")
            if not _VIDEO_ID.fullmatch(vid):
                raise ValueError(f"{path}:{line}: video id {vid!r} must be letters, digits, '_', '-' or '.'")
            if vid in m.entries.get(cat, {}):
                raise ValueError(f"{path}:{line}: duplicate video {cat}/{vid}")

            def resolve(key: str, required: bool) -> str | None:
                value = str(row.get(key) or "").strip()
                if not value:
                    if required:
                        raise ValueError(f"{path}:{line}: {cat}/{vid} has an empty {key!r}")
                    return None
                p = Path(value)
                return str(p if p.is_absolute() else (path.parent / p))

            intrinsics, fov = _camera(row, f"{path}:{line}: {cat}/{vid}")
            m.entries.setdefault(cat, {})[vid] = VideoEntry(
                cat,
                vid,
                resolve("path", True),
                split,
                resolve("detections", False),
                resolve("truth", False),
                intrinsics,
                fov,
            )
    return m


def _camera(row: Mapping, where: str) -> tuple[tuple[float, float, float, float] | None, float | None]:
    """A manifest row's camera cells -> ``(intrinsics or None, fov_deg or None)``, checked (:func:`read_manifest`)."""
    cells = {k: str(row.get(k) or "").strip() for k in CAMERA_COLUMNS}
    values = {}
    for k, text in cells.items():
        if not text:
            continue
        try:
            values[k] = float(text)
        except ValueError:
            raise ValueError(f"{where}: {k} must be a number, got {text!r}") from None
        if not math.isfinite(values[k]) or values[k] <= 0:
            raise ValueError(f"{where}: {k} must be a finite positive number, got {text!r}")
    given = [k for k in INTRINSICS if k in values]
    if given and len(given) != len(INTRINSICS):
        missing = [k for k in INTRINSICS if k not in values]
        raise ValueError(f"{where}: intrinsics need all of fx, fy, cx, cy (pixels); {given} without {missing}")
    if given and FOV in values:
        raise ValueError(f"{where}: give intrinsics (fx, fy, cx, cy) or fov_deg, not both")
    if FOV in values and not values[FOV] < 180:
        raise ValueError(f"{where}: fov_deg must be between 0 and 180 degrees, got {cells[FOV]!r}")
    intrinsics = tuple(values[k] for k in INTRINSICS) if given else None
    return intrinsics, values.get(FOV)


def write_manifest(path: str | os.PathLike, entries: Iterable[VideoEntry | Mapping]) -> None:
    """Write a manifest CSV atomically, paths relative to its folder where they lie under it."""
    path = Path(path)
    base = path.parent.resolve()

    def rel(p) -> str:
        if p is None:
            return ""
        p = Path(p).resolve()
        return str(p.relative_to(base)) if p.is_relative_to(base) else str(p)

    entries = [e if isinstance(e, VideoEntry) else VideoEntry(**e) for e in entries]
    cameras = any(e.camera is not None for e in entries)  # the camera columns only where a video has one

    def camera(e: VideoEntry) -> list[str]:
        if not cameras:
            return []
        fov = "" if e.fov_deg is None else repr(float(e.fov_deg))
        return [repr(float(x)) for x in e.intrinsics] + [""] if e.intrinsics is not None else ["", "", "", "", fov]

    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS + (CAMERA_COLUMNS if cameras else ()))
        for e in entries:
            w.writerow([e.category, e.video, rel(e.path), e.split, rel(e.detections), rel(e.truth), *camera(e)])


def merge_manifests(paths: Iterable[str | os.PathLike], categories: Iterable[str], out: str | os.PathLike) -> int:
    """One manifest of the videos of several (each category's), written to ``out`` with paths relative to it;
    returns the number of videos."""
    categories = list(categories)
    entries = [e for path in paths for c in read_manifest(path, categories).entries.values() for e in c.values()]
    write_manifest(out, entries)
    return len(entries)
