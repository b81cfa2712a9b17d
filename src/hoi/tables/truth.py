"""The truth table (schema ``truth``, version 1): the true body, camera and object of each source frame, where a
source has them (the synthetic world; a release's test annotations). The metrics read it, and the synthetic-only
oracles of the prior diagnosis (the true layout, the true archetype); no model-building job reads a test video's
truth.

One row per source frame; frames of reference as in ``docs/conventions.md`` (body frame, ``X_cam = cam_R @ X +
cam_T``, object ``X = obj_scale * V @ obj_R.T + obj_t``).

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
video, frame_id        str, int            the frame
timestamp              float               seconds
split                  str                 ``train`` or ``test``
interacting            bool                the person holds or uses the object in this frame
contact                bool                ... and touches it
archetype              str                 the synthetic interaction archetype ("" for real data)
betas, body_pose       (nb,), (21, 3)      the true body
cam_R, cam_T, K        (3, 3), (3,), (4,)  the true camera (``K = fx, fy, cx, cy``)
obj_R, obj_t           (3, 3), (3,)        the object relative to the body
obj_scale              float               the object's scale against its template
obj_articulation       (A,)                the template's articulation parameters (sorted names; ``[0]`` if none)
joints_3d              (22, 3)             the 22 body joints, body frame
obj_kps_3d             (K, 3)              the object keypoints, body frame
kps_2d                 (22 + K, 2)         their projections, pixels
width, height          int                 image size
visible_object_px      int                 the object's visible pixels
=====================  ==================  =====================================================================

The readers of the oracles take the truth tables as ``{video: path}``: :func:`true_layouts` and :func:`truth_labels`
give the given frames' true layouts and archetypes (in the frames' order; their true 2.5D items are
:func:`hoi.items.views.true_items`, which needs torch),
:func:`truth_archetypes` the archetype vocabulary; :func:`archetype_labels` maps archetype names to the labels of
the true-archetype condition.

The synthetic world's test table names, in its metadata, the archetypes no train video shows (``unseen_archetypes``,
the unseen-interaction probe's; empty or absent otherwise, :func:`unseen_archetypes`): :func:`unseen_interaction`
flags their frames.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from hoi.io import table_metadata
from hoi.tables.select import gather_rows

SCHEMA, VERSION = "truth", 1


def true_layouts(
    truth: Mapping[str, str | os.PathLike], video: Sequence[str], frame_id: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """The true 3D keypoints ``(N, 22 + K, 3)`` (body frame: ``joints_3d`` then ``obj_kps_3d``) and the true camera
    centres ``(N, 3)`` (``-cam_R^T cam_T``) of the given frames, from the truth tables ``{video: path}``."""
    rows = gather_rows(truth, SCHEMA, video, frame_id, ["joints_3d", "obj_kps_3d", "cam_R", "cam_T"])
    L = np.concatenate([rows["joints_3d"], rows["obj_kps_3d"]], 1)
    C = -np.einsum("nji,nj->ni", rows["cam_R"], rows["cam_T"])
    return L, C


def truth_labels(truth: Mapping, video: np.ndarray, frame_id: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Archetype ``(N,)`` and true 3D layout ``(N, n, 3)`` of the given frames, from the truth tables
    ``{video: path}``."""
    rows = gather_rows(truth, SCHEMA, video, frame_id, ["archetype", "joints_3d", "obj_kps_3d"])
    return np.asarray(rows["archetype"]).astype(str), np.concatenate([rows["joints_3d"], rows["obj_kps_3d"]], 1)


def truth_archetypes(truth: Mapping[str, str | os.PathLike]) -> list[str]:
    """The archetype vocabulary of the synthetic world's truth tables (their ``archetypes`` metadata, the world's
    archetype list in file order); ValueError when the tables do not have one or disagree."""
    names = {tuple(table_metadata(p).get("archetypes") or ()) for p in dict.fromkeys(map(os.fspath, truth.values()))}
    if len(names) != 1 or not next(iter(names)):
        raise ValueError(
            f"the archetype condition needs truth tables with one archetype list in their metadata, got {sorted(names)}"
        )
    return list(next(iter(names)))


def archetype_labels(names: Sequence[str], archetypes: Sequence[str], mirrored: Sequence[bool]) -> np.ndarray:
    """The ``archetype`` condition: ``2 a + mirrored`` ``(N,)`` int64, ``a`` the index of the archetype's name in
    ``names`` (:func:`truth_archetypes`). A mirrored item shows the mirror image of its interaction, so it is its own
    class. ValueError for a name not in ``names``."""
    index = {n: i for i, n in enumerate(names)}
    bad = sorted({str(a) for a in archetypes if str(a) not in index})
    if bad:
        raise ValueError(f"archetypes {bad} are not among the truth's {list(names)}")
    return np.array([2 * index[str(a)] + int(bool(m)) for a, m in zip(archetypes, mirrored)], dtype=np.int64)


def unseen_archetypes(truth: Mapping[str, str | os.PathLike]) -> list[str]:
    """The archetypes no train video shows, as the truth tables ``{video: path}`` name them in their
    ``unseen_archetypes`` metadata (the unseen-interaction probe's held-out archetypes), sorted; empty without."""
    names: set[str] = set()
    for p in dict.fromkeys(map(os.fspath, truth.values())):
        names |= {str(a) for a in table_metadata(p).get("unseen_archetypes") or ()}
    return sorted(names)


def unseen_interaction(
    truth: Mapping[str, str | os.PathLike], video: Sequence[str], frame_id: Sequence[int]
) -> np.ndarray:
    """``(N,)`` bool: whether each given frame shows an archetype that no train video shows (its ``archetype`` is
    in its truth table's ``unseen_archetypes`` metadata: the unseen-interaction probe's frames). A table without
    that metadata (written before the probe existed, or real data, whose archetype is "") flags nothing."""
    unseen = {p: set(unseen_archetypes({"": p})) for p in dict.fromkeys(map(os.fspath, truth.values()))}
    if not any(unseen.values()) or not len(video):
        return np.zeros(len(video), dtype=bool)
    archetype = np.asarray(gather_rows(truth, SCHEMA, video, frame_id, ["archetype"])["archetype"]).astype(str)
    held = [unseen[os.fspath(truth[str(v)])] for v in video]
    return np.array([a != "" and a in h for a, h in zip(archetype, held)], dtype=bool)
