"""The human-in-the-loop object annotation (paper, "Human-Object Keypoint Annotations" and the supplementary's
annotation pipeline), one Snakemake job per step:

1. :func:`loop_inputs`: a split's detections as a user's detector gives them (:data:`hoi.tables.loop.INPUTS`);
2. :func:`start_tasks`: round 0 asks for clicks on a random ``seed_fraction`` of the train frames;
3. (the annotator interface answers a round's tasks: a person in Label Studio, or the simulated one);
4. :func:`train_round` (a job that reads train frames only): the round's new clicks solved to poses
   (:mod:`hoi.objpose.clicks`, from the solver's own coarse start and, for a correction, from the model's pose too,
   the lower click residual winning), and the pose model trained on every labelled frame (:mod:`hoi.objpose.train`;
   labels from clicks only); then :func:`predict_round`: every frame of both splits predicted
   (:mod:`hoi.objpose.predict`), the poses reviewers accepted kept, and the next round's tasks: the least confident
   train frames not yet clicked or reviewed, up to ``review_share`` of the train frames. The loop stops after a
   round whose reviewed frames were flagged wrong less often than ``stop_flagged_share``, or at ``max_rounds``;
   the rounds after a stop pass their tables through;
5. :func:`merge_detections`: the loop's poses into a copy of the producer's detections tables (never overwritten):
   ``est_obj_R/t`` (train: a clicked frame's solved pose, an accepted frame's reviewed pose, else the model's;
   test: the model's), ``object_clicks`` (the people's, where they clicked) and ``correspondence`` (the model's
   map, or with ``test_maps: labelled`` the template rendered at each frame's pose solved from clicks on it, the
   paper's protocol for WildHOI-test, as a reference rung).

Nothing here reads truth: the loop's decisions come from its inputs and the answers.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hoi.geometry.camera import annotation_intrinsics
from hoi.io import atomic_path, write_table
from hoi.objects import load_template
from hoi.objpose.clicks import solve_object_poses
from hoi.objpose.model import load_model, save_model
from hoi.objpose.predict import PredictSettings, predict_frames
from hoi.objpose.protocol import ClickProtocol
from hoi.objpose.targets import CoordinateFrame, render_coordinates
from hoi.objpose.train import TrainSettings, max_twins, train_pose_model, training_frame
from hoi.seeding import rng as make_rng
from hoi.tables import detections as det_table
from hoi.tables import loop as lt
from hoi.tables.correspondence import encode_correspondence
from hoi.tables.frames import FrameImages, read_frames
from hoi.tables.masks import unpack_mask
from hoi.tables.select import concat_columns, read_videos, take_rows


@dataclass(frozen=True)
class LoopSettings:
    """The loop's settings (``config["loop"]``; every one changes results)."""

    seed_fraction: float = 0.05
    review_share: float = 0.1
    max_rounds: int = 4
    stop_flagged_share: float = 0.1
    test_maps: str = "model"
    fov_deg: float = 55.0
    cameras: dict = field(default_factory=dict)  # {video: camera}: the manifest's own (annotation_intrinsics)
    solver: dict = field(default_factory=lambda: {"iters": 100, "n_restarts": 3, "min_clicks": 4})
    #: the config's ``clicks`` block (:class:`hoi.objpose.protocol.ClickProtocol`); None: outline clicks
    clicks: dict | None = None
    #: train each round's model on the accepted poses too, not only on the clicked ones (the paper's loop)
    train_on_accepted: bool = False
    train: TrainSettings = TrainSettings()
    predict: PredictSettings = PredictSettings()
    seed: int = 0

    @property
    def protocol(self) -> ClickProtocol:
        """What the clicks are: the solver's point sets and the form of the model's proposals."""
        return ClickProtocol.from_settings(self.clicks)

    @classmethod
    def from_dict(cls, d: dict, seed: int) -> LoopSettings:
        d = dict(d)
        train = TrainSettings(**d.pop("train", {}))
        predict = PredictSettings(**d.pop("predict", {}))
        known = {f for f in cls.__dataclass_fields__} - {"train", "predict", "seed"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"loop settings: unknown keys {sorted(unknown)}")
        s = cls(**d, train=train, predict=predict, seed=int(seed))
        if not 0 < s.seed_fraction <= 1 or not 0 <= s.review_share <= 1 or s.max_rounds < 1:
            raise ValueError(f"loop settings out of range: {s}")
        if s.protocol.max_clicks != s.predict.max_clicks:
            raise ValueError(
                f"clicks.max_clicks {s.protocol.max_clicks} != loop.predict.max_clicks {s.predict.max_clicks}"
            )
        if s.test_maps not in ("model", "labelled"):
            raise ValueError(f"loop.test_maps must be model or labelled, got {s.test_maps!r}")
        return s


# ---- inputs


def loop_inputs(
    detections: dict[str, str], frames: dict[str, str], videos: list[str], out: str | Path, category: str
) -> int:
    """Write the loop's input table for ``videos`` from the producer's detections ``{video: path}``: the frames
    that each video's frames table holds (the sampled ones), and only :data:`hoi.tables.loop.INPUT_COLUMNS`.
    Returns its rows."""
    rows = read_videos({v: detections[v] for v in videos}, det_table.SCHEMA, det_table.VERSION)
    parts = []
    for v in videos:
        sampled = read_frames(frames[v]).frame_id
        d = rows[v]
        keep = np.flatnonzero(np.isin(np.asarray(d["frame_id"]), sampled))
        parts.append(take_rows({k: d[k] for k in lt.INPUT_COLUMNS}, keep))
    cols = concat_columns(parts)
    lt.write(out, cols, lt.INPUTS, {"category": category})
    return len(cols["video"])


def eligible_frames(cols: dict) -> np.ndarray:
    """``(N,)`` bool: the rows of a loop input table with a detected person and object, the frames the loop
    clicks, predicts and reviews."""
    return np.isfinite(cols["object_box"]).all(1) & np.isfinite(cols["person_box"]).all(1)


@dataclass
class SplitFrames:
    """A split's frames in memory: the loop's inputs, their images and the annotation camera ``K (N, 4)``."""

    cols: dict
    images: list
    object_masks: list
    person_masks: list
    K: np.ndarray

    def __len__(self) -> int:
        return len(self.cols["video"])

    def keys(self) -> list[tuple[str, int]]:
        return [(str(v), int(f)) for v, f in zip(self.cols["video"], self.cols["frame_id"])]

    def index(self) -> dict[tuple[str, int], int]:
        return {k: i for i, k in enumerate(self.keys())}

    def eligible(self) -> np.ndarray:
        """Frames with a detected person and object (the loop's frames, :func:`eligible_frames`)."""
        return eligible_frames(self.cols)


def load_split(inputs: str | Path, frames: dict[str, str], fov_deg: float, cameras: dict | None = None) -> SplitFrames:
    """The loop's input table ``inputs`` with each frame's image from its video's frames table, and the annotation
    camera: the video's own in ``cameras`` (``{video: camera}``, the manifest's), else the field of view ``fov_deg``."""
    cols, _ = lt.read(inputs, lt.INPUTS)
    images, om, pm, K = [], [], [], []
    reader = FrameImages(frames)
    for v, fid in zip(cols["video"], cols["frame_id"]):
        img = reader.image(str(v), int(fid), str(inputs))
        H, W = img.shape[:2]
        images.append(img)
        om.append(unpack_mask(cols["object_mask"][len(images) - 1], H, W))
        pm.append(unpack_mask(cols["person_mask"][len(images) - 1], H, W))
        K.append(annotation_intrinsics(W, H, fov_deg, (cameras or {}).get(str(v))))
    return SplitFrames(cols, images, om, pm, np.asarray(K).reshape(-1, 4))


# ---- round 0


def _empty_clicks(n: int, m: int) -> np.ndarray:
    c = np.full((n, m, 3), np.nan)
    c[:, :, 2] = -1
    return c


def _tasks(keys, kind, K, m, score=None, R=None, t=None, clicks=None) -> dict:
    n = len(keys)
    return {
        "video": [k[0] for k in keys],
        "frame_id": np.asarray([k[1] for k in keys], np.int64),
        "kind": [kind] * n,
        "score": np.full(n, np.nan) if score is None else np.asarray(score, float),
        "R": np.full((n, 3, 3), np.nan) if R is None else np.asarray(R, float).reshape(n, 3, 3),
        "t": np.full((n, 3), np.nan) if t is None else np.asarray(t, float).reshape(n, 3),
        "K": np.asarray(K, float).reshape(n, 4),
        "clicks": _empty_clicks(n, m) if clicks is None else np.asarray(clicks, float).reshape(n, m, 3),
    }


def start_tasks(inputs: str | Path, category: str, settings: LoopSettings, out: str | Path, width_height=None) -> int:
    """Round 0's tasks: clicks on ``ceil(seed_fraction * N)`` random eligible train frames (at least 2)."""
    cols, _ = lt.read(inputs, lt.INPUTS)
    ok = np.flatnonzero(eligible_frames(cols))
    n = min(len(ok), max(2, math.ceil(settings.seed_fraction * len(ok))))
    pick = np.sort(make_rng(settings.seed, "loop-start", category).choice(ok, size=n, replace=False))
    keys = [(str(cols["video"][i]), int(cols["frame_id"][i])) for i in pick]
    K = np.full((n, 4), np.nan)  # a click task needs no camera
    lt.write(out, _tasks(keys, "click", K, settings.predict.max_clicks), lt.TASKS, {"category": category, "round": 0})
    return n


# ---- a round


def _latest_answers(answers: dict) -> dict[tuple[str, int], dict]:
    out = {}
    for i, key in enumerate(zip(answers["video"], answers["frame_id"])):
        out[(str(key[0]), int(key[1]))] = {k: answers[k][i] for k in ("kind", "verdict", "clicks")}
    return out


def solve_clicks(template, clicks: np.ndarray, K: np.ndarray, init_R, init_t, solver: dict, image_size, protocol=None):
    """Poses of ``B`` frames from their clicks ``(B, M, 3)`` with ``K (B, 4)``. Every frame is solved from the
    solver's own coarse global start; where ``init_R (B, 3, 3)`` and ``init_t (B, 3)`` are finite (the model's
    pose under correction) also from them, and the solution with the lower click residual is kept. (From the
    model's pose alone, a correction fell into the wrong pose that the clicks also fit, to under a pixel: on the
    larger world's cello the corrected frames' median rotation error was 37-82 deg against 10.6 deg for round 0's
    frames solved from the coarse start.) Returns ``(R (B, 3, 3), t (B, 3), residual_px (B,))``."""
    B = len(clicks)
    R, t, res = np.full((B, 3, 3), np.nan), np.full((B, 3), np.nan), np.full(B, np.inf)
    if not B:
        return R, t, np.zeros(0)
    has = np.isfinite(init_R).all((1, 2)) & np.isfinite(init_t).all(1)
    # a frame with too few clicks to solve (a person saw fewer than min_clicks keypoints) keeps no pose from them
    enough = np.isfinite(np.asarray(clicks, float)[:, :, 0]).sum(1) >= solver["min_clicks"]
    for idx, use in ((np.flatnonzero(enough), False), (np.flatnonzero(has & enough), True)):
        if not len(idx):
            continue
        fit = solve_object_poses(
            clicks[idx],
            template,
            K[idx],
            init_R[idx] if use else None,
            init_t[idx] if use else None,
            np.ones(len(idx)),
            iters=solver["iters"],
            n_restarts=solver["n_restarts"],
            min_clicks=solver["min_clicks"],
            image_size=image_size,
            protocol=protocol,
        )
        r = np.asarray(fit.residual_px, float)
        better = np.where(np.isfinite(r), r, np.inf) < res[idx]
        j = idx[better]
        R[j], t[j], res[j] = np.asarray(fit.R)[better], np.asarray(fit.t)[better], r[better]
    res[~np.isfinite(res)] = np.nan
    return R, t, res


def _predictions_table(model, template, frame, split: SplitFrames, name: str, settings: LoopSettings) -> dict:
    """The model's predictions on a split's eligible frames (:data:`hoi.tables.loop.PREDICTIONS`; the others
    get NaN poses and score 0)."""
    c = split.cols
    ok = np.flatnonzero(split.eligible())
    preds = predict_frames(
        model,
        template,
        frame,
        [split.images[i] for i in ok],
        [split.object_masks[i] for i in ok],
        [split.person_masks[i] for i in ok],
        c["keypoints"][ok],
        c["keypoint_conf"][ok],
        c["object_box"][ok],
        split.K[ok],
        settings.predict,
        protocol=settings.protocol,
    )
    n, m = len(split), settings.predict.max_clicks
    out = {
        "video": list(c["video"]),
        "frame_id": np.asarray(c["frame_id"], np.int64),
        "split": [name] * n,
        "R": np.full((n, 3, 3), np.nan),
        "t": np.full((n, 3), np.nan),
        "score": np.zeros(n),
        "iou": np.zeros(n),
        "inlier_share": np.zeros(n),
        "clicks": _empty_clicks(n, m),
        "correspondence": [b""] * n,
        "accepted": np.full(n, -1, np.int64),
    }
    for i, p in zip(ok, preds):
        out["R"][i], out["t"][i], out["score"][i] = p.R, p.t, p.score
        out["iou"][i], out["inlier_share"][i], out["clicks"][i] = p.iou, p.inlier_share, p.clicks
        out["correspondence"][i] = p.correspondence
    return out


def _training_frames(template, frame, split: SplitFrames, labels: dict | None) -> list:
    if labels is None:
        return []
    pos = split.index()
    G = max_twins(template)
    out = []
    for v, f, R, t in zip(labels["video"], labels["frame_id"], labels["R"], labels["t"]):
        if not (np.isfinite(R).all() and np.isfinite(t).all()):
            continue
        i = pos[(str(v), int(f))]
        c = split.cols
        out.append(
            training_frame(
                template,
                split.images[i],
                split.object_masks[i],
                split.person_masks[i],
                c["keypoints"][i],
                c["keypoint_conf"][i],
                c["object_box"][i],
                R,
                t,
                split.K[i],
                frame,
                G,
            )
        )
    return out


def _keyed(table: dict) -> dict[tuple[str, int], int]:
    return {(str(v), int(f)): i for i, (v, f) in enumerate(zip(table["video"], table["frame_id"]))}


def _no_labels(m: int) -> dict:
    return {
        "video": [],
        "frame_id": np.zeros(0, np.int64),
        "R": np.zeros((0, 3, 3)),
        "t": np.zeros((0, 3)),
        "residual_px": np.zeros(0),
        "round": np.zeros(0, np.int64),
        "clicks": np.zeros((0, m, 3)),
    }


def _stopped(previous: dict | None) -> dict | None:
    """The round before's state where the loop had stopped by then (this round passes its tables through)."""
    if not previous:
        return None
    state = json.loads(Path(previous["state"]).read_text())
    return state if state["stopped"] else None


def train_round(
    category: str,
    round_: int,
    train_inputs: str,
    frames: dict[str, str],
    answers: str,
    previous: dict | None,
    settings: LoopSettings,
    outputs: dict[str, str],
) -> dict:
    """A round's training job (module docstring, step 4): this round's clicks solved to poses (from the round
    before's prediction where the frame had one), added to the earlier labels, and the pose model trained on them.
    Reads train frames only.

    Args:
        train_inputs: the train split's loop input table; frames: ``{video: frames table}`` of the train videos;
        answers: this round's answers; previous: the round before's ``labels``, ``predictions`` (train) and
            ``state`` (None in round 0); outputs: paths for ``labels`` and ``model``.
    Returns:
        Figures for the log: clicks solved, labelled frames, the training's.
    """
    template = load_template(category)
    meta = {"category": category, "round": round_}
    ans, _ = lt.read(answers, lt.ANSWERS)
    if stopped := _stopped(previous):
        if len(ans["video"]):
            raise ValueError(f"{answers}: answers after the loop stopped in round {stopped['stopped_round']}")
        shutil.copyfile(previous["labels"], outputs["labels"])
        shutil.copyfile(previous["model"], outputs["model"])
        return {"passed_through": True}
    train = load_split(train_inputs, frames, settings.fov_deg, settings.cameras)
    pos = train.index()
    answered = _latest_answers(ans)
    for key in answered:
        if key not in pos:
            raise ValueError(f"{answers}: an answer for {key}, which is not a train frame of {category}")
    m = settings.predict.max_clicks
    labels = lt.read(previous["labels"], lt.LABELS)[0] if previous else _no_labels(m)
    clicked = [k for k, a in answered.items() if np.isfinite(np.asarray(a["clicks"])[:, 0]).any()]
    if clicked:
        idx = np.asarray([pos[k] for k in clicked])
        clicks = np.stack([np.asarray(answered[k]["clicks"], float) for k in clicked])
        init_R, init_t = np.full((len(idx), 3, 3), np.nan), np.full((len(idx), 3), np.nan)
        if previous:
            pred, _ = lt.read(previous["predictions"], lt.PREDICTIONS)
            ppos = _keyed(pred)
            for j, k in enumerate(clicked):
                if k in ppos:
                    init_R[j], init_t[j] = pred["R"][ppos[k]], pred["t"][ppos[k]]
        H, W = train.images[idx[0]].shape[:2]
        R, t, res = solve_clicks(
            template, clicks, train.K[idx], init_R, init_t, settings.solver, (W, H), settings.protocol
        )
        new = {
            "video": [k[0] for k in clicked],
            "frame_id": np.asarray([k[1] for k in clicked], np.int64),
            "R": R,
            "t": t,
            "residual_px": res,
            "round": np.full(len(idx), round_, np.int64),
            "clicks": clicks,
        }
        solved = np.flatnonzero(np.isfinite(R).all((1, 2)))  # too few clicks to solve: no label from them
        new = take_rows(new, solved)
        keep = [i for k, i in _keyed(labels).items() if k not in answered]
        labels = concat_columns([take_rows(labels, keep), new]) if keep else new
    lt.write(outputs["labels"], labels, lt.LABELS, meta)
    accepted = _accepted_poses(previous, answered, labels) if settings.train_on_accepted else None

    frame = CoordinateFrame.of(template)
    seed = int(make_rng(settings.seed, "loop-train", category, round_).integers(2**31))
    model, info = train_pose_model(
        _training_frames(template, frame, train, labels) + _training_frames(template, frame, train, accepted),
        TrainSettings(**{**asdict(settings.train), "seed": seed}),
        desc=f"pose model {category} r{round_}",
    )
    save_model(model, outputs["model"], {"category": category, "round": round_, **info})
    n_acc = 0 if accepted is None else len(accepted["video"])
    return {"clicks_solved": len(clicked), "labelled": len(labels["video"]), "accepted_trained": n_acc, **info}


def _accepted_poses(previous: dict | None, answered: dict, labels: dict) -> dict | None:
    """The poses people accepted and nobody has clicked since, as training labels (the paper retrains on every
    verified annotation): frames a reviewer accepted in an earlier round, and those accepted in this round's
    answers, each at the pose the reviewer was shown (the round before's prediction). None in round 0."""
    if not previous:
        return None
    pred, _ = lt.read(previous["predictions"], lt.PREDICTIONS)
    now = {k for k, a in answered.items() if a["kind"] == "review" and a["verdict"] == "correct"}
    have = set(_keyed(labels))
    rows = [
        i
        for i, k in enumerate(zip(map(str, pred["video"]), map(int, pred["frame_id"])))
        if (pred["accepted"][i] >= 0 or k in now) and k not in have and np.isfinite(pred["R"][i]).all()
    ]
    return {"video": [pred["video"][i] for i in rows], **{c: np.asarray(pred[c])[rows] for c in ("frame_id", "R", "t")}}


def predict_round(
    category: str,
    round_: int,
    inputs: dict[str, str],
    frames: dict[str, str],
    model_path: str,
    labels: str,
    answers: str,
    previous: dict | None,
    settings: LoopSettings,
    outputs: dict[str, str],
) -> dict:
    """A round's prediction job (module docstring, step 4): the round's model on every frame of both splits, the
    poses a reviewer accepted in this round or before kept, and the next round's review tasks: the least confident
    train frames nobody has clicked or reviewed, up to ``review_share`` of the train frames, none once the loop
    stops.

    Args:
        inputs: ``{"train": path, "test": path}`` loop input tables; frames: ``{video: frames table}``;
        model_path, labels: this round's (:func:`train_round`); answers: this round's; previous: the round before's
            ``predictions`` (train), ``tasks`` (this round's review, what the answers judged) and ``state``.
        outputs: paths for ``train`` and ``test`` predictions, ``tasks`` (the next round's) and ``state``.
    Returns:
        The round's state (also written as JSON): clicks and verdicts so far, the flagged share, stopped.
    """
    meta = {"category": category, "round": round_}
    m = settings.predict.max_clicks
    empty = _tasks([], "review", np.zeros((0, 4)), m)
    if stopped := _stopped(previous):
        shutil.copyfile(previous["predictions"], outputs["train"])
        shutil.copyfile(previous["predictions_test"], outputs["test"])
        lt.write(outputs["tasks"], empty, lt.TASKS, {**meta, "round": round_ + 1})
        state = {**stopped, "round": round_, "passed_through": True}
        with atomic_path(outputs["state"]) as tmp:
            Path(tmp).write_text(json.dumps(state, indent=1))
        return state
    template = load_template(category)
    frame = CoordinateFrame.of(template)
    model, _ = load_model(model_path)
    train = load_split(inputs["train"], frames, settings.fov_deg, settings.cameras)
    test = load_split(inputs["test"], frames, settings.fov_deg, settings.cameras)
    pos = train.index()
    answered = _latest_answers(lt.read(answers, lt.ANSWERS)[0])
    prev_state = json.loads(Path(previous["state"]).read_text()) if previous else None

    pred = _predictions_table(model, template, frame, train, "train", settings)
    if previous:
        prev, _ = lt.read(previous["predictions"], lt.PREDICTIONS)
        ppos = _keyed(prev)
        accepted_now = {k for k, a in answered.items() if a["kind"] == "review" and a["verdict"] == "correct"}
        for k, i in pos.items():
            j = ppos.get(k)
            if j is None or not (prev["accepted"][j] >= 0 or k in accepted_now):
                continue
            for c in ("R", "t", "score", "iou", "inlier_share", "clicks", "correspondence", "accepted"):
                pred[c][i] = prev[c][j]
            if k in accepted_now:  # a reviewer accepted the pose it was shown: the round before's prediction
                pred["accepted"][i] = round_
    lt.write(outputs["train"], pred, lt.PREDICTIONS, meta)
    lt.write(outputs["test"], _predictions_table(model, template, frame, test, "test", settings), lt.PREDICTIONS, meta)

    verdicts = [a["verdict"] for a in answered.values() if a["kind"] == "review"]
    flagged = sum(v == "wrong" for v in verdicts)
    share = flagged / len(verdicts) if verdicts else float("nan")
    met = bool(round_ >= 1 and verdicts and share < settings.stop_flagged_share)
    stopped = met or round_ + 1 >= settings.max_rounds
    lab, _ = lt.read(labels, lt.LABELS)
    reviewed = {(str(v), int(f)) for v, f in (prev_state["reviewed"] if prev_state else [])}
    reviewed |= {k for k, a in answered.items() if a["kind"] == "review"}
    seen = reviewed | set(_keyed(lab))
    ok = train.eligible()
    keys = train.keys()
    cand = [i for i, k in enumerate(keys) if ok[i] and k not in seen]
    budget = 0 if stopped else min(len(cand), math.ceil(settings.review_share * int(ok.sum())))
    order = np.asarray(sorted(cand, key=lambda i: (pred["score"][i], i))[:budget], np.int64)
    tasks = _tasks(
        [keys[i] for i in order],
        "review",
        train.K[order],
        m,
        pred["score"][order],
        pred["R"][order],
        pred["t"][order],
        pred["clicks"][order],
    )
    lt.write(outputs["tasks"], tasks, lt.TASKS, {**meta, "round": round_ + 1})
    state = {
        "category": category,
        "round": round_,
        "train_frames": int(ok.sum()),
        "clicked": len(lab["video"]),
        "clicked_this_round": int(sum(np.isfinite(np.asarray(a["clicks"])[:, 0]).any() for a in answered.values())),
        "verdicts": (prev_state["verdicts"] if prev_state else 0) + len(verdicts),
        "flagged_this_round": int(flagged),
        "flagged_share": share,
        "target_met": met,
        "stopped": stopped,
        "stopped_round": round_ if stopped else None,
        "review_tasks": len(order),
        "reviewed": [list(k) for k in sorted(reviewed)],
    }
    with atomic_path(outputs["state"]) as tmp:
        Path(tmp).write_text(json.dumps(state, indent=1))
    return state


# ---- the loop's annotations, as detections tables


def test_tasks(inputs: str | Path, category: str, settings: LoopSettings, out: str | Path) -> int:
    """With ``test_maps: labelled``, every eligible test frame's click task (the paper's test annotation)."""
    cols, _ = lt.read(inputs, lt.INPUTS)
    ok = eligible_frames(cols)
    keys = [(str(v), int(f)) for v, f, o in zip(cols["video"], cols["frame_id"], ok) if o]
    if settings.test_maps != "labelled":
        keys = []
    K = np.full((len(keys), 4), np.nan)
    lt.write(out, _tasks(keys, "click", K, settings.predict.max_clicks), lt.TASKS, {"category": category, "round": -1})
    return len(keys)


def _render_map(template, R, t, K, W, H) -> bytes:
    if not (np.isfinite(R).all() and np.isfinite(t).all()):
        return b""
    seen, coords = render_coordinates(template, R, t, K, W, H)
    return encode_correspondence(seen, coords) if seen.sum() >= 4 else b""


def merge_detections(
    category: str,
    split: str,
    detections: dict[str, str],
    videos: list[str],
    labels: str,
    predictions: str,
    test_answers: str | None,
    inputs: str,
    frames: dict[str, str],
    settings: LoopSettings,
    out: str | Path,
) -> dict:
    """A split's detections with the loop's object annotation (module docstring, step 5), one table for the
    split's ``videos``. ``labels``, ``predictions``: the last round's; ``test_answers``: the test frames' clicks
    (``test_maps: labelled``). Returns counts per pose source."""
    template = load_template(category)
    rows = read_videos({v: detections[v] for v in videos}, det_table.SCHEMA, det_table.VERSION)
    det = concat_columns([rows[v] for v in videos])
    n = len(det["video"])
    keys = [(str(v), int(f)) for v, f in zip(det["video"], det["frame_id"])]
    pred, _ = lt.read(predictions, lt.PREDICTIONS)
    ppos = {(str(v), int(f)): i for i, (v, f) in enumerate(zip(pred["video"], pred["frame_id"]))}
    lab, _ = lt.read(labels, lt.LABELS)
    lpos = (
        {(str(v), int(f)): i for i, (v, f) in enumerate(zip(lab["video"], lab["frame_id"]))} if split == "train" else {}
    )
    C = np.asarray(det["object_clicks"]).shape[1]
    R, t = np.full((n, 3, 3), np.nan), np.full((n, 3), np.nan)
    clicks = _empty_clicks(n, C)
    source = ["none"] * n
    for i, k in enumerate(keys):
        if k in lpos:
            j = lpos[k]
            R[i], t[i], source[i] = lab["R"][j], lab["t"][j], "clicked"
            c = np.asarray(lab["clicks"][j])[:C]
            clicks[i, : len(c)] = c
        elif k in ppos:
            j = ppos[k]
            R[i], t[i] = pred["R"][j], pred["t"][j]
            source[i] = "model" if pred["accepted"][j] < 0 else "reviewed"
    maps = [pred["correspondence"][ppos[k]] if k in ppos else b"" for k in keys]
    if settings.test_maps == "labelled":
        split_frames = load_split(inputs, frames, settings.fov_deg, settings.cameras)
        fpos = split_frames.index()
        H, W = split_frames.images[0].shape[:2]
        lR, lt_ = R.copy(), t.copy()  # split train: the labels; test: solved from the test clicks below
        if split == "test":
            ans, _ = lt.read(test_answers, lt.ANSWERS)
            akeys = [(str(v), int(f)) for v, f in zip(ans["video"], ans["frame_id"])]
            idx = np.asarray([fpos[k] for k in akeys], np.int64)
            sR, st, _ = solve_clicks(
                template,
                np.asarray(ans["clicks"], float),
                split_frames.K[idx],
                R[[keys.index(k) for k in akeys]],
                t[[keys.index(k) for k in akeys]],
                settings.solver,
                (W, H),
                settings.protocol,
            )
            lR, lt_ = np.full_like(R, np.nan), np.full_like(t, np.nan)
            for a, k in enumerate(akeys):
                i = keys.index(k)
                lR[i], lt_[i] = sR[a], st[a]
                c = np.asarray(ans["clicks"][a])[:C]
                clicks[i] = _empty_clicks(1, C)[0]
                clicks[i, : len(c)] = c
        maps = [
            _render_map(template, lR[i], lt_[i], split_frames.K[fpos[k]], W, H) if k in fpos else b""
            for i, k in enumerate(keys)
        ]
    out_cols = {k: v for k, v in det.items() if k not in ("est_obj_R", "est_obj_t", "correspondence", "object_clicks")}
    out_cols.update(
        {"est_obj_R": R, "est_obj_t": t, "object_clicks": clicks, "correspondence": maps, "loop_source": source}
    )
    det_table_meta = {"category": category, "split": split, "loop": {"test_maps": settings.test_maps}}
    write_table(out, out_cols, det_table.SCHEMA, det_table.VERSION, det_table_meta)
    return {s: source.count(s) for s in sorted(set(source))}
