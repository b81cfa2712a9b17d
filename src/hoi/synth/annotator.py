"""A simulated person for the human-in-the-loop object annotation (:mod:`hoi.loop`): the synthetic world's
annotator and reviewer. **A simulation, not a person**: it is one of the two places truth enters the loop (the
loop's stages reach it only through its answers table, :data:`hoi.tables.loop.ANSWERS`), and it sees the truth
only where a person would see it.

- **The annotator** clicks a requested frame with the world's own click model: the clicks the world drew for that
  frame in the config's click protocol (:func:`hoi.synth.clicks.simulate_clicks`: by default the paper's visible
  part keypoints, noise and all, none where the person covers them), which are the producer's ``object_clicks``.
  Frames nobody asked for are never read.
- **The reviewer** looks at the model's pose drawn over the frame and says "wrong" when a person would see it is
  wrong: the symmetry-aware rotation error over ``rotation_deg`` (15), or the drawn outline more than
  ``outline_px`` (8) off the object's true outline (the mean distance between the two outlines' pixels, both
  ways; the outline of the pose under review is drawn with the annotation camera, the true one with the true
  camera, as the overlay and the frame show them). Depth along the ray cannot be seen in an overlay, so it is not
  judged. The reviewer **lapses** at ``lapse_rate``: that share of the wrong frames, drawn at random, is passed as
  correct. A frame flagged wrong is then clicked, as the annotator would (the correction).
"""

from __future__ import annotations

import numpy as np

from hoi.objects import load_template
from hoi.objpose.errors import pose_errors
from hoi.seeding import rng as make_rng
from hoi.tables import detections as det_table
from hoi.tables import loop as lt
from hoi.tables import truth as truth_table
from hoi.tables.select import read_videos


def answer_tasks(
    category: str,
    tasks_path: str,
    detections: dict[str, str],
    truth: dict[str, str],
    settings: dict,
    seed: int,
    out: str,
) -> dict:
    """Answer a round's tasks (:data:`hoi.tables.loop.TASKS`) as the simulated person, into ``out``
    (:data:`hoi.tables.loop.ANSWERS`). ``detections``, ``truth``: the world's tables ``{video: path}``;
    ``settings``: ``rotation_deg``, ``outline_px``, ``lapse_rate``. Returns counts for the log."""
    tasks, meta = lt.read(tasks_path, lt.TASKS)
    template = load_template(category)
    rnd = int(meta.get("round", 0))
    vids = sorted(set(tasks["video"]))
    det = read_videos({v: detections[v] for v in vids}, det_table.SCHEMA, det_table.VERSION)
    tru = (
        read_videos({v: truth[v] for v in vids}, truth_table.SCHEMA)
        if any(k == "review" for k in tasks["kind"])
        else {}
    )
    r = make_rng(seed, "reviewer", category, rnd)
    n, m = len(tasks["video"]), tasks["clicks"].shape[1] if len(tasks["video"]) else 0
    out_cols = {
        "video": list(tasks["video"]),
        "frame_id": np.asarray(tasks["frame_id"], np.int64),
        "kind": list(tasks["kind"]),
        "verdict": [""] * n,
        "clicks": np.full((n, m, 3), np.nan),
        "annotator": ["simulated"] * n,
    }
    out_cols["clicks"][:, :, 2] = -1
    counts = {"click": 0, "correct": 0, "wrong": 0, "lapses": 0}
    for i, (v, f, kind) in enumerate(zip(tasks["video"], tasks["frame_id"], tasks["kind"])):
        d = det[v]
        j = int(np.flatnonzero(np.asarray(d["frame_id"]) == int(f))[0])
        click = kind == "click"
        if kind == "review":
            tr = tru[v]
            jt = int(np.flatnonzero(np.asarray(tr["frame_id"]) == int(f))[0])
            row = {k: tr[k][jt] for k in ("cam_R", "cam_T", "obj_R", "obj_t", "obj_scale", "K", "width", "height")}
            rot, px = pose_errors(
                template, tasks["R"][i], tasks["t"][i], tasks["K"][i], row, int(row["width"]), int(row["height"])
            )
            wrong = rot > settings["rotation_deg"] or px > settings["outline_px"]
            lapse = bool(r.random() < settings["lapse_rate"])
            if wrong and lapse:
                counts["lapses"] += 1
                wrong = False
            out_cols["verdict"][i] = "wrong" if wrong else "correct"
            counts[out_cols["verdict"][i]] += 1
            click = wrong
        elif kind != "click":
            raise ValueError(f"{tasks_path}: unknown task kind {kind!r}")
        if click:
            c = np.asarray(d["object_clicks"][j], float)
            k = min(m, len(c))
            out_cols["clicks"][i, :k] = c[:k]
            counts["click"] += kind == "click"
    lt.write(out, out_cols, lt.ANSWERS, {"category": category, "round": rnd, "annotator": "simulated"})
    return counts
