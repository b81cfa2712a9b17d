"""Diagnostic (reads the synthetic world's truth): the loop's object pose model on held-out train frames.

Trains the pose model (:func:`hoi.objpose.train.train_pose_model`) on the first ``--train`` clicked frames of a
finished loop round (``loop/{category}/r{N}/labels.parquet``: poses solved from the simulated annotator's clicks,
the labels the loop itself trains on) and predicts ``--eval`` other train frames nobody clicked, scored against the
truth: symmetry-aware rotation, outline px, and the share the simulated reviewer would pass (rotation <= 15 deg and
outline <= 8 px). ``--set key=value`` overrides a training setting (:class:`hoi.objpose.train.TrainSettings`) or,
with ``predict.``, a prediction one; compare rungs one change at a time::

    python benchmarks/diagnose_pose_model.py --results results-loop --category cello --round 3
    python benchmarks/diagnose_pose_model.py --results results-loop --category cello --round 3 --set steps=2400
"""

from __future__ import annotations

import argparse
import glob
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from hoi.config import load_config_file
from hoi.loop.stage import LoopSettings, _training_frames, load_split
from hoi.metrics.loop import _Truth
from hoi.objects import load_template
from hoi.objpose.predict import predict_frames
from hoi.objpose.targets import CoordinateFrame
from hoi.objpose.train import TrainSettings, train_pose_model
from hoi.settings.run import RunSettings
from hoi.tables import loop as lt


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True)
    ap.add_argument("--category", required=True)
    ap.add_argument("--round", type=int, default=3)
    ap.add_argument("--train", type=int, default=150, help="clicked frames to train on")
    ap.add_argument("--eval", type=int, default=150, help="unclicked train frames to score")
    ap.add_argument("--config", nargs="+", default=["config/config.yaml", "config/loop.yaml"], help="in the repo")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--in-sample", action="store_true", help="also score the frames it trained on (diagnostic)")
    a = ap.parse_args()
    repo = Path(__file__).resolve().parents[1]
    cfg = load_config_file(
        repo / a.config[0], repo / "workflow/schemas/config.schema.yaml", [repo / p for p in a.config[1:]]
    )
    loop = LoopSettings.from_dict(RunSettings(cfg).loop(a.category), cfg["seed"])
    train_s, pred_s = loop.train, loop.predict
    for kv in a.set:
        k, v = kv.split("=", 1)
        if k.startswith("predict."):
            pred_s = replace(pred_s, **{k[8:]: _value(v)})
        else:
            train_s = replace(train_s, **{k: _value(v)})
    pred_s = replace(pred_s, crop_size=train_s.crop_size)
    root, c = a.results, a.category
    frames = {p.split("/")[-1][:-8]: p for p in glob.glob(f"{root}/frames/{c}/*.parquet")}
    split = load_split(f"{root}/loop/{c}/inputs/train.parquet", frames, loop.fov_deg)
    labels, _ = lt.read(f"{root}/loop/{c}/r{a.round}/labels.parquet", lt.LABELS)
    # every clicked frame of the round stays out of the held-out set, however many of them train
    clicked = set(zip(map(str, labels["video"]), map(int, labels["frame_id"])))
    n = min(a.train, len(labels["video"]))
    labels = {k: (v[:n] if not isinstance(v, list) else v[:n]) for k, v in labels.items()}
    tpl = load_template(c)
    frame = CoordinateFrame.of(tpl)
    t0 = time.perf_counter()
    model, info = train_pose_model(_training_frames(tpl, frame, split, labels), train_s, desc=f"pose model {c}")
    ok = [i for i in np.flatnonzero(split.eligible()) if split.keys()[i] not in clicked]
    ok = list(np.random.default_rng(0).permutation(ok)[: a.eval])
    cols = split.cols
    truth = _Truth(tpl, {v: f"{root}/world/{c}/train.truth.parquet" for v in set(map(str, cols["video"]))})
    reviewer = cfg["loop"]["reviewer"]
    changed = {k: v for k, v in asdict(train_s).items() if v != asdict(TrainSettings())[k]}
    index = split.index()
    trained = [index[k] for k in zip(map(str, labels["video"]), map(int, labels["frame_id"]))]
    groups = [("held-out", ok)]
    if a.in_sample:  # the model on the frames it trained on: the model without its generalisation gap
        groups.append(("in-sample", trained))
    for name, rows in groups:
        preds = predict_frames(
            model,
            tpl,
            frame,
            [split.images[i] for i in rows],
            [split.object_masks[i] for i in rows],
            [split.person_masks[i] for i in rows],
            cols["keypoints"][rows],
            cols["keypoint_conf"][rows],
            cols["object_box"][rows],
            split.K[rows],
            pred_s,
            protocol=loop.protocol,
        )
        err = np.array([truth.errors(*split.keys()[i], p.R, p.t, split.K[i]) for i, p in zip(rows, preds)])
        rot, px = err[:, 0], err[:, 2]
        passed = (rot <= reviewer["rotation_deg"]) & (px <= reviewer["outline_px"])
        print(
            f"{c} r{a.round} train {n} {name} {len(rows)} {changed or 'defaults'} {a.set}: rotation median "
            f"{np.median(rot):.1f} deg, outline median {np.median(px[np.isfinite(px)]):.1f} px, reviewer passes "
            f"{passed.mean():.0%}, PnP failed {np.mean(~np.isfinite(rot)):.0%}, {time.perf_counter() - t0:.0f} s "
            f"(loss {info['final_loss']:.3f})",
            flush=True,
        )
    # the labels themselves against the truth: the floor a model trained on them is measured against
    lab = np.array(
        [
            truth.errors(
                *split.keys()[i], np.asarray(R, np.float64).reshape(3, 3), np.asarray(t, np.float64), split.K[i]
            )
            for i, R, t in zip(trained, labels["R"], labels["t"])
        ]
    )
    print(
        f"{c} r{a.round} the {len(lab)} labels themselves: rotation median {np.median(lab[:, 0]):.1f} deg, "
        f"outline median {np.median(lab[:, 2]):.1f} px"
    )


if __name__ == "__main__":
    main()
