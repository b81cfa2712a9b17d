"""Label Studio tasks and exports for the human review of object poses, with no server involved.

The object-pose loop proposes, for each frame, part-labelled clicks ``[u, v, part]`` (pixels, docs/conventions.md:
``u`` right, ``v`` down, the top-left pixel's centre at ``(0.5, 0.5)``) and a confidence. A person reviews them in
Label Studio: accepts the proposed clicks (verdict ``correct``) or moves, deletes and adds clicks (verdict
``wrong``). This module converts between hoi's records and Label Studio's JSON:

- :class:`ReviewItem` -> :func:`round_tasks`: the import JSON of one round, one task per frame with the model's
  clicks as a *prediction* (a pre-annotation the annotator edits), the model confidence as the prediction's
  ``score`` (with "Uncertainty sampling" the server hands out the least confident frames first);
- :func:`label_config`: the labelling interface (the frame, the predicted pose drawn over it, one keypoint label
  per object part, the verdict; with the ``keypoints`` click protocol, the object's keypoint sheet, the same image
  on every task of a round);
- :func:`read_export`: Label Studio's JSON export back to :class:`ReviewAnswer` (clicks in pixels, part indices,
  verdict).

Label Studio stores a keypoint as percentages of the image it showed: ``x = 100 * u / original_width``,
``y = 100 * v / original_height``; the conversion back uses the ``original_width``/``original_height`` stored
with every keypoint.

The generic layer (:func:`load_export`, :func:`task_key`, :func:`annotations_of`, :func:`choice_of`,
:func:`keypoints_of`, :func:`keypoint_item`, :func:`choice_item`) knows nothing about the verdict or the pose and
serves other review kinds too (e.g. pairwise votes: two images and one ``Choices``).

Which annotation a task's answer comes from (:func:`annotations_of`): the latest annotation that was not
cancelled (skipped), latest by ``updated_at`` (then ``created_at``), ties broken by the larger ``id``; where every
annotation of a task was cancelled, the latest cancelled one (a :class:`ReviewAnswer` with ``cancelled=True``, no
clicks and no verdict); a task with no annotation gives no answer.

Stdlib and numpy only (the REST client is :mod:`hoi.review.labelstudio`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from hoi.io.atomic import atomic_path
from hoi.objpose.protocol import PART_COLOURS

__all__ = [
    "CLICKS",
    "IMAGE",
    "OVERLAY",
    "REFERENCE",
    "VERDICT",
    "VERDICTS",
    "ReviewAnswer",
    "ReviewItem",
    "annotations_of",
    "choice_item",
    "choice_of",
    "keypoint_item",
    "keypoints_of",
    "label_config",
    "load_export",
    "read_export",
    "round_tasks",
    "task_key",
    "write_round",
]

#: the names of the labelling config's tags (``from_name``/``to_name`` of the results) and the task data fields
IMAGE = "image"
OVERLAY = "overlay"
REFERENCE = "reference"
CLICKS = "clicks"
VERDICT = "verdict"
#: the verdict's choices
VERDICTS = ("correct", "wrong")
#: the drawn size of a proposed keypoint, Label Studio's ``value.width`` (percent of the image width)
POINT_SIZE = 0.8
#: one colour per part label, cycled: the keypoint sheet's (hoi.objpose.protocol.keypoint_sheet)
_COLOURS = PART_COLOURS


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _clicks_array(clicks, what: str) -> np.ndarray:
    """``clicks`` as a read-only float64 ``(M, 3)`` array (``M`` may be 0)."""
    a = np.array(clicks, dtype=np.float64)
    if a.size == 0:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{what}: clicks must be an (M, 3) array of rows [u, v, part], got shape {a.shape}")
    return _readonly(a)


def _same(a, b) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))


@dataclass(frozen=True, eq=False)
class ReviewItem:
    """One frame to review: the model's clicks for it and where Label Studio loads its images.

    Attributes:
        key: hoi's stable id of the frame (e.g. ``"video/frame"``); it travels in the task data and comes back in
            the export.
        image: URL or path Label Studio loads for the frame (e.g. ``/data/local-files/?d=cello/v003_000040.png``).
        overlay: URL or path of the frame with the predicted pose drawn over it (``""``: none).
        width, height: the frame's size in pixels (the image at ``image``).
        clicks: ``(M, 3)`` float rows ``[u, v, part]`` in pixels, ``part`` an index into the round's part names;
            rows with ``part == -1`` (the padding ``[nan, nan, -1]``) are ignored.
        score: the model's confidence in the pose, in ``[0, 1]`` (low: reviewed first).
        model_version: the model that made the prediction (the prediction's and the project's ``model_version``).

    Equality compares every field, the clicks element-wise (NaN equal to NaN).
    """

    key: str
    image: str
    overlay: str
    width: int
    height: int
    clicks: np.ndarray
    score: float
    model_version: str

    def __post_init__(self):
        object.__setattr__(self, "clicks", _clicks_array(self.clicks, f"review item {self.key!r}"))

    def __eq__(self, other):
        if not isinstance(other, ReviewItem):
            return NotImplemented
        return (self.key, self.image, self.overlay, self.width, self.height, self.score, self.model_version) == (
            other.key,
            other.image,
            other.overlay,
            other.width,
            other.height,
            other.score,
            other.model_version,
        ) and _same(self.clicks, other.clicks)

    __hash__ = None


@dataclass(frozen=True, eq=False)
class ReviewAnswer:
    """A person's answer for one frame, read from a Label Studio export.

    Attributes:
        key: the frame's ``key`` (the task's ``data.key``).
        verdict: ``"correct"``, ``"wrong"`` or ``""`` (no verdict chosen, or a cancelled task).
        clicks: ``(M, 3)`` float64 rows ``[u, v, part]`` in pixels, one per keypoint of the annotation in its order
            (no padding; ``M`` may be 0), converted back with each keypoint's ``original_width/height``.
        cancelled: the annotator skipped the task (every annotation of it was cancelled); no clicks, no verdict.
        annotator: the annotation's ``completed_by`` (the server's user id; an email or ``None`` in hand-made
            exports).
        task_id: the Label Studio task id (``None`` if the export has none).
        annotation_id: the id of the annotation the answer comes from (``None`` if it has none).

    Equality compares every field, the clicks element-wise (NaN equal to NaN).
    """

    key: str
    verdict: str
    clicks: np.ndarray
    cancelled: bool
    annotator: str | int | None
    task_id: int | None = None
    annotation_id: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "clicks", _clicks_array(self.clicks, f"review answer {self.key!r}"))

    def __eq__(self, other):
        if not isinstance(other, ReviewAnswer):
            return NotImplemented
        return (self.key, self.verdict, self.cancelled, self.annotator, self.task_id, self.annotation_id) == (
            other.key,
            other.verdict,
            other.cancelled,
            other.annotator,
            other.task_id,
            other.annotation_id,
        ) and _same(self.clicks, other.clicks)

    __hash__ = None


# ---------------------------------------------------------------------------------------------------------------
# The labelling config


def check_part_names(part_names: Sequence[str]) -> list[str]:
    """The part names as a list, after checking them: a non-empty sequence of unique, non-blank strings without
    surrounding whitespace or control characters (each becomes a ``<Label value=...>``)."""
    if isinstance(part_names, str):
        raise ValueError(f"part_names must be a sequence of names, not the string {part_names!r}")
    names = list(part_names)
    if not names:
        raise ValueError("part_names is empty: a review needs at least one part name")
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"part name {i} must be a non-empty string, got {name!r}")
        if name != name.strip() or any(ord(c) < 32 or ord(c) == 127 for c in name):
            raise ValueError(f"part name {i} ({name!r}) has surrounding whitespace or control characters")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"part names must be unique; repeated: {repeated}")
    return names


def label_config(part_names: Sequence[str], overlay: bool = True, verdict: bool = True, reference: bool = False) -> str:
    """The Label Studio labelling config (XML) of the object-pose review.

    The frame (``$image``, zoomable) takes the keypoints: a ``KeyPointLabels`` named ``clicks`` with one ``Label``
    per part, in the order of ``part_names`` (a click's part index is its label's position). A ``Choices`` named
    ``verdict`` (``correct`` / ``wrong``, single choice, required: the annotation cannot be submitted without
    one) judges the predicted pose. With ``overlay``, the frame with the predicted pose drawn over it
    (``$overlay``) is shown beside it. The header says what to click: with ``reference``, the keypoints of the
    object's keypoint sheet (``$reference``, :func:`hoi.objpose.protocol.keypoint_sheet`, shown read-only below
    the frame and its part labels: no control points at it), labelled with their part (the ``keypoints`` click
    protocol); without, points on each visible part's outline (the ``outline`` protocol).

    Args:
        part_names: the object's part names (``template.part_names``); non-empty, unique.
        overlay: show the ``$overlay`` image.
        verdict: ask for the verdict (False: a round of frames to click, with no pose to judge).
        reference: show the ``$reference`` image, the keypoint sheet (every task's data must then name one).

    Returns:
        The XML text; attribute values are escaped.
    """
    names = check_part_names(part_names)
    labels = "\n".join(
        f"    <Label value={quoteattr(n)} background={quoteattr(_COLOURS[i % len(_COLOURS)])}/>"
        for i, n in enumerate(names)
    )
    frame = f'<Image name="{IMAGE}" value="${IMAGE}" zoom="true" zoomControl="true"/>'
    if overlay:
        images = (
            '  <View style="display: flex; gap: 8px;">\n'
            f'    <View style="flex: 1;">{frame}</View>\n'
            f'    <View style="flex: 1;"><Image name="{OVERLAY}" value="${OVERLAY}" zoom="true"/></View>\n'
            "  </View>"
        )
    else:
        images = f"  {frame}"
    choices = "".join(f"<Choice value={quoteattr(v)}/>" for v in VERDICTS)
    judge = (
        f'  <Choices name="{VERDICT}" toName="{IMAGE}" choice="single" required="true" showInline="true"\n'
        '           requiredMessage="Choose whether the predicted pose is correct or wrong">'
        f"{choices}</Choices>\n"
    )
    what = (
        "Click each keypoint of the sheet below that the frame shows, labelled with its part"
        if reference
        else "Click points on the visible outline of each part, labelled with its part"
    )
    header = "judge the predicted pose (right); where it is wrong, correct the clicks" if verdict else "no pose yet"
    sheet = (
        "  <Header value=\"The keypoints: each part's in the colour of its name (views from the front, the side and"
        ' above; filled where that view shows them)" size="6"/>\n'
        f'  <Image name="{REFERENCE}" value="${REFERENCE}"/>\n'
        if reference
        else ""
    )
    return (
        "<View>\n"
        f"  <Header value={quoteattr(f'{what}; {header}')}/>\n"
        f"{images}\n"
        f'  <KeyPointLabels name="{CLICKS}" toName="{IMAGE}" strokeWidth="2">\n{labels}\n  </KeyPointLabels>\n'
        + sheet
        + (judge if verdict else "")
        + "</View>\n"
    )


# ---------------------------------------------------------------------------------------------------------------
# Results (generic)


def keypoint_item(
    u: float,
    v: float,
    label: str,
    width: int,
    height: int,
    *,
    from_name: str = CLICKS,
    to_name: str = IMAGE,
    point_size: float = POINT_SIZE,
    id: str | None = None,
) -> dict:
    """One Label Studio ``keypointlabels`` result item for the pixel ``(u, v)`` of a ``width x height`` image:
    ``value.x = 100 * u / width``, ``value.y = 100 * v / height`` (percent), ``original_width/height`` the image
    size, ``image_rotation`` 0, ``value.width`` the drawn point size (percent of the image width)."""
    item = {
        "type": "keypointlabels",
        "from_name": from_name,
        "to_name": to_name,
        "original_width": int(width),
        "original_height": int(height),
        "image_rotation": 0,
        "value": {
            "x": 100.0 * float(u) / width,
            "y": 100.0 * float(v) / height,
            "width": float(point_size),
            "keypointlabels": [label],
        },
    }
    if id is not None:
        item = {"id": id, **item}
    return item


def choice_item(value: str, from_name: str, to_name: str = IMAGE, *, id: str | None = None) -> dict:
    """One Label Studio ``choices`` result item choosing ``value`` in the ``Choices`` named ``from_name``."""
    item = {"type": "choices", "from_name": from_name, "to_name": to_name, "value": {"choices": [value]}}
    if id is not None:
        item = {"id": id, **item}
    return item


def choice_of(result: Sequence[Mapping], from_name: str) -> str:
    """The value chosen in the ``Choices`` named ``from_name`` of an annotation's ``result`` list; ``""`` when
    none was chosen. Raises ValueError when the result chose several values (a single-choice control)."""
    chosen: list[str] = []
    for item in result or ():
        if item.get("from_name") == from_name and item.get("type", "choices") == "choices":
            chosen += list((item.get("value") or {}).get("choices") or ())
    if len(chosen) > 1:
        raise ValueError(f"{from_name!r} has several choices {chosen}, expected one")
    return chosen[0] if chosen else ""


def keypoints_of(result: Sequence[Mapping], from_name: str, part_names: Sequence[str]) -> np.ndarray:
    """The keypoints of the ``KeyPointLabels`` named ``from_name`` in a ``result`` list, in pixels.

    Args:
        result: an annotation's (or prediction's) ``result`` list.
        from_name: the control's name.
        part_names: the label of part ``i`` is ``part_names[i]``.

    Returns:
        ``(M, 3)`` float64 rows ``[u, v, part]`` in the result's order, ``u = x * original_width / 100``,
        ``v = y * original_height / 100``.

    Raises:
        ValueError: a keypoint without ``original_width``/``original_height``, with a rotated image, without
            exactly one label, with an unknown label, or with non-finite coordinates.
    """
    index = {n: i for i, n in enumerate(part_names)}
    rows = []
    for j, item in enumerate(result or ()):
        if item.get("from_name") != from_name:
            continue
        where = f"keypoint {item.get('id', j)!r}"
        W, H = item.get("original_width"), item.get("original_height")
        if not W or not H:
            raise ValueError(f"{where} has no original_width/original_height: its pixels cannot be recovered")
        if item.get("image_rotation") not in (None, 0, 0.0):
            raise ValueError(f"{where} was placed on an image rotated by {item['image_rotation']} degrees")
        value = item.get("value") or {}
        labels = value.get("keypointlabels") or value.get("labels") or []
        if len(labels) != 1:
            raise ValueError(f"{where} has labels {labels}, expected exactly one part label")
        if labels[0] not in index:
            raise ValueError(f"{where} has the unknown part label {labels[0]!r} (parts: {list(part_names)})")
        try:
            x, y = float(value["x"]), float(value["y"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{where} has no numeric x/y: {value!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"{where} has non-finite coordinates x={x}, y={y}")
        rows.append((x * float(W) / 100.0, y * float(H) / 100.0, float(index[labels[0]])))
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


# ---------------------------------------------------------------------------------------------------------------
# A round of tasks


def round_tasks(items: Iterable[ReviewItem], part_names: Sequence[str], reference: str = "") -> list[dict]:
    """The Label Studio import JSON of one review round: one task per item with its prediction.

    Each task is ``{"data": {"image", "overlay", "reference", "key"}, "predictions": [{"model_version", "score",
    "result"}]}`` (``overlay`` where the item has one, ``reference`` where the round has one); the result has one
    ``keypointlabels`` item per click (:func:`keypoint_item`: ``x = 100 * u / width``, ``y = 100 * v / height``,
    labelled ``part_names[part]``), padding rows (``part == -1``) left out.

    Args:
        items: the frames to review (keys unique).
        part_names: the part names of the label config (:func:`label_config`).
        reference: URL or path of the round's keypoint sheet, the same on every task (``""``: none, the
            ``outline`` protocol); a label config with ``reference=True`` needs it.

    Returns:
        The list of task dicts (JSON-serialisable), in the order of ``items``.

    Raises:
        ValueError, naming the item's key: a repeated key, an empty key, a non-positive size, a non-finite or
        out-of-range score, a non-finite click, a part index that is not an integer in ``[0, len(part_names))``, a
        click outside the image ``[0, width] x [0, height]``.
    """
    names = check_part_names(part_names)
    if not isinstance(reference, str):
        raise ValueError(f"reference must be a URL or path string ('' for none), got {reference!r}")
    tasks: list[dict] = []
    seen: set[str] = set()
    for item in items:
        key = item.key
        if not isinstance(key, str) or not key:
            raise ValueError(f"review item with an empty or non-string key {key!r}")
        if key in seen:
            raise ValueError(f"review item {key!r}: the key is repeated in this round")
        seen.add(key)
        W, H = item.width, item.height
        if int(W) != W or int(H) != H or W <= 0 or H <= 0:
            raise ValueError(f"review item {key!r}: image size must be positive integers, got {W} x {H}")
        W, H = int(W), int(H)
        score = float(item.score)
        if not math.isfinite(score) or not 0.0 <= score <= 1.0:
            raise ValueError(f"review item {key!r}: score must be a finite number in [0, 1], got {item.score}")
        result = []
        for j, (u, v, part) in enumerate(item.clicks):
            if part == -1:
                continue  # padding
            if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(part)):
                raise ValueError(f"review item {key!r}: click {j} is not finite: [{u}, {v}, {part}]")
            if part != int(part) or not 0 <= part < len(names):
                raise ValueError(
                    f"review item {key!r}: click {j} has part {part}, not an index into the {len(names)} part names"
                )
            if not (0.0 <= u <= W and 0.0 <= v <= H):
                raise ValueError(f"review item {key!r}: click {j} at ({u}, {v}) is outside the {W} x {H} image")
            result.append(keypoint_item(u, v, names[int(part)], W, H, id=f"p{j}"))
        data = {IMAGE: item.image, "key": key}
        if item.overlay:
            data[OVERLAY] = item.overlay
        if reference:
            data[REFERENCE] = reference
        prediction = {"model_version": str(item.model_version), "score": score, "result": result}
        tasks.append({"data": data, "predictions": [prediction]})
    return tasks


def write_round(
    path: str | os.PathLike,
    items: Iterable[ReviewItem],
    part_names: Sequence[str],
    verdict: bool = True,
    reference: str = "",
) -> Path:
    """Write a round's import JSON (:func:`round_tasks`) to ``path`` and its label config
    (:func:`label_config`, with the overlay, and with the keypoint sheet ``reference`` where there is one) to
    ``path.with_suffix(".xml")``, each atomically, so a person can create the project and import the tasks by hand
    (Label Studio: Create project, Labeling setup -> Code, Import). Returns the path of the XML."""
    path = Path(path)
    tasks = round_tasks(items, part_names, reference)
    xml_path = path.with_suffix(".xml")
    if xml_path == path:
        raise ValueError(f"{path}: the tasks file must not end in .xml (its label config goes there)")
    with atomic_path(xml_path) as tmp:
        tmp.write_text(
            label_config(part_names, overlay=True, verdict=verdict, reference=bool(reference)), encoding="utf-8"
        )
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(tasks, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return xml_path


# ---------------------------------------------------------------------------------------------------------------
# Exports


def load_export(path_or_obj: str | os.PathLike | Sequence[Mapping]) -> tuple[list[dict], str]:
    """A Label Studio JSON export as ``(tasks, source)``: read from a file path, or the already-parsed list
    (source ``"<export>"``). Raises ValueError naming the file for unreadable JSON or a top level that is not a list
    of task objects."""
    if isinstance(path_or_obj, (str, os.PathLike)):
        source = str(path_or_obj)
        try:
            obj = json.loads(Path(path_or_obj).read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{source}: not a Label Studio JSON export: {e}") from None
    else:
        source, obj = "<export>", path_or_obj
    if isinstance(obj, Mapping):  # a single exported task
        obj = [obj]
    if not isinstance(obj, Sequence) or isinstance(obj, (str, bytes)):
        raise ValueError(f"{source}: a Label Studio JSON export is a list of tasks, got {type(obj).__name__}")
    for i, task in enumerate(obj):
        if not isinstance(task, Mapping):
            raise ValueError(f"{source}: task {i} is a {type(task).__name__}, not an object")
    return list(obj), source


def task_key(task: Mapping, field: str = "key") -> str:
    """The task's ``data[field]`` (hoi's stable id of what is reviewed); ValueError naming the task id if missing or
    not a non-empty string."""
    key = (task.get("data") or {}).get(field)
    if not isinstance(key, str) or not key:
        raise ValueError(f"task {task.get('id')!r} has no data.{field} (got {key!r})")
    return key


def _when(annotation: Mapping) -> datetime:
    for name in ("updated_at", "created_at"):
        text = annotation.get(name)
        if text:
            try:
                t = datetime.fromisoformat(str(text).replace("Z", "+00:00"))
            except ValueError:
                raise ValueError(f"annotation {annotation.get('id')!r} has an unreadable {name} {text!r}") from None
            return t if t.tzinfo else t.replace(tzinfo=UTC)
    return datetime.min.replace(tzinfo=UTC)


def _order(annotation: Mapping) -> tuple:
    ident = annotation.get("id")
    return _when(annotation), ident if isinstance(ident, (int, float)) else -1


def annotations_of(task: Mapping) -> Mapping | None:
    """The annotation a task's answer comes from, or ``None`` when the task has none.

    The rule: the latest annotation not cancelled (``was_cancelled``, or the old ``skipped``), latest by
    ``updated_at`` (else ``created_at``), ties broken by the larger ``id``; if all were cancelled, the latest
    cancelled one (check ``was_cancelled`` on it)."""
    annotations = [a for a in (task.get("annotations") or ()) if isinstance(a, Mapping)]
    if not annotations:
        return None
    kept = [a for a in annotations if not _cancelled(a)]
    return max(kept or annotations, key=_order)


def _cancelled(annotation: Mapping) -> bool:
    return bool(annotation.get("was_cancelled") or annotation.get("skipped"))


def read_export(
    path_or_obj: str | os.PathLike | Sequence[Mapping],
    part_names: Sequence[str],
    *,
    clicks_from: str = CLICKS,
    verdict_from: str = VERDICT,
) -> list[ReviewAnswer]:
    """The review answers of a Label Studio JSON export (``GET /api/projects/{id}/export?exportType=JSON``).

    Each task gives at most one answer, from the annotation :func:`annotations_of` picks (the latest not
    cancelled); tasks without annotations give none. A task whose annotations were all cancelled gives an answer
    with ``cancelled=True``, no clicks and no verdict.

    Args:
        path_or_obj: the export's file path, or the parsed list of tasks.
        part_names: the round's part names (a label's part index is its position).
        clicks_from, verdict_from: the names of the ``KeyPointLabels`` and the ``Choices`` in the config.

    Returns:
        One :class:`ReviewAnswer` per annotated task, in the export's order; ``clicks`` ``(M, 3)`` in pixels.

    Raises:
        ValueError, naming the source (the file) and the task's id and key: unparseable JSON, a task without
        ``data.key``, an unknown part label, a keypoint without ``original_width/height``, several verdicts or an
        unknown one, two answers for one key from different tasks.
    """
    names = check_part_names(part_names)
    tasks, source = load_export(path_or_obj)
    answers: list[ReviewAnswer] = []
    where_key: dict[str, Any] = {}
    for i, task in enumerate(tasks):
        task_id = task.get("id")
        try:
            key = task_key(task)
        except ValueError as e:
            raise ValueError(f"{source}: task {i}: {e}") from None
        annotation = annotations_of(task)
        if annotation is None:
            continue
        where = f"{source}: task {task_id!r} (key {key!r})"
        if key in where_key:
            raise ValueError(f"{where}: a second answer for this key (the first is task {where_key[key]!r})")
        where_key[key] = task_id
        cancelled = _cancelled(annotation)
        if cancelled:
            clicks, verdict = np.zeros((0, 3)), ""
        else:
            result = annotation.get("result") or []
            try:
                clicks = keypoints_of(result, clicks_from, names)
                verdict = choice_of(result, verdict_from)
                if verdict and verdict not in VERDICTS:
                    raise ValueError(f"the verdict {verdict!r} is none of {list(VERDICTS)}")
            except ValueError as e:
                raise ValueError(f"{where}, annotation {annotation.get('id')!r}: {e}") from None
        completed_by = annotation.get("completed_by")
        if isinstance(completed_by, Mapping):  # an export with completed_by expanded
            completed_by = completed_by.get("email") or completed_by.get("id")
        answers.append(
            ReviewAnswer(
                key=key,
                verdict=verdict,
                clicks=clicks,
                cancelled=cancelled,
                annotator=completed_by,
                task_id=task_id if isinstance(task_id, int) else None,
                annotation_id=annotation.get("id") if isinstance(annotation.get("id"), int) else None,
            )
        )
    return answers
