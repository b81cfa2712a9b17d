"""The human-in-the-loop object annotation's tables (``loop/{category}/...``), written by the loop stage
(:mod:`hoi.loop.stage`) and by the annotator interface (a simulated person, :mod:`hoi.synth.annotator`, or a
Label Studio export, :mod:`hoi.review`), and read by them and by the loop's merge into detections tables.

**Inputs** (schema ``loop_inputs``): a split's frames as a user's detector gives them, and nothing more:
``video``, ``frame_id``, ``person_box``, ``object_box``, ``person_mask``, ``object_mask``, ``keypoints``,
``keypoint_conf`` (:mod:`hoi.tables.detections`). No object estimate, no correspondence map and no clicks: the
loop learns only from the clicks it asks for.

**Tasks** (schema ``loop_tasks``): what a round asks people to do.

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
video, frame_id        str, int            the frame
kind                   str                 ``click`` (click the object's part outlines) or ``review`` (is the
                                           model's pose right? correct it where not)
score                  float               the model's confidence (NaN for ``click``)
R, t                   (3, 3), (3,)        the model's camera-frame pose under review (NaN for ``click``)
K                      (4,)                the annotation camera the pose is drawn with (NaN for ``click``)
clicks                 (C, 3) float        the model's proposed clicks ``[u, v, part]`` (padded ``nan, nan, -1``)
=====================  ==================  =====================================================================

**Answers** (schema ``loop_answers``): ``video``, ``frame_id``, ``kind`` (as the task), ``verdict`` (``correct``,
``wrong``, or ``""`` for a click task), ``clicks`` ``(C, 3)`` (the person's clicks: a click task's, a wrong
frame's correction; padding elsewhere) and ``annotator`` (str).

**Labels** (schema ``loop_labels``): the train frames with a pose solved from people's clicks: ``video``,
``frame_id``, ``R``, ``t`` (camera frame), ``residual_px``, ``round`` (when clicked), ``clicks``.

**Predictions** (schema ``loop_pred``, one table per split): the model's output on every frame: ``video``,
``frame_id``, ``split``, ``R``, ``t``, ``score``, ``iou``, ``inlier_share``, ``clicks``, ``correspondence``
(:mod:`hoi.tables.correspondence` bytes, ``b""`` where none), and ``accepted`` (the round at which a reviewer
accepted the frame's pose, which the predictions then keep; ``-1`` where none).

Every table's metadata holds the ``category`` and the ``round``.
"""

from __future__ import annotations

from hoi.io import read_table, write_table

VERSION = 1
INPUTS, TASKS, ANSWERS, LABELS, PREDICTIONS = "loop_inputs", "loop_tasks", "loop_answers", "loop_labels", "loop_pred"

#: the detections columns the loop's inputs keep
INPUT_COLUMNS = (
    *("video", "frame_id", "person_box", "object_box", "person_mask", "object_mask"),
    *("keypoints", "keypoint_conf"),
)
TASK_KINDS = ("click", "review")
VERDICTS = ("correct", "wrong")


def read(path, schema: str) -> tuple[dict, dict]:
    """A loop table's columns and metadata (:func:`hoi.io.read_table`)."""
    return read_table(path, schema, VERSION)


def write(path, columns: dict, schema: str, metadata: dict) -> None:
    """Write a loop table atomically (:func:`hoi.io.write_table`)."""
    write_table(path, columns, schema, VERSION, metadata)
