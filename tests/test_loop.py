"""The human-in-the-loop object annotation as a user runs it (target ``loop``, then ``data.object_annotation:
loop``): what its stages may read (no object estimate, no map, clicks only where asked, no test video in a
training job), the simulated person's rules, identical reruns, and the loop's annotations feeding the DAG."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from dag import ROOT, snakemake, write_config
from scipy.spatial.transform import Rotation
from test_workflow import planned_inputs

from hoi.io import read_table, write_table
from hoi.loop.stage import LoopSettings, loop_inputs
from hoi.objpose.errors import true_camera_poses
from hoi.synth.annotator import answer_tasks
from hoi.tables import detections as det_table
from hoi.tables import loop as lt

CATEGORIES = ("basketball", "skateboard")


def _keys(t) -> list[tuple[str, int]]:
    return [(str(v), int(f)) for v, f in zip(t["video"], t["frame_id"])]


def _rounds(res, c):
    return sorted(int(p.name[1:]) for p in (res / "loop" / c).glob("r[0-9]*"))


def test_loop_runs_and_its_inputs_hold_no_object_estimate_map_or_clicks(tiny_loop):
    tmp, _ = tiny_loop
    res = tmp / "results"
    summary = (res / "loop/summary.md").read_text()
    assert all(f"| {c} |" in summary for c in CATEGORIES) and "not people" in summary
    for c in CATEGORIES:
        for split in ("train", "test"):
            cols, _ = read_table(res / f"loop/{c}/inputs/{split}.parquet", lt.INPUTS)
            assert set(cols) == set(lt.INPUT_COLUMNS)
        producer, _ = read_table(res / f"world/{c}/train.detections.parquet", det_table.SCHEMA)
        assert {"est_obj_R", "correspondence", "object_clicks"} <= set(producer)  # what the inputs left out


def test_people_click_only_the_frames_the_loop_asked_for(tiny_loop):
    tmp, _ = tiny_loop
    res = tmp / "results"
    for c in CATEGORIES:
        producer, _ = read_table(res / f"world/{c}/train.detections.parquet", det_table.SCHEMA)
        ppos = {k: i for i, k in enumerate(_keys(producer))}
        for r in _rounds(res, c):
            tasks_path = (
                res / f"loop/{c}/start.tasks.parquet" if r == 0 else res / f"loop/{c}/r{r - 1}/review.tasks.parquet"
            )
            tasks, _ = lt.read(tasks_path, lt.TASKS)
            ans, _ = lt.read(res / f"loop/{c}/r{r}/answers.parquet", lt.ANSWERS)
            assert _keys(ans) == _keys(tasks)
            for i, k in enumerate(_keys(ans)):
                asked = ans["kind"][i] == "click" or ans["verdict"][i] == "wrong"
                if asked:  # the world's own click model: the producer's clicks of that frame
                    np.testing.assert_array_equal(ans["clicks"][i], producer["object_clicks"][ppos[k]])
                else:
                    assert not np.isfinite(ans["clicks"][i][:, 0]).any()
        # the labelled frames are exactly the clicked ones with enough clicks to solve (the solver's min_clicks: a
        # person may see fewer of an object's keypoints)
        last = _rounds(res, c)[-1]
        labels, _ = lt.read(res / f"loop/{c}/r{last}/labels.parquet", lt.LABELS)
        latest = {}
        for r in _rounds(res, c):
            a, _ = lt.read(res / f"loop/{c}/r{r}/answers.parquet", lt.ANSWERS)
            for i, k in enumerate(_keys(a)):
                n = int(np.isfinite(a["clicks"][i][:, 0]).sum())
                if n:
                    latest[k] = n
        min_clicks = LoopSettings().solver["min_clicks"]
        assert set(_keys(labels)) == {k for k, n in latest.items() if n >= min_clicks}


def test_review_serves_the_least_confident_frames_nobody_has_seen(tiny_loop):
    tmp, _ = tiny_loop
    res = tmp / "results"
    for c in CATEGORIES:
        pred, _ = lt.read(res / f"loop/{c}/r0/predictions.train.parquet", lt.PREDICTIONS)
        tasks, _ = lt.read(res / f"loop/{c}/r0/review.tasks.parquet", lt.TASKS)
        labels, _ = lt.read(res / f"loop/{c}/r0/labels.parquet", lt.LABELS)
        inputs, _ = lt.read(res / f"loop/{c}/inputs/train.parquet", lt.INPUTS)
        assert _keys(inputs) == _keys(pred)
        ok = np.isfinite(inputs["object_box"]).all(1) & np.isfinite(inputs["person_box"]).all(1)
        cand = [(pred["score"][i], i) for i, k in enumerate(_keys(pred)) if k not in set(_keys(labels)) and ok[i]]
        want = [_keys(pred)[i] for _, i in sorted(cand)[: len(tasks["video"])]]
        assert _keys(tasks) == want and len(want) > 0
        np.testing.assert_array_equal(np.diff(tasks["score"]) >= 0, True)


def test_the_loop_never_overwrites_the_producer_and_merges_its_own_poses(tiny_loop):
    tmp, _ = tiny_loop
    res = tmp / "results"
    for c in CATEGORIES:
        last = _rounds(res, c)[-1]
        labels, _ = lt.read(res / f"loop/{c}/r{last}/labels.parquet", lt.LABELS)
        test_pred, _ = lt.read(res / f"loop/{c}/r{last}/predictions.test.parquet", lt.PREDICTIONS)
        for split in ("train", "test"):
            merged, _ = read_table(res / f"loop/{c}/{split}.detections.parquet", det_table.SCHEMA)
            producer, _ = read_table(res / f"world/{c}/{split}.detections.parquet", det_table.SCHEMA)
            mpos = {k: i for i, k in enumerate(_keys(merged))}
            assert set(mpos) == set(_keys(producer))
            np.testing.assert_array_equal(merged["est_betas"], producer["est_betas"])  # the body estimate kept
            if split == "train":
                for j, k in enumerate(_keys(labels)):
                    assert merged["loop_source"][mpos[k]] == "clicked"
                    np.testing.assert_array_equal(merged["est_obj_R"][mpos[k]], labels["R"][j])
            else:
                assert not np.isfinite(merged["object_clicks"][:, :, 0]).any()  # no test frame was clicked
                for j, k in enumerate(_keys(test_pred)):
                    np.testing.assert_array_equal(merged["est_obj_R"][mpos[k]], test_pred["R"][j])
                    assert merged["correspondence"][mpos[k]] == test_pred["correspondence"][j]


def test_rerunning_a_round_gives_identical_tables(tiny_loop, tmp_path):
    tmp, cfg = tiny_loop
    copy = tmp_path / "checkout"
    shutil.copytree(tmp, copy, symlinks=True)
    cfg2 = write_config(copy / "config.yaml", "results")
    target = "results/loop/skateboard/r0/predictions.train.parquet"
    before = {
        f: read_table(copy / f"results/loop/skateboard/r0/{f}", s)[0]
        for f, s in (
            ("labels.parquet", lt.LABELS),
            ("predictions.train.parquet", lt.PREDICTIONS),
            ("predictions.test.parquet", lt.PREDICTIONS),
        )
    }
    model = copy / "results/loop/skateboard/r0/model.pt"
    trained = model.stat().st_mtime_ns
    rules = ("loop_train", "loop_predict")
    snakemake(target, "-R", *rules, "--allowed-rules", *rules, config_file=cfg2, cwd=copy)
    assert model.stat().st_mtime_ns > trained  # trained again
    for f, s in (
        ("labels.parquet", lt.LABELS),
        ("predictions.train.parquet", lt.PREDICTIONS),
        ("predictions.test.parquet", lt.PREDICTIONS),
    ):
        after, _ = read_table(copy / f"results/loop/skateboard/r0/{f}", s)
        for k, v in before[f].items():
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(after[k], v, err_msg=f"{f}: {k}")
            else:
                assert list(after[k]) == list(v), f"{f}: {k}"


def test_no_loop_training_job_lists_a_test_video(tmp_path):
    from hoi.config import load_config_file, world_settings
    from hoi.synth.split import synthetic_videos

    cfg = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    test_videos = {
        c: {v for v, s in synthetic_videos(world_settings(cfg, c)["videos"], cfg["seed"], c).items() if s == "test"}
        for c in cfg["categories"]
    }

    def test_files(inputs):
        bad = []
        for p in inputs:
            parts = p.split("/")
            c = next((x for x in parts if x in test_videos), None)
            if c and (parts[-1].split(".")[0] in test_videos[c] or "test" in parts[-1].split(".")):
                bad.append(p)
        return bad

    jobs = planned_inputs(snakemake("-n", "loop", results=str(tmp_path / "r")))
    train_jobs = [i for r, i in jobs if r == "loop_train"]
    assert len(train_jobs) == 8 * cfg["loop"]["max_rounds"]
    assert all(test_files(i) == [] for i in train_jobs)
    predict_jobs = [i for r, i in jobs if r == "loop_predict"]  # the check sees them where they are listed
    assert all(test_files(i) for i in predict_jobs)


def test_loop_mode_dag_reads_the_loops_tables(tmp_path):
    cfg = write_config(tmp_path / "c.yaml", tmp_path / "r", **{"data.object_annotation": "loop"})
    jobs = planned_inputs(snakemake("-n", config_file=cfg))
    annotate = [i for r, i in jobs if r == "annotate"]
    fits = [i for r, i in jobs if r == "fit"]
    assert annotate and fits
    for i in annotate:
        assert any(p.endswith("train.detections.parquet") and "/loop/" in p for p in i)
        assert not any("/world/" in p and "detections" in p for p in i)
    for i in fits:
        assert any(p.endswith("test.detections.parquet") and "/loop/" in p for p in i)


# ---- the simulated person, and what reaches the loop


def _videos(res, c):
    cols, _ = read_table(res / f"world/{c}/train.detections.parquet", det_table.SCHEMA)
    return sorted(set(cols["video"]))


def test_corrupting_the_truth_elsewhere_changes_no_decision(tiny_loop, tmp_path):
    """The loop's inputs are the same whatever the producer's object estimate, maps and clicks say, and the
    simulated annotator's answers are the same whatever the truth and clicks of frames nobody asked for say."""
    tmp, _ = tiny_loop
    res = tmp / "results"
    c = "skateboard"
    vids = _videos(res, c)
    det, meta = read_table(res / f"world/{c}/train.detections.parquet", det_table.SCHEMA)
    tru, tmeta = read_table(res / f"world/{c}/train.truth.parquet", "truth")
    frames = {v: str(res / f"frames/{c}/{v}.parquet") for v in vids}
    tasks, _ = lt.read(res / f"loop/{c}/r0/review.tasks.parquet", lt.TASKS)
    asked = set(_keys(tasks))
    rng = np.random.default_rng(0)
    bad_det = dict(det)
    for k in ("est_obj_R", "est_obj_t"):
        bad_det[k] = rng.normal(size=det[k].shape)
    bad_det["correspondence"] = [b""] * len(det["video"])
    other = np.asarray([k not in asked for k in _keys(det)])
    bad_det["object_clicks"] = np.where(
        other[:, None, None], rng.normal(size=det["object_clicks"].shape), det["object_clicks"]
    )
    bad_tru = dict(tru)
    for k in ("obj_R", "obj_t", "cam_R", "cam_T"):
        bad_tru[k] = np.where(other.reshape(-1, *[1] * (tru[k].ndim - 1)), rng.normal(size=tru[k].shape), tru[k])
    write_table(tmp_path / "det.parquet", bad_det, det_table.SCHEMA, det_table.VERSION, meta)
    write_table(tmp_path / "truth.parquet", bad_tru, "truth", 1, tmeta)
    ok = {v: str(res / f"world/{c}/train.detections.parquet") for v in vids}
    bad = {v: str(tmp_path / "det.parquet") for v in vids}
    for d, name in ((ok, "a"), (bad, "b")):
        loop_inputs(d, frames, vids, tmp_path / f"inputs_{name}.parquet", c)
    a, _ = lt.read(tmp_path / "inputs_a.parquet", lt.INPUTS)
    b, _ = lt.read(tmp_path / "inputs_b.parquet", lt.INPUTS)
    for k in a:
        same = np.array_equal(a[k], b[k], equal_nan=True) if isinstance(a[k], np.ndarray) else list(a[k]) == list(b[k])
        assert same, k
    rev = {"rotation_deg": 15.0, "outline_px": 8.0, "lapse_rate": 0.1}
    truth_ok = {v: str(res / f"world/{c}/train.truth.parquet") for v in vids}
    truth_bad = {v: str(tmp_path / "truth.parquet") for v in vids}
    path = str(res / f"loop/{c}/r0/review.tasks.parquet")
    answer_tasks(c, path, ok, truth_ok, rev, 0, str(tmp_path / "ans_a.parquet"))
    answer_tasks(c, path, bad, truth_bad, rev, 0, str(tmp_path / "ans_b.parquet"))
    x, _ = lt.read(tmp_path / "ans_a.parquet", lt.ANSWERS)
    y, _ = lt.read(tmp_path / "ans_b.parquet", lt.ANSWERS)
    assert list(x["verdict"]) == list(y["verdict"])
    np.testing.assert_array_equal(x["clicks"], y["clicks"])


def test_simulated_reviewer_judges_what_an_overlay_shows_and_lapses_at_its_rate(tiny_loop, tmp_path):
    tmp, _ = tiny_loop
    res = tmp / "results"
    c = "skateboard"
    vids = _videos(res, c)
    tru, _ = read_table(res / f"world/{c}/train.truth.parquet", "truth")
    keep = np.flatnonzero(np.asarray(tru["visible_object_px"]) > 150)[:6]
    R, t = true_camera_poses({k: tru[k][keep] for k in ("cam_R", "cam_T", "obj_R", "obj_t")})
    # the true pose drawn with the true camera and size: right; turned by 40 deg about the object's centre: wrong
    K = tru["K"][keep]
    scale = tru["obj_scale"][keep]
    turn = Rotation.from_rotvec([0, np.radians(40), 0]).as_matrix()

    def tasks(Rs):
        n = len(keep)
        return {
            "video": [str(v) for v in np.asarray(tru["video"])[keep]],
            "frame_id": np.asarray(tru["frame_id"])[keep],
            "kind": ["review"] * n,
            "score": np.zeros(n),
            "R": Rs,
            "t": t,
            "K": K,
            "clicks": np.full((n, 24, 3), np.nan),
        }

    det = {v: str(res / f"world/{c}/train.detections.parquet") for v in vids}
    truth = {v: str(res / f"world/{c}/train.truth.parquet") for v in vids}
    if not np.allclose(scale, 1.0):
        pytest.skip("the tiny world's objects are not at their template size")
    out = {}
    for name, Rs, lapse in (("right", R, 0.0), ("turned", turn @ R, 0.0), ("lapsing", turn @ R, 1.0)):
        lt.write(tmp_path / f"{name}.tasks.parquet", tasks(Rs), lt.TASKS, {"category": c, "round": 1})
        rev = {"rotation_deg": 15.0, "outline_px": 8.0, "lapse_rate": lapse}
        answer_tasks(
            c, str(tmp_path / f"{name}.tasks.parquet"), det, truth, rev, 0, str(tmp_path / f"{name}.a.parquet")
        )
        out[name], _ = lt.read(tmp_path / f"{name}.a.parquet", lt.ANSWERS)
    assert set(out["right"]["verdict"]) == {"correct"}
    assert set(out["turned"]["verdict"]) == {"wrong"}
    assert np.isfinite(out["turned"]["clicks"][:, :, 0]).any(1).all()  # a wrong frame is clicked
    assert set(out["lapsing"]["verdict"]) == {"correct"}


def test_loop_settings_refuse_what_they_do_not_know():
    with pytest.raises(ValueError, match="unknown keys"):
        LoopSettings.from_dict({"sead_fraction": 0.1}, 0)
    with pytest.raises(ValueError, match="test_maps"):
        LoopSettings.from_dict({"test_maps": "truth"}, 0)


def test_with_a_person_the_dag_stops_at_each_round_and_takes_the_export(tiny_loop, tmp_path):
    """annotator labelstudio: the first run writes round 0 as a Label Studio import and stops with what to do; a
    JSON export placed at loop.exports/{category}/r0.json (here written by the test in Label Studio's format, a
    stand-in for a person's: it clicks the outline the world rendered) is the next run's input."""
    from hoi.review.tasks import keypoint_item

    tmp, _ = tiny_loop
    copy = tmp_path / "checkout"
    shutil.copytree(tmp, copy, symlinks=True)
    exports = tmp_path / "exports"
    cfg = write_config(
        copy / "config.yaml", "results", **{"loop.annotator": "labelstudio", "loop.exports": str(exports)}
    )
    target = "results/loop/basketball/r0/answers.parquet"
    shutil.rmtree(copy / "results/loop/basketball/r0")
    proc = snakemake(target, config_file=cfg, cwd=copy, check=False)
    assert proc.returncode != 0
    log = (copy / "results/logs/loop_answers/basketball/r0.log").read_text()
    assert "the loop waits for a person" in log and str(exports / "basketball/r0.json") in log
    round_dir = copy / "results/loop/basketball/r0/labelstudio"
    tasks = json.loads((round_dir / "tasks.json").read_text())
    assert tasks and (round_dir / "tasks.xml").read_text().count("<Label ") == 1  # the ball's one part
    assert all((copy / "results" / t["data"]["image"].split("?d=")[1]).is_file() for t in tasks)
    producer, _ = read_table(copy / "results/world/basketball/train.detections.parquet", det_table.SCHEMA)
    ppos = {f"{v}/{int(f)}": i for i, (v, f) in enumerate(zip(producer["video"], producer["frame_id"]))}
    names = ("ball",)
    export = []
    for i, t in enumerate(tasks):
        c = producer["object_clicks"][ppos[t["data"]["key"]]]
        result = [keypoint_item(u, v, names[int(p)], 192, 192, id=f"k{j}") for j, (u, v, p) in enumerate(c) if p >= 0]
        export.append({"id": i + 1, "data": t["data"], "annotations": [{"id": i + 1, "result": result}]})
    (exports / "basketball").mkdir(parents=True)
    (exports / "basketball/r0.json").write_text(json.dumps(export))
    snakemake(target, config_file=cfg, cwd=copy)
    ans, _ = lt.read(copy / target, lt.ANSWERS)
    for i, k in enumerate(_keys(ans)):
        np.testing.assert_allclose(ans["clicks"][i], producer["object_clicks"][ppos[f"{k[0]}/{k[1]}"]], atol=0.01)


def test_loop_metrics_count_what_the_tables_hold(tiny_loop):
    tmp, _ = tiny_loop
    res = tmp / "results"
    for c in CATEGORIES:
        m = json.loads((res / f"loop/{c}/metrics.json").read_text())
        last = _rounds(res, c)[-1]
        labels, _ = lt.read(res / f"loop/{c}/r{last}/labels.parquet", lt.LABELS)
        merged, _ = read_table(res / f"loop/{c}/train.detections.parquet", det_table.SCHEMA)
        reviews = sum(
            list(lt.read(res / f"loop/{c}/r{r}/answers.parquet", lt.ANSWERS)[0]["kind"]).count("review")
            for r in _rounds(res, c)
        )
        assert m["frames_clicked"] == len(labels["video"]) == m["groups"]["clicked"]["frames"]
        assert m["verdicts"] == reviews
        src = list(merged["loop_source"])
        assert m["groups"]["reviewed"]["frames"] == src.count("reviewed")
        assert m["groups"]["unreviewed"]["frames"] == src.count("model")
        assert m["click_share"] == pytest.approx(len(labels["video"]) / m["train_frames"])
        assert 0 <= m["flag_recall"] <= 1 or m["reviewed_wrong"] == 0


def test_labelled_test_maps_come_from_clicks_on_the_test_frames(tiny_loop, tmp_path):
    """loop.test_maps: labelled (the paper's protocol, a reference rung): every sampled test frame is clicked with
    the world's clicks and its map is the template rendered at the pose solved from them; the start pose stays the
    model's."""
    from hoi.tables.correspondence import decode_correspondence

    tmp, _ = tiny_loop
    copy = tmp_path / "checkout"
    shutil.copytree(tmp, copy, symlinks=True)
    cfg = write_config(copy / "config.yaml", "results", **{"loop.test_maps": "labelled"})
    target = "results/loop/skateboard/test.detections.parquet"
    rounds = sorted((copy / "results/loop/skateboard").glob("r*/*.parquet")) + sorted(
        (copy / "results/loop/skateboard").glob("r*/model.pt")
    )
    before = {p: p.stat().st_mtime_ns for p in rounds}
    snakemake(target, config_file=cfg, cwd=copy)
    # the test maps are the test frames' business: no train round (start, train, predict) runs again
    assert rounds and {p: p.stat().st_mtime_ns for p in rounds} == before
    merged, meta = read_table(copy / target, det_table.SCHEMA)
    producer, _ = read_table(copy / "results/world/skateboard/test.detections.parquet", det_table.SCHEMA)
    inputs, _ = lt.read(copy / "results/loop/skateboard/inputs/test.parquet", lt.INPUTS)
    pred, _ = lt.read(copy / "results/loop/skateboard/r1/predictions.test.parquet", lt.PREDICTIONS)
    assert meta["loop"]["test_maps"] == "labelled"
    mpos = {k: i for i, k in enumerate(_keys(merged))}
    ppos = {k: i for i, k in enumerate(_keys(pred))}
    for k in _keys(inputs):
        i = mpos[k]
        np.testing.assert_array_equal(merged["object_clicks"][i], producer["object_clicks"][i])
        np.testing.assert_array_equal(merged["est_obj_R"][i], pred["R"][ppos[k]])
        if merged["correspondence"][i]:
            mask, _ = decode_correspondence(merged["correspondence"][i])
            assert mask.sum() >= 4
            assert merged["correspondence"][i] != pred["correspondence"][ppos[k]]
    assert sum(bool(merged["correspondence"][mpos[k]]) for k in _keys(inputs)) >= len(_keys(inputs)) // 2


def test_the_summary_judges_each_target_and_leaves_out_what_does_not_apply(tmp_path):
    """The targets' lines, against the targets written out: clicked share <= 15%; accepted median rotation <= 1.5x
    the clicked frames'; <= 3% of accepted frames over 20 deg or 10 px. With every frame clicked (no accepted
    frame) the accepted frames' targets are not judged."""
    import json

    from hoi.metrics.loop import loop_summary

    def group(frames, rot, over):
        return {
            "frames": frames,
            "rotation_deg_median": rot,
            "translation_cm_median": 1.0,
            "outline_px_median": 1.0,
            "over_20deg_or_10px": over,
        }

    def record(category, share, groups):
        return {
            "category": category,
            "rounds_run": 2,
            "train_frames": 100,
            "frames_clicked": int(100 * share),
            "verdicts": 10,
            "click_share": share,
            "flag_recall": 0.9,
            "groups": groups,
        }

    recs = [
        record("cello", 0.12, {"clicked": group(12, 10.0, 0.0), "accepted": group(88, 14.0, 0.02)}),
        record("skateboard", 0.30, {"clicked": group(30, 10.0, 0.0), "accepted": group(70, 16.0, 0.5)}),
        record("violin", 1.0, {"clicked": group(100, 10.0, 0.0)}),
    ]
    paths = []
    for r in recs:
        paths.append(tmp_path / f"{r['category']}.json")
        paths[-1].write_text(json.dumps(r))
    text = loop_summary([str(p) for p in paths], tmp_path / "summary.md")
    lines = {line.split(":")[0][2:]: line for line in text.splitlines() if line.startswith("- ")}
    assert lines["cello"].count(": met") == 3
    assert "click share <= 15%: not met" in lines["skateboard"]
    assert "accepted median <= 1.5x clicked: not met" in lines["skateboard"]  # 16 > 1.5 x 10
    assert "accepted > 20 deg / 10 px <= 3%: not met" in lines["skateboard"]
    assert lines["violin"].endswith("click share <= 15%: not met; no accepted frame")


def test_accepted_poses_train_the_next_model_unless_clicked_since(monkeypatch):
    from hoi.loop import stage

    eye = np.eye(3)
    pred = {
        "video": ["v0", "v0", "v1", "v1", "v2"],
        "frame_id": np.array([0, 1, 0, 1, 0]),
        "R": np.stack([eye, 2 * eye, 3 * eye, np.full((3, 3), np.nan), 5 * eye]),
        "t": np.arange(15, dtype=float).reshape(5, 3),
        "accepted": np.array([1, -1, -1, 2, 0]),
    }
    monkeypatch.setattr(stage.lt, "read", lambda path, schema: (pred, {}))
    answered = {
        ("v0", 1): {"kind": "review", "verdict": "correct", "clicks": None},  # accepted now
        ("v1", 0): {"kind": "review", "verdict": "wrong", "clicks": None},  # flagged: not a label
        ("v1", 1): {"kind": "review", "verdict": "correct", "clicks": None},  # accepted, but no pose
    }
    labels = {"video": ["v2"], "frame_id": np.array([0])}  # clicked since it was accepted
    got = stage._accepted_poses({"predictions": "p"}, answered, labels)
    # naive: every accepted (earlier or now) frame with a finite pose that nobody clicked
    want = [
        i
        for i in range(5)
        if (pred["accepted"][i] >= 0 or (pred["video"][i], pred["frame_id"][i]) == ("v0", 1))
        and np.isfinite(pred["R"][i]).all()
        and (pred["video"][i], pred["frame_id"][i]) != ("v2", 0)
    ]
    assert got["video"] == [pred["video"][i] for i in want] == ["v0", "v0"]
    np.testing.assert_array_equal(got["R"], pred["R"][want])
    np.testing.assert_array_equal(got["t"], pred["t"][want])
    assert stage._accepted_poses(None, answered, labels) is None
