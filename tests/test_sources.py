"""One input contract for every source: the world's own manifest reproduces its run bit for bit, and a user's
videos with a COCO-style export run through the fits (no truth: no metrics)."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from dag import ROOT, snakemake, write_config

from hoi.data.coco import COCO17_TO_SMPL22
from hoi.io import read_table
from hoi.objects import load_template
from hoi.tables import read_manifest, unpack_mask, write_manifest

pytestmark = pytest.mark.slow


def test_the_worlds_manifest_reproduces_the_default_run_bit_for_bit(tiny_run, tmp_path):
    """data.source: manifest on the manifest the world wrote: no job of the world, and for its category (one of the
    tiny world's two, for the test's time) the same metric records (every error, bit for bit; the timings aside)
    and the same summary rows."""
    import pandas as pd

    checkout, _ = tiny_run
    manifest = checkout / "results/world/manifest.csv"
    cfg = write_config(
        tmp_path / "c.yaml",
        tmp_path / "r",
        categories=["skateboard"],
        data={"source": "manifest", "manifest": str(manifest), "wildhoi_root": None},
    )
    plan = snakemake("-n", config_file=cfg, cwd=checkout)
    assert "world" not in {line.split()[1] for line in plan.stdout.splitlines() if line.startswith("rule ")}
    snakemake(config_file=cfg, cwd=checkout)
    refs = sorted((checkout / "results/metrics").glob("*/skateboard.json"))  # the fitted methods and the init
    assert len(refs) >= 4

    def errors(path):  # the record without its timings
        return {k: v for k, v in json.loads(path.read_text()).items() if "seconds" not in k}

    for ref in refs:
        assert errors(tmp_path / "r/metrics" / ref.parent.name / ref.name) == errors(ref), ref
    rows = [pd.read_csv(p / "metrics/summary.csv") for p in (tmp_path / "r", checkout / "results")]
    rows = [t[t["category"] == "skateboard"].reset_index(drop=True) for t in rows]
    pd.testing.assert_frame_equal(*rows)
    # the frames jobs decoded the video files the manifest names
    assert (tmp_path / "r/frames/skateboard/v000.parquet").exists() and not (tmp_path / "r/world").exists()


def _rle(mask):
    """Uncompressed COCO RLE (column-major runs, background first)."""
    flat = mask.T.reshape(-1).astype(np.int8)
    change = np.flatnonzero(np.diff(np.concatenate([[0], flat, [1 - flat[-1]]])))
    return {"size": list(mask.shape), "counts": np.diff(np.concatenate([[0], change])).tolist()}


def _coco_export(det: dict, rows, W: int, H: int, parts) -> dict:
    """A COCO-style export of one video, as a user's tools would write it, from the world's detections."""
    images, anns = [], []
    for n, i in enumerate(rows):
        fid = int(det["frame_id"][i])
        images.append({"id": 1000 + n, "frame_id": fid, "width": W, "height": H, "file_name": f"{fid:06d}.jpg"})
        kp = np.zeros((17, 3))
        for smpl, coco in COCO17_TO_SMPL22.items():
            kp[coco] = (*det["keypoints"][i][smpl], det["keypoint_conf"][i][smpl])
        for cat, which in ((1, "person"), (2, "object")):
            box = det[f"{which}_box"][i]
            if not np.isfinite(box).all():
                continue
            a = {"image_id": 1000 + n, "category_id": cat, "bbox": [*box[:2], *(box[2:] - box[:2])], "score": 0.9}
            if det[f"{which}_mask"][i]:
                a["segmentation"] = _rle(unpack_mask(det[f"{which}_mask"][i], H, W))
            if which == "person":
                a["keypoints"] = kp.reshape(-1).tolist()
            else:
                clicks = det["object_clicks"][i]
                a["object_points"] = [[float(u), float(v), parts[int(p)]] for u, v, p in clicks if p >= 0]
            anns.append(a)
    return {
        "images": images,
        "annotations": anns,
        "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "skateboard"}],
    }


def _reencode(src, dst):
    """The video as Motion-JPEG in an AVI container (another codec and container than the world's)."""
    cap = cv2.VideoCapture(str(src))
    fps = cap.get(cv2.CAP_PROP_FPS)
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    w = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"MJPG"), fps, (frames[0].shape[1], frames[0].shape[0]))
    for f in frames:
        w.write(f)
    w.release()
    return len(frames), frames[0].shape[0], frames[0].shape[1]


def test_own_videos_with_a_coco_export_run_through_the_fits(tiny_run, tmp_path):
    """A user's videos (MJPEG AVI) and COCO-style exports (no body or object estimate, no correspondence map,
    no truth), converted with the command line and listed in a manifest: frames, annotations, occlusion, KNN,
    flow and the fits run; there are no metrics, and no job that learns lists a test video's file."""
    checkout, _ = tiny_run
    world = checkout / "results/world/skateboard"
    parts = list(load_template("skateboard").part_names)
    data = tmp_path / "my_data"
    (data / "clips").mkdir(parents=True)
    entries = []
    for e in read_manifest(world / "manifest.csv", ["skateboard"]).entries["skateboard"].values():
        det, _ = read_table(e.detections, "detections")
        rows = [i for i, v in enumerate(det["video"]) if v == e.video]
        n, H, W = _reencode(e.path, data / f"clips/{e.video}.avi")
        assert n == len(rows)
        export = data / f"coco/{e.video}.json"
        export.parent.mkdir(exist_ok=True)
        export.write_text(json.dumps(_coco_export(det, rows, W, H, parts)))
        out = data / f"detections/{e.video}.parquet"
        cmd = [sys.executable, "-m", "hoi.data.coco", str(export), str(out), "--video", e.video]
        subprocess.run(cmd + ["--category", "skateboard"], check=True, capture_output=True, cwd=ROOT)
        entries.append(dict(category="skateboard", video=e.video, path=data / f"clips/{e.video}.avi", split=e.split))
        entries[-1]["detections"] = out
    write_manifest(data / "manifest.csv", entries)
    cfg = write_config(
        tmp_path / "c.yaml",
        tmp_path / "r",
        categories=["skateboard"],
        data={"source": "manifest", "manifest": str(data / "manifest.csv"), "wildhoi_root": None},
        **{"fit.run": ["ours"]},  # the full method only (the test's time)
    )
    plan = snakemake("-n", config_file=cfg, cwd=checkout)
    test = [e["video"] for e in entries if e["split"] == "test"]
    learning = {"knn", "flow", "mean_occlusion"}
    job, listed = None, {}
    for line in plan.stdout.splitlines():
        if line.startswith("rule "):
            job = line.split()[1].rstrip(":")
        elif line.startswith("    input: ") and job in learning:
            listed.setdefault(job, []).extend(p.strip() for p in line[len("    input: ") :].split(","))
    assert set(listed) == learning
    assert not [p for ps in listed.values() for p in ps if any(v in p for v in test) or p.endswith("/test")], listed
    snakemake(config_file=cfg, cwd=checkout)
    res = tmp_path / "r"
    assert not (res / "metrics").exists()  # no truth, no metrics
    fit, meta = read_table(res / "fit/ours/skateboard.parquet", "fit")
    assert len(fit["video"]) > 0 and set(fit["video"]) <= set(test)
    assert np.isfinite(fit["obj_t"]).all() and np.isfinite(fit["betas"]).all()
    # the body started from the mean shape (facing the way the shoulders say), the object from the clicks alone
    kept = [
        read_table(res / f"annotations/skateboard/{e['split']}/{e['video']}.parquet", "annotations")[0]["kept"].mean()
        for e in entries
    ]
    assert sum(k > 0 for k in kept) > len(entries) / 2, kept  # most videos (on the tiny world: 3 of 5)


def test_a_release_in_the_wildhoi_layout_runs_through_the_metrics(tmp_path):
    """data.source: wildhoi on a fixture in the release's layout (pickles, masks, frame images, a split file and
    test annotations): import, frames from the image folders, occlusion, KNN, flow, fits and metrics all run; the
    metrics score the test-annotated frames against the test annotations."""
    from test_wildhoi import CAT, OBJ, _track, _write_track

    from hoi.body.anny_body import AnnyBody

    rng = np.random.default_rng(3)
    template = load_template(CAT)
    root = tmp_path / "wildhoi"
    vids = {f"{i:04d}": ("test" if i == 4 else "train") for i in range(8)}
    for v, split in vids.items():
        track = _track(
            rng,
            template,
            [f"{i:06d}" for i in range(5)],
            annotate={0, 1, 2} if split == "test" else None,
            image_size=(640, 480),
            masks=True,
        )
        for f in track:  # the Anny body's shape parameters (the real release's are SMPL-X's: body.kind smplx)
            f["betas"] = f["betas"][: AnnyBody.num_betas]
            if "ann" in f:
                f["ann"]["betas"] = f["ann"]["betas"][: AnnyBody.num_betas]
        _write_track(root, v, "000", track, image_size=(640, 480))
    split = {OBJ: {s: [v for v, sp in vids.items() if sp == s[:-7]] for s in ("train_videos", "test_videos")}}
    (root / "train_test_split.json").write_text(json.dumps(split))
    cfg = write_config(
        tmp_path / "c.yaml",
        tmp_path / "r",
        categories=[CAT],
        data={"source": "wildhoi", "wildhoi_root": str(root), "manifest": None},
        **{"fit.run": ["isolation", "ours"]},
    )
    snakemake(config_file=cfg)
    res = tmp_path / "r"
    assert (res / "metrics/summary.md").exists() and (res / f"frames/{CAT}/0004_000.parquet").exists()
    rec = json.loads((res / f"metrics/ours/{CAT}.json").read_text())
    assert rec["frames"] == 3 and rec["frames_skipped"] == {}  # the three test-annotated frames
    truth, _ = read_table(res / f"wildhoi/{CAT}/test.truth.parquet", "truth")
    assert truth["frame_id"].tolist() == [0, 1, 2] and np.allclose(truth["obj_scale"], 1.1)  # the annotations


def _behave_config(tmp_path, root, model):
    """config/behave.yaml's settings on the tiny test config, for the fixture's one object and SMPL+H model."""
    import yaml

    from hoi.config import deep_merge

    behave = yaml.safe_load((ROOT / "config/behave.yaml").read_text())
    path = write_config(tmp_path / "c.yaml", tmp_path / "r")
    cfg = yaml.safe_load(path.read_text())
    cfg = deep_merge(cfg, {k: behave[k] for k in ("annotate", "knn", "flow", "fit")})
    cfg |= {
        "categories": ["boxsmall"],
        "body": {"kind": "smplh", "model_path": str(model), "cache_dir": None},
        "data": {"source": "behave", "behave_root": str(root), "manifest": None},
    }
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_a_dataset_in_the_behave_layout_runs_through_the_behave_table(tmp_path):
    """data.source: behave on a fixture in BEHAVE's layout (two sequences, two Kinects, four key frames, a small box
    scan, a self-written SMPL+H model) with config/behave.yaml's settings: the dry run plans every stage and lists
    no test file in a model-building job; the run writes metrics/behave.md with this run's four rows (frame counts
    and the BEHAVE-protocol errors of the metric records) beside the paper's quoted numbers."""
    from behave_fixture import write_behave_fixture
    from test_workflow import _test_video_files, planned_inputs

    root, model = tmp_path / "behave", tmp_path / "SMPLH_MALE.pkl"
    write_behave_fixture(root, model)
    cfg = _behave_config(tmp_path, root, model)
    jobs = planned_inputs(snakemake("-n", config_file=cfg))
    rules = {r for r, _ in jobs}
    assert rules >= {"import_behave", "extract_frames", "annotate", "knn_variant", "flow", "fit", "behave_table"}
    assert _test_video_files(jobs, {"boxsmall": ["Date02_Sub02_boxsmall_lift"]}) == {}
    flow = [i for r, i in jobs if r == "flow"]
    assert any(p.endswith("behave/boxsmall/train.truth.parquet") for p in flow[0])  # GT-rendered 2D, as the paper
    assert all(
        any(p.endswith("knn/oracle/boxsmall.parquet") for p in i) for r, i in jobs if r in ("flow", "flow_variant")
    )
    snakemake(config_file=cfg)
    res = tmp_path / "r"
    table = (res / "metrics/behave.md").read_text()
    records = {m: json.loads((res / f"metrics/{m}/boxsmall.json").read_text()) for m in ("isolation", "phosa", "ours")}
    records["ours_sup_3d"] = json.loads((res / "metrics/ours_sup_3d/boxsmall.json").read_text())
    for m, label in (
        ("isolation", "isolation"),
        ("phosa", "PHOSA (adapted)"),
        ("ours", "Ours"),
        ("ours_sup_3d", "Ours"),
    ):
        r = records[m]["metrics"]
        row = f"| {label}{' (no prior)' if m == 'isolation' else ''} | `{m}` |"
        line = next(ln for ln in table.splitlines() if ln.startswith(row))
        assert line.endswith(f"| {r['behave_smpl_cm']:.2f} | {r['behave_object_cm']:.2f} |")
    assert "| 3D |" in table and "| 2D (KNN) |" in table
    assert "Quoted from the paper" in table and "| StackFLOW | 3D | 4.79 | 9.12 |" in table
    assert "no PHOSA part pairs for boxsmall" in table
    assert records["ours"]["frames"] >= 6  # of the test sequence's 8 Kinect views of key frames
    truth, _ = read_table(res / "behave/boxsmall/test.truth.parquet", "truth")
    assert len(truth["frame_id"]) == 8 and set(truth["split"]) == {"test"}
