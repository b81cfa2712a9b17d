"""The human-in-the-loop annotation scored against the synthetic world's truth (rule ``loop_metrics``; reads truth,
so it is a measurement of the loop, never part of it).

Per category:

- **human actions**: frames clicked (round 0's and the corrections, counted apart from the test frames' clicks of
  ``test_maps: labelled``) and verdicts given; the click share of the train frames;
- **pose error of each group of train frames** (:mod:`hoi.objpose.errors`; the translation is the camera-frame
  distance in cm to the true translation as the annotation camera sees the same image, its depth scaled by the
  ratio of the annotation camera's focal length to the world camera's, which a video does not give):
  ``clicked`` (poses solved from clicks), ``reviewed`` (reviewed and accepted), ``unreviewed`` (the model's,
  accepted without review), ``wrongly accepted`` (reviewed and accepted, but over the reviewer's rotation or
  outline bound), and the test frames' model poses;
- **the reviewer's flag recall**: of the reviewed frames over the bounds, the share flagged wrong.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hoi.geometry.camera import annotation_intrinsics
from hoi.io import atomic_path, read_table
from hoi.objects import load_template
from hoi.objpose.errors import pose_errors, true_camera_poses
from hoi.tables import detections as det_table
from hoi.tables import loop as lt
from hoi.tables import truth as truth_table
from hoi.tables.select import read_videos


def _group_stats(errors: np.ndarray) -> dict:
    """``errors (n, 3)``: rotation deg, translation cm, outline px."""
    if not len(errors):
        return {"frames": 0}
    rot, trans, px = errors.T
    return {
        "frames": int(len(errors)),
        "rotation_deg_median": float(np.median(rot)),
        "translation_cm_median": float(np.median(trans)),
        "outline_px_median": float(np.median(px)),
        "over_20deg_or_10px": float(np.mean((rot > 20) | (px > 10))),
    }


class _Truth:
    """Truth rows by frame, and a pose's errors against them."""

    def __init__(self, template, truth: dict[str, str]):
        self.template = template
        self.tables = read_videos(truth, truth_table.SCHEMA)
        self.pos = {v: {int(f): j for j, f in enumerate(t["frame_id"])} for v, t in self.tables.items()}

    def errors(self, video: str, frame_id: int, R, t, K) -> np.ndarray:
        tab = self.tables[video]
        j = self.pos[video][int(frame_id)]
        row = {k: tab[k][j] for k in ("cam_R", "cam_T", "obj_R", "obj_t", "obj_scale", "K", "width", "height")}
        rot, px = pose_errors(self.template, R, t, K, row, int(row["width"]), int(row["height"]))
        _, tt = true_camera_poses({k: np.asarray(row[k])[None] for k in ("cam_R", "cam_T", "obj_R", "obj_t")})
        # the true translation as the annotation camera sees the same image: depth scaled by the focal lengths' ratio
        t_seen = tt[0] * np.array([1.0, 1.0, float(np.asarray(K)[0]) / float(np.asarray(row["K"])[0])])
        trans = float(np.linalg.norm(np.asarray(t) - t_seen) * 100) if np.isfinite(t).all() else float("inf")
        return np.array([rot, trans, px])


def loop_metrics(
    category: str,
    states: list[str],
    tasks: list[str],
    answers: list[str],
    detections: dict[str, str],
    truth: dict[str, str],
    reviewer: dict,
    fov_deg: float,
    out: str | Path,
) -> dict:
    """Score the loop (module docstring). ``states``, ``tasks``, ``answers``: every round's, in order;
    ``detections``: the loop's merged tables ``{"train": path, "test": path}``; ``truth``: ``{video: path}``;
    ``reviewer``: its bounds (``rotation_deg``, ``outline_px``); ``fov_deg``: the annotation camera's."""
    template = load_template(category)
    truth_rows = _Truth(template, truth)
    bound = np.array([reviewer["rotation_deg"], np.inf, reviewer["outline_px"]])
    st = [json.loads(Path(s).read_text()) for s in states]

    # human actions, and the reviewer against the truth of what it reviewed
    clicks = verdicts = wrong_truth = flagged_wrong = 0
    for tpath, apath in zip(tasks, answers):
        tk, _ = lt.read(tpath, lt.TASKS)
        an, _ = lt.read(apath, lt.ANSWERS)
        if not len(an["video"]):
            continue
        clicks += int(np.isfinite(np.asarray(an["clicks"])[:, :, 0]).any(1).sum())
        tpos = {(str(v), int(f)): i for i, (v, f) in enumerate(zip(tk["video"], tk["frame_id"]))}
        for v, f, kind, verdict in zip(an["video"], an["frame_id"], an["kind"], an["verdict"]):
            if kind != "review":
                continue
            verdicts += 1
            i = tpos[(str(v), int(f))]
            e = truth_rows.errors(str(v), int(f), tk["R"][i], tk["t"][i], tk["K"][i])
            if (e > bound).any():
                wrong_truth += 1
                flagged_wrong += verdict == "wrong"

    groups = {}
    for split in ("train", "test"):
        d, _ = read_table(detections[split], det_table.SCHEMA, det_table.VERSION)
        rows = {"clicked": [], "reviewed": [], "model": [], "wrongly_accepted": []}
        for i, (v, f) in enumerate(zip(d["video"], d["frame_id"])):
            src = d["loop_source"][i]
            if src == "none":
                continue
            tab = truth_rows.tables[str(v)]
            j = truth_rows.pos[str(v)][int(f)]
            K = annotation_intrinsics(int(tab["width"][j]), int(tab["height"][j]), fov_deg)
            e = truth_rows.errors(str(v), int(f), d["est_obj_R"][i], d["est_obj_t"][i], K)
            rows[src].append(e)
            if src == "reviewed" and (e > bound).any():
                rows["wrongly_accepted"].append(e)
        if split == "train":
            for name, key in (("clicked", "clicked"), ("reviewed", "reviewed"), ("unreviewed", "model")):
                groups[name] = _group_stats(np.asarray(rows[key]).reshape(-1, 3))
            groups["wrongly_accepted"] = _group_stats(np.asarray(rows["wrongly_accepted"]).reshape(-1, 3))
            accepted = np.asarray(rows["reviewed"] + rows["model"]).reshape(-1, 3)
            groups["accepted"] = _group_stats(accepted)
        else:
            groups["test_model"] = _group_stats(np.asarray(rows["model"]).reshape(-1, 3))
    n_train = int(st[-1]["train_frames"]) if st else 0
    n_clicked = groups["clicked"]["frames"]
    result = {
        "category": category,
        "rounds_run": int(sum(not s.get("passed_through") for s in st)),
        "stopped_round": st[-1].get("stopped_round") if st else None,
        "flagged_share_by_round": [s.get("flagged_share") for s in st if not s.get("passed_through")],
        "train_frames": n_train,
        "clicks": int(clicks),
        "frames_clicked": int(n_clicked),
        "verdicts": int(verdicts),
        "click_share": n_clicked / n_train if n_train else float("nan"),
        "reviewed_wrong": int(wrong_truth),
        "flag_recall": flagged_wrong / wrong_truth if wrong_truth else float("nan"),
        "groups": groups,
    }
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(result, indent=1))
    return result


def loop_summary(paths: list[str], out: str | Path) -> str:
    """The loop's table (markdown) from each category's :func:`loop_metrics` record."""
    recs = [json.loads(Path(p).read_text()) for p in paths]

    def g(r, name, key):
        v = r["groups"].get(name, {}).get(key)
        return "-" if v is None else (f"{v:.1f}" if key != "over_20deg_or_10px" else f"{100 * v:.0f}%")

    lines = [
        "## Human-in-the-loop object annotation (simulated annotator and reviewer: not people)",
        "",
        "Frames clicked (round 0 and corrections) and verdicts given; the pose error of each group of train frames "
        "against the truth (median rotation deg / translation cm / outline px; share over 20 deg or 10 px); the "
        "reviewer's flag recall on the reviewed frames over its bounds. `clicked` is what clicking every frame "
        "gives a frame.",
        "",
        "| category | rounds | train frames | clicked | click share | verdicts | flag recall | clicked | reviewed "
        "| unreviewed | wrongly accepted | accepted > 20 deg / 10 px | test (model) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in recs:
        cells = [
            f"{g(r, n, 'rotation_deg_median')} / {g(r, n, 'translation_cm_median')} / {g(r, n, 'outline_px_median')}"
            f" ({r['groups'].get(n, {}).get('frames', 0)})"
            for n in ("clicked", "reviewed", "unreviewed", "wrongly_accepted")
        ]
        test = r["groups"].get("test_model", {})
        lines.append(
            f"| {r['category']} | {r['rounds_run']} | {r['train_frames']} | {r['frames_clicked']} "
            f"| {100 * r['click_share']:.1f}% | {r['verdicts']} | {r['flag_recall']:.2f} | "
            + " | ".join(cells)
            + f" | {g(r, 'accepted', 'over_20deg_or_10px')} | {g(r, 'test_model', 'rotation_deg_median')} / "
            f"{g(r, 'test_model', 'translation_cm_median')} ({test.get('frames', 0)}) |"
        )
    lines += [
        "",
        "Targets (set for a world of 64 train videos x 12 frames, config/loop.yaml): at most 15% of the train frames "
        "clicked; accepted frames' median rotation error at most 1.5x the clicked frames'; at most 3% of accepted "
        "frames over 20 deg or 10 px.",
        "",
    ]
    for r in recs:
        acc, clk = r["groups"].get("accepted", {}), r["groups"].get("clicked", {})
        checks = [("click share <= 15%", r["click_share"] <= 0.15)]
        if acc.get("frames"):
            checks += [
                (
                    "accepted median <= 1.5x clicked",
                    acc["rotation_deg_median"] <= 1.5 * clk.get("rotation_deg_median", 0.0),
                ),
                ("accepted > 20 deg / 10 px <= 3%", acc["over_20deg_or_10px"] <= 0.03),
            ]
        verdicts = [f"{n}: {'met' if ok else 'not met'}" for n, ok in checks]
        if not acc.get("frames"):  # every frame clicked: the accepted frames' targets do not apply
            verdicts.append("no accepted frame")
        lines.append(f"- {r['category']}: " + "; ".join(verdicts))
    text = "\n".join(lines) + "\n"
    with atomic_path(out) as tmp:
        Path(tmp).write_text(text)
    return text
