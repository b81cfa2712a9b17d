"""The DAG as a user drives it: dry runs, a tiny full run, reruns, targeted invalidation, bad configs and videos."""

import dataclasses
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from dag import ROOT, SNAKEMAKE, planned_jobs, snakemake, write_config

from hoi.tables import read_manifest


def test_bad_config_fails_before_any_job_with_the_schema_message(tmp_path):
    cfg = write_config(tmp_path / "bad.yaml", tmp_path / "r", **{"world.defaults.fps": -1, "categories": ["sofa"]})
    proc = snakemake("-n", config_file=cfg, check=False)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert "world.defaults.fps: -1 is less than or equal to the minimum of 0" in out
    assert "'sofa' is not one of" in out
    assert not (tmp_path / "r").exists()


def test_default_dag_lists_every_stage():
    jobs = planned_jobs(snakemake("-n", results="/tmp/hoi-never-written"))
    assert jobs["world"] == 8 and jobs["contact_sheet"] == 8
    assert jobs["extract_frames"] == 8 * 40  # 32 train and 8 test videos per category
    assert jobs["annotate"] == 8  # one job per category
    assert jobs["fit"] == 8 * 3 and jobs["metrics"] == 8 * 3 and jobs["summary"] == 1  # isolation, phosa, ours
    assert jobs["initial_estimate"] == 8 and jobs["init_metrics"] == 8  # the shared initial estimate, scored once


def test_heavy_rules_declare_resources_a_profile_can_raise():
    """Every heavy job carries its memory and runtime, and a profile's set-resources reaches the flow's GPU
    request and every category's annotate job (one rule with a category wildcard: what a cluster profile places
    jobs by)."""
    proc = snakemake("-n", "--set-resources", "flow:gpu=1", "annotate:mem_mb=7777", results="/tmp/hoi-never-written")
    res, rule = {}, None
    for ln in proc.stdout.splitlines():
        if ln.startswith(("rule ", "localrule ")):
            rule = ln.split()[1].rstrip(":")
        elif ln.strip().startswith("resources:") and rule:
            res.setdefault(rule, []).append(ln.strip())
    for heavy in ("world", "annotate", "knn", "flow", "fit", "metrics", "mean_occlusion"):
        assert "mem_mb=" in res[heavy][0] and "runtime=" in res[heavy][0], (heavy, res.get(heavy))
    assert "gpu=1" in res["flow"][0] and "gpu=0" in res["fit"][0], (res["flow"], res["fit"])
    assert len(res["annotate"]) == 8 and all("mem_mb=7777" in r for r in res["annotate"]), res["annotate"]


def test_tiny_run_outputs_tracking_and_nothing_to_redo(tiny_run):
    import mlflow

    tmp, cfg = tiny_run
    res = tmp / "results"
    for c in ("basketball", "skateboard"):
        assert (res / f"world/{c}/contact_sheet.png").stat().st_size > 1000
        assert len(list((res / f"frames/{c}").glob("*.parquet"))) == 5
    assert planned_jobs(snakemake("-n", config_file=cfg, cwd=tmp)) == {}
    client = mlflow.MlflowClient(f"sqlite:///{res / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("hoi-test").experiment_id])
    rules = sorted(r.data.tags["rule"] for r in runs)
    assert rules.count("world") == 2 and rules.count("frames") == 10 and rules.count("annotate") == 2
    annotate = next(r for r in runs if r.data.tags["rule"] == "annotate" and r.data.tags["category"] == "skateboard")
    assert {"kept", "v000.kept", "v004.occlusion_frames"} <= set(annotate.data.metrics)  # means and per video
    assert all(r.info.status == "FINISHED" for r in runs)
    fitted = sorted((r.data.tags["method"], r.data.tags["category"]) for r in runs if r.data.tags["rule"] == "metrics")
    assert fitted == sorted((m, c) for m in ("isolation", "ours", "phosa") for c in ("basketball", "skateboard"))
    assert all("translation_cm" in r.data.metrics for r in runs if r.data.tags["rule"] == "metrics")


def _current_and_superseded_runs(res: Path):
    """The store's active runs by job, and its deleted (superseded) runs."""
    import mlflow
    from mlflow.entities import ViewType

    client = mlflow.MlflowClient(f"sqlite:///{res / 'mlflow.db'}")
    exp = client.get_experiment_by_name("hoi-test").experiment_id
    active = client.search_runs([exp], run_view_type=ViewType.ACTIVE_ONLY, max_results=10000)
    deleted = client.search_runs([exp], run_view_type=ViewType.DELETED_ONLY, max_results=10000)
    return [r.data.tags["job"] for r in active], deleted


def _jobs_with_records(res: Path) -> list[str]:
    from hoi.tracking import job_key

    records = res / "tracking/records"
    return sorted(job_key(records, p) for p in records.rglob("*.json") if not p.name.endswith(".failed.json"))


def test_mlflow_holds_one_current_run_per_job_after_a_run_and_after_a_rerun(tiny_run, tmp_path):
    """Counted against the jobs that record a run (their records, declared outputs): one current run each; a
    forced rerun of one fit (and so of its metrics and tables) replaces the two jobs' runs, whose old runs are
    kept deleted and marked superseded, in a moved copy of the checkout too."""
    tmp, _ = tiny_run
    res = tmp / "results"
    jobs = _jobs_with_records(res)
    rules = {j.split("/")[0] for j in jobs}
    assert {"world", "frames", "annotate", "knn", "flow", "fit", "metrics", "initial_estimate", "init_metrics"} <= rules
    current, deleted = _current_and_superseded_runs(res)
    assert sorted(current) == jobs and not deleted
    moved = tmp_path / "moved"
    shutil.copytree(tmp, moved, symlinks=True)
    snakemake("--forcerun=results/fit/ours/skateboard.parquet", config_file=moved / "config.yaml", cwd=moved)
    current, deleted = _current_and_superseded_runs(moved / "results")
    assert sorted(current) == _jobs_with_records(moved / "results") == jobs
    assert sorted(r.data.tags["job"] for r in deleted) == ["fit/ours/skateboard", "metrics/ours/skateboard"]
    new = {r.data.tags["job"]: r.info.run_id for r in _active(moved / "results")}
    assert all(r.data.tags["superseded_by"] == new[r.data.tags["job"]] for r in deleted)


def _active(res: Path):
    import mlflow

    client = mlflow.MlflowClient(f"sqlite:///{res / 'mlflow.db'}")
    return client.search_runs([client.get_experiment_by_name("hoi-test").experiment_id], max_results=10000)


def test_tracking_store_and_checkout_moves_rerun_nothing(tiny_run, tmp_path):
    """Where the jobs' runs are tracked and where the checkout lives never rerun a job."""
    import os

    tmp, cfg = tiny_run
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{tmp_path / 'shared.db'}"}
    assert planned_jobs(snakemake("-n", config_file=cfg, cwd=tmp, env=env)) == {}
    other = write_config(
        tmp / "uri.yaml",
        "results",
        **{"tracking.uri": f"sqlite:///{tmp_path / 'other.db'}", "tracking.experiment": "elsewhere"},
    )
    assert planned_jobs(snakemake("-n", config_file=other, cwd=tmp)) == {}
    moved = tmp_path / "moved"
    shutil.copytree(tmp, moved, symlinks=True)  # the whole checkout with its results and Snakemake's metadata
    assert planned_jobs(snakemake("-n", config_file=moved / "config.yaml", cwd=moved)) == {}
    # the control: a changed setting does rerun, in the moved checkout too
    changed = write_config(moved / "c.yaml", "results", **{"fit.methods.ours": {"virtual_cameras": 3}})
    assert planned_jobs(snakemake("-n", config_file=changed, cwd=moved)).get("fit") == 2


def _chromium():
    """Headless Chromium, installed with apt-get when missing (as root); None where that cannot be done."""
    import os

    from hoi.viz.report_check import find_browser

    if find_browser() is None and hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=600, env=env)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], capture_output=True, timeout=900, env=env)
    return find_browser()


def test_report_is_self_contained_and_renders_in_a_browser(tiny_run):
    from hoi.viz.report_check import ReportError, check_report, external_references

    tmp, cfg = tiny_run
    report = tmp / "results/report.html"
    snakemake("--report", str(report), config_file=cfg, cwd=tmp)
    html = report.read_text(errors="replace")
    assert external_references(html) == []
    assert external_references('<script src="https://cdn.example/x.js"></script><a href="https://x.org">x</a>') == [
        "<script src=https://cdn.example/x.js>"
    ]  # the check sees a network load (and not a plain link)
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium and no way to install it here (apt-get as root)")
    check_report(
        report,
        [
            "Tables",
            "Qualitative",
            "Mean occlusion",
            "KNN",
            "Flows",
            "World",
            "hoi: monocular human-object reconstruction",
        ],
        browser,
    )
    with pytest.raises(ReportError, match="lacks"):
        check_report(report, ["a text no report shows"], browser)


def test_kill_9_of_the_workflow_mid_dag_reruns_only_the_incomplete_jobs(tiny_run, tmp_path):
    """kill -9 of the whole workflow (Snakemake and its jobs) after the first flow: the rerun (after
    ``--unlock``) plans no job that had finished, reruns the killed ones, and ends with the uninterrupted run's
    tables. The run starts from a copy of the tiny run with its learning stages and everything after them removed
    (the KNN groupings, flows, fits and metrics), so the kill lands in the middle of what remains."""
    import os
    import signal
    import time

    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)  # the checkout with its results and Snakemake's metadata
    for stage in ("knn", "flow", "fit", "metrics", "done"):
        shutil.rmtree(tmp / "results" / stage, ignore_errors=True)
    cfg = tmp / "config.yaml"
    base = SNAKEMAKE + ["--snakefile", str(tmp / "Snakefile"), "--configfile", str(cfg)]
    proc = subprocess.Popen(
        base + ["--workflow-profile", str(tmp / "workflow/profiles/default")],
        cwd=tmp,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    t0 = time.time()
    while not list((tmp / "results/flow").glob("*.pt")) and time.time() - t0 < 500 and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, "the workflow ended before its first flow"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    subprocess.run(base + ["--unlock"], cwd=tmp, capture_output=True, check=True, timeout=120)
    plan = subprocess.run(
        base + ["-n", "--workflow-profile", str(tmp / "workflow/profiles/default")],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=300,
    )
    jobs = planned_jobs(plan)
    flowed = [p.name.split(".")[0] for p in (tmp / "results/flow").glob("*.pt")]
    assert not {"world", "extract_frames", "annotate", "mean_occlusion"} & set(jobs), jobs  # finished before
    knns = [wc for r, wc in _planned_rule_wildcards(plan) if r == "knn"]
    # a flow had started, so its KNN grouping had finished: kept (the flow itself may be the killed job)
    assert flowed and not any(f"category={c}" in wc for c in flowed for wc in knns), (flowed, knns)
    assert jobs.get("fit", 0) > 0 and jobs.get("summary") == 1, jobs
    reasons, rule = set(), None
    for ln in plan.stdout.splitlines():
        if ln.startswith(("rule ", "localrule ")):
            rule = ln.split()[1].rstrip(":")
        elif "reason:" in ln and rule != "all":  # the target rule itself is always "forced"
            reasons.add(ln.split("reason:")[1].split(":")[0].strip())
    # "Forced execution": the killed jobs, which the profile's rerun-incomplete reruns
    allowed = {
        "Missing output files",
        "Incomplete output files",
        "Input files updated by another job",
        "Forced execution",
    }
    assert reasons <= allowed, reasons  # nothing reruns for another reason, nothing partial is taken as done
    rerun = subprocess.run(
        base + ["--workflow-profile", str(tmp / "workflow/profiles/default")],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert (tmp / "results/metrics/summary.csv").read_bytes() == (ref / "results/metrics/summary.csv").read_bytes()


def test_tiny_run_tables_and_figures(tiny_run):
    import json

    tmp, _ = tiny_run
    res = tmp / "results"
    md = (res / "metrics/summary.md").read_text()
    main = md.split("## Main comparison")[1].split("### BEHAVE")[0]
    assert "| phosa |" in main and "| ours |" in main  # the tiny config's full method (m = 2) is the main row
    for m in ("isolation", "phosa", "ours"):
        rec = json.loads((res / f"metrics/{m}/skateboard.json").read_text())
        assert rec["method"] == m and rec["frames"] > 0 and rec["metrics"]["translation_cm"] > 0
        assert (res / f"metrics/{m}/skateboard.png").stat().st_size > 5000


def test_changing_one_method_reruns_that_method_only(tiny_run):
    tmp, _ = tiny_run
    cfg = write_config(tmp / "method.yaml", "results", **{"fit.methods.ours": {"virtual_cameras": 3}})
    jobs = planned_jobs(snakemake("-n", config_file=cfg, cwd=tmp))
    assert jobs == {"fit": 2, "metrics": 2, "summary": 1, "all": 1}, jobs


def _planned_wildcards(proc) -> list[str]:
    return [line.split("wildcards:")[1].strip() for line in proc.stdout.splitlines() if "wildcards:" in line]


def _planned_rule_wildcards(proc) -> list[tuple[str, str]]:
    """``(rule, wildcards)`` of every planned job of a dry run."""
    out, rule = [], None
    for line in proc.stdout.splitlines():
        if line.startswith(("rule ", "localrule ")):
            rule = line.split()[1].rstrip(":")
        elif "wildcards:" in line and rule:
            out.append((rule, line.split("wildcards:")[1].strip()))
    return out


def test_deleting_one_video_reruns_that_job_only(tiny_run):
    tmp, cfg = tiny_run
    frames = tmp / "results/frames/skateboard/v002.parquet"
    kept = frames.with_name("v002.parquet.kept")
    frames.rename(kept)  # the shared run is restored after: other tests read its frames
    try:
        proc = snakemake("-n", config_file=cfg, cwd=tmp)
    finally:
        kept.rename(frames)
    jobs = planned_jobs(proc)
    assert jobs["extract_frames"] == 1 and jobs["annotate"] == 1  # that video's frames, its category's annotation
    assert "world" not in jobs
    for wc in _planned_wildcards(proc):  # nothing of another video or category
        assert "category=skateboard" in wc and ("video=" not in wc or "video=v002" in wc), wc


def test_changing_one_category_reruns_that_category_only(tiny_run):
    tmp, _ = tiny_run
    cfg = write_config(tmp / "changed.yaml", "results", **{"world.per_category": {"skateboard": {"fps": 5}}})
    proc = snakemake("-n", config_file=cfg, cwd=tmp)
    jobs = planned_jobs(proc)
    assert jobs.get("world") == 1 and jobs.get("contact_sheet") == 1
    assert "category=skateboard" in proc.stdout and "category=basketball" not in proc.stdout


def _write_video(path, n=12, fps=6.0):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (64, 48))
    for i in range(n):
        w.write(np.full((48, 64, 3), 20 * i % 255, np.uint8))
    w.release()


def test_manifest_mode_keeps_going_past_a_broken_video(tmp_path):
    vids = tmp_path / "videos"
    vids.mkdir()
    _write_video(vids / "good1.mp4")
    _write_video(vids / "good2.mp4")
    (vids / "broken.mp4").write_bytes(b"\x00\x01 not a video at all" * 50)
    (tmp_path / "manifest.csv").write_text(
        "category,video,path,split\n"
        "cello,good1,videos/good1.mp4,train\n"
        "cello,broken,videos/broken.mp4,train\n"
        "cello,good2,videos/good2.mp4,test\n"
    )
    cfg = write_config(
        tmp_path / "config.yaml",
        tmp_path / "results",
        categories=["cello"],
        data={"source": "manifest", "manifest": str(tmp_path / "manifest.csv")},
    )
    proc = snakemake("--keep-going", config_file=cfg, check=False)
    assert proc.returncode != 0
    res = tmp_path / "results"
    assert (res / "frames/cello/good1.parquet").exists() and (res / "frames/cello/good2.parquet").exists()
    assert not (res / "frames/cello/broken.parquet").exists()
    log = (res / "logs/frames/cello/broken.log").read_text()
    assert "broken.mp4" in log and "not a" in log.lower()
    shutil.rmtree(res)


def _assert_same_tables(a_path, b_path, schema, exact=False):
    """Two tables' data column for column: bit for bit (NaN where NaN) with ``exact``, else to float32 rounding (a
    DAG job runs torch on its one thread, the test process on more, and matrix products round by thread count)."""
    from hoi.io import read_table

    a, meta_a = read_table(a_path, schema)
    b, meta_b = read_table(b_path, schema)
    assert set(a) == set(b) and meta_a.get("video") == meta_b.get("video")
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype.kind == "f" and exact:
            assert np.array_equal(x, y, equal_nan=True), (k, np.nanmax(np.abs(x - y)))
        elif x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-5, err_msg=k)
        else:
            assert x.tolist() == y.tolist(), k


def _entry(world, video):
    """The tiny world's manifest entry of a skateboard video."""
    return read_manifest(world / "manifest.csv", ["skateboard"]).entry("skateboard", video)


def _annotate_settings(category: str) -> dict:
    """The annotate job's settings of the default config, as the DAG's params build them (the click protocol
    included)."""
    from hoi.config import load_config_file
    from hoi.settings.run import RunSettings

    cfg = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    return RunSettings(cfg).stage("annotate", category)


def _video_rows(path, video, schema):
    """One video's rows of a per-frame table that holds several videos."""
    from hoi.tables import read_videos

    return read_videos({video: path}, schema)[video]


def _decoded_videos(tiny_run, folder, count=None) -> list:
    """The tiny run's first ``count`` (all) skateboard videos as an annotate job's :class:`VideoFiles`, their outputs
    in ``folder`` and their frames decoded again there, as the frames jobs did (a test that read the shared run's
    frames could meet one that another test has moved aside for a moment)."""
    from hoi.annotate.stage import VideoFiles
    from hoi.frames import extract_frames

    tmp, cfg = tiny_run
    world, fr = tmp / "results/world/skateboard", yaml.safe_load(cfg.read_text())["frames"]
    split = sorted(read_manifest(world / "manifest.csv", ["skateboard"])["skateboard"].items())[:count]
    videos = []
    for v, sp in split:
        e = _entry(world, v)
        extract_frames(e.path, folder / f"{v}.frames.parquet", fr["sample_fps"], fr["jpeg_quality"])
        ann, occ = folder / f"{v}.ann.parquet", folder / f"{v}.occ.parquet"
        videos.append(VideoFiles(v, sp, folder / f"{v}.frames.parquet", e.detections, ann, occ, e.truth))
    return videos


def test_category_annotate_job_matches_annotating_each_video_alone(tiny_run, tmp_path, anny_body):
    """The per-category job (detections read once, videos in a loop) writes what the per-video functions write."""
    import torch

    from hoi.annotate.pipeline import annotate_video_files
    from hoi.annotate.stage import VideoFiles, annotate_category_files
    from hoi.occlusion.jobs import video_occlusion

    res = tiny_run[0] / "results"
    settings = _annotate_settings("skateboard")
    world = res / "world/skateboard"
    split = read_manifest(world / "manifest.csv", ["skateboard"])["skateboard"]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as in the job, so that reductions run in the same order
    try:
        annotate_video_files(
            "skateboard",
            "v004",
            res / "frames/skateboard/v004.parquet",
            split["v004"],
            tmp_path / "ann.parquet",
            settings,
            anny_body,
            _video_rows(_entry(world, "v004").detections, "v004", "detections"),
            _video_rows(_entry(world, "v004").truth, "v004", "truth"),
        )
        video_occlusion("skateboard", tmp_path / "ann.parquet", tmp_path / "occ.parquet", anny_body)
    finally:
        torch.set_num_threads(threads)
    sp = split["v004"]
    _assert_same_tables(tmp_path / "ann.parquet", res / f"annotations/skateboard/{sp}/v004.parquet", "annotations")
    _assert_same_tables(tmp_path / "occ.parquet", res / f"occlusion/skateboard/{sp}/v004.parquet", "occlusion")

    broken = tmp_path / "v001.parquet"
    broken.write_bytes(b"not a parquet file")
    videos = [
        VideoFiles(
            "v001", "train", broken, _entry(world, "v001").detections, tmp_path / "a1.parquet", tmp_path / "o1.parquet"
        )
    ]
    with pytest.raises(RuntimeError, match=r"skateboard/v001 \(.*v001\.parquet\): annotation failed"):
        annotate_category_files("skateboard", videos, settings, anny_body)
    assert not (tmp_path / "a1.parquet").exists()


def test_batched_body_refit_annotates_a_category_as_one_video_at_a_time_does(tiny_run, tmp_path, anny_body):
    """The annotate job refits its videos' bodies in batches (REFIT_BATCH_FRAMES kept frames in the DAG): in
    batches of about 8 frames the category's annotation and occlusion tables are, bit for bit, those of each video
    refit alone, and both are the DAG's; every video is reported, in order."""
    from hoi.annotate.stage import REFIT_BATCH_FRAMES, annotate_category_files

    res = tiny_run[0] / "results"
    settings = _annotate_settings("skateboard")
    assert REFIT_BATCH_FRAMES > 8  # the DAG's batches are larger than this test's
    runs = {}
    for batch in (8, 0):
        (tmp_path / str(batch)).mkdir()
        videos = runs[batch] = _decoded_videos(tiny_run, tmp_path / str(batch))
        seen = []
        summaries = annotate_category_files(
            "skateboard", videos, settings, anny_body, lambda v, s: seen.append(v), batch
        )
        assert seen == [v.video for v in videos] and set(summaries) == set(seen)  # every video, in order
    for batched, alone in zip(runs[8], runs[0]):
        for kind, table in (("annotations", "annotations"), ("occlusion", "occlusion")):
            _assert_same_tables(getattr(batched, kind), getattr(alone, kind), table, exact=True)
            _assert_same_tables(
                getattr(batched, kind), res / f"{kind}/skateboard/{batched.split}/{batched.video}.parquet", table
            )
    videos = runs[8]

    # a video that cannot be read is named, and the videos prepared before it, still waiting for their batch, are
    # annotated and written all the same
    broken = tmp_path / "broken.parquet"
    broken.write_bytes(b"not a parquet file")
    out = tmp_path / "again"
    out.mkdir()
    again = [
        dataclasses.replace(v, annotations=out / f"{v.video}.ann.parquet", occlusion=out / f"{v.video}.occ.parquet")
        for v in videos
    ]
    again[2] = dataclasses.replace(again[2], frames=broken)
    with pytest.raises(RuntimeError, match=rf"skateboard/{again[2].video} \(.*broken\.parquet\): annotation failed"):
        annotate_category_files("skateboard", again, settings, anny_body, refit_batch_frames=1000)
    assert [v.annotations.exists() for v in again] == [True, True] + [False] * (len(again) - 2)


def test_a_failed_batch_of_body_refits_names_its_video(tiny_run, tmp_path, anny_body, monkeypatch):
    """A batch whose refit fails is refit one video at a time to name the culprit."""
    from hoi.annotate import pipeline
    from hoi.annotate.stage import annotate_category_files

    settings = _annotate_settings("skateboard")
    videos = _decoded_videos(tiny_run, tmp_path, 3)
    calls = []

    def batch_fails(*args, **kwargs):
        raise FloatingPointError("the batch diverged")

    def second_fails(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise FloatingPointError("this video diverges")
        return refit_body(*args, **kwargs)

    refit_body = pipeline.refit_body
    monkeypatch.setattr(pipeline, "refit_bodies", batch_fails)
    monkeypatch.setattr(pipeline, "refit_body", second_fails)
    with pytest.raises(
        RuntimeError, match=rf"skateboard/{videos[1].video} \(.*\): annotation failed: this video diverges"
    ):
        annotate_category_files("skateboard", videos, settings, anny_body, refit_batch_frames=1000)
    assert len(calls) == 2 and not any(v.annotations.exists() for v in videos)


def test_a_frame_with_nan_detections_is_dropped_from_its_video_with_the_reason(tiny_run, tmp_path, anny_body):
    from hoi.annotate.pipeline import annotate_video_files
    from hoi.io import read_table, write_table

    res = tiny_run[0] / "results"
    world = res / "world/skateboard"
    det, meta = read_table(_entry(world, "v004").detections, "detections")
    rows = [i for i, v in enumerate(det["video"]) if v == "v004"]
    ann, _ = read_table(res / f"annotations/skateboard/{_entry(world, 'v004').split}/v004.parquet", "annotations")
    kept_before = [int(f) for f, k in zip(ann["frame_id"], ann["kept"]) if k]
    assert len(kept_before) >= 2
    bad_frame, maskless = kept_before[:2]
    bad_row = next(i for i in rows if int(det["frame_id"][i]) == bad_frame)
    det["est_cam_T"] = np.array(det["est_cam_T"], dtype=np.float64)
    det["est_cam_T"][bad_row, 0] = np.nan
    det["object_mask"] = list(det["object_mask"])  # an export without the object's segmentation in one frame
    det["object_mask"][next(i for i in rows if int(det["frame_id"][i]) == maskless)] = b""
    write_table(tmp_path / "det.parquet", det, "detections", 1, meta)
    settings = _annotate_settings("skateboard")
    split = read_manifest(world / "manifest.csv", ["skateboard"])["skateboard"]["v004"]
    annotate_video_files(
        "skateboard",
        "v004",
        res / "frames/skateboard/v004.parquet",
        split,
        tmp_path / "ann.parquet",
        settings,
        anny_body,
        _video_rows(tmp_path / "det.parquet", "v004", "detections"),
    )
    out, _ = read_table(tmp_path / "ann.parquet", "annotations")
    by_frame = {int(f): (bool(k), r) for f, k, r in zip(out["frame_id"], out["kept"], out["drop_reason"])}
    assert by_frame[bad_frame] == (False, "detection field 'est_cam_T' not finite")
    assert by_frame[maskless] == (False, "no object mask")
    assert [f for f, (k, _) in by_frame.items() if k] == kept_before[2:]  # every other frame still annotated


def test_annotation_passes_every_configured_setting_to_the_solvers(tiny_run, anny_body, monkeypatch):
    """The body refit and the object pose solver get every annotate setting from the config, none from their own
    keyword defaults."""
    from hoi.annotate import pipeline
    from hoi.objpose import clicks as object_pose

    res = tiny_run[0] / "results"
    settings = _annotate_settings("skateboard")
    settings = {
        **settings,
        "body": {k: v * 2 for k, v in settings["body"].items()},  # none of them a default
        "object": {k: v if k == "min_clicks" else v + 1 for k, v in settings["object"].items()},
    }
    seen = {}

    class Stop(Exception):
        pass

    def spy(name, fn):
        def call(*args, **kwargs):
            seen[name] = kwargs
            if name == "object":
                raise Stop
            return fn(*args, **kwargs)

        return call

    monkeypatch.setattr(pipeline, "refit_body", spy("body", pipeline.refit_body))
    # the pipeline's own name for the solver (imported at the top of hoi.annotate.pipeline)
    monkeypatch.setattr(pipeline, "solve_object_poses", spy("object", object_pose.solve_object_poses))
    world = res / "world/skateboard"
    with pytest.raises(Stop):
        pipeline.annotate_video_files(
            "skateboard",
            "v004",
            res / "frames/skateboard/v004.parquet",
            "test",
            res / "never.parquet",
            settings,
            anny_body,
            _video_rows(_entry(world, "v004").detections, "v004", "detections"),
        )
    assert {k: seen["body"][k] for k in settings["body"]} == settings["body"]
    assert {k: seen["object"][k] for k in settings["object"]} == settings["object"]


def test_test_frames_the_interaction_filter_rejects_are_counted_apart(tiny_run, tmp_path):
    """The paper fits and scores interaction images: a test frame the annotation's interaction filter rejected is
    left out of the fit's inputs and listed as skipped with the filter's reason and the file; with
    ``interaction_only=False`` it is fitted."""
    from hoi.fit.stage import ALL_DETECTED, INTERACTION_REJECTED, load_fit_inputs
    from hoi.io import read_table, write_table
    from hoi.tables.fits import skipped_counts

    res = tiny_run[0] / "results"
    world = res / "world/skateboard"
    split = read_manifest(world / "manifest.csv", ["skateboard"])["skateboard"]
    video = next(v for v, sp in sorted(split.items()) if sp == "test")
    ann, meta = read_table(res / f"annotations/skateboard/test/{video}.parquet", "annotations")
    ann["kept"] = np.asarray(ann["kept"], bool).copy()
    first = int(np.flatnonzero(ann["kept"])[0])
    ann["kept"][first] = False
    ann["drop_reason"] = list(ann["drop_reason"])
    ann["drop_reason"][first] = "box IoU 0.00 <= 0.0"
    path = tmp_path / f"{video}.parquet"
    write_table(path, ann, "annotations", 1, meta)
    det = {video: world / "test.detections.parquet"}
    inp = load_fit_inputs("skateboard", [path], det, max_correspondences=4)
    everything = load_fit_inputs("skateboard", [path], det, max_correspondences=4, interaction_only=False)
    fid = int(ann["frame_id"][first])
    assert fid not in inp.frame_id.tolist() and fid in everything.frame_id.tolist()
    assert len(everything) == len(inp) + skipped_counts(inp.skipped)["not an interaction frame"]
    rejected = [s for s in inp.skipped if s["reason"] == "not an interaction frame"]
    assert (video, fid) in {(s["video"], s["frame_id"]) for s in rejected}
    detail = next(s["detail"] for s in rejected if s["frame_id"] == fid)
    assert str(path) in detail and "box IoU 0.00" in detail
    assert inp.frame_selection == "interaction frames"
    # no frame passes the filter: every detected frame is fitted, and the inputs say so
    ann["kept"][:] = False
    write_table(path, ann, "annotations", 1, meta)
    fallback = load_fit_inputs("skateboard", [path], det, max_correspondences=4)
    assert fallback.frame_id.tolist() == everything.frame_id.tolist()
    assert fallback.frame_selection == ALL_DETECTED and not any(
        s["reason"] == INTERACTION_REJECTED for s in fallback.skipped
    )


def test_a_frame_that_cannot_be_fitted_is_skipped_with_its_reason(tiny_run, tmp_path, anny_body):
    """One test frame whose object correspondence map covers a single pixel: the category's other frames are
    fitted and scored, the frame is counted as skipped with its reason in the fit table and the metrics records;
    with every frame unusable the job fails, naming the reason."""

    from hoi.fit import category_fit
    from hoi.fit.stage import write_initial_estimate
    from hoi.io import read_table, write_table
    from hoi.metrics.stage import category_metrics, init_metrics
    from hoi.tables import decode_correspondence, encode_correspondence
    from hoi.tables.fits import read_fit_table

    res = tiny_run[0] / "results"
    world = res / "world/skateboard"
    split = read_manifest(world / "manifest.csv", ["skateboard"])["skateboard"]
    test_videos = [v for v, sp in sorted(split.items()) if sp == "test"]
    test = [res / f"annotations/skateboard/test/{v}.parquet" for v in test_videos]
    on = lambda path: {v: path for v in test_videos}  # noqa: E731 (one table of every test video)
    det, meta = read_table(world / "test.detections.parquet", "detections")  # the test videos' detections
    has_map = [i for i, c in enumerate(det["correspondence"]) if c]
    bad = has_map[0]
    mask, coords = decode_correspondence(det["correspondence"][bad])
    one = np.zeros_like(mask)
    one[tuple(np.argwhere(mask)[0])] = True
    det["correspondence"][bad] = encode_correspondence(one, coords)
    write_table(tmp_path / "det.parquet", det, "detections", 1, meta)
    cfg = yaml.safe_load((tiny_run[1]).read_text())
    settings = {
        **yaml.safe_load((ROOT / "config/config.yaml").read_text())["fit"]["defaults"],
        **cfg["fit"]["defaults"],
    }
    settings = {**settings, "lambda_prior": 0.0, "lambda_contact": 0.0}  # isolation: no flow, no occlusion map
    summary = category_fit(
        "skateboard",
        "isolation",
        settings,
        test,
        on(tmp_path / "det.parquet"),
        tmp_path / "fit.parquet",
        anny_body,
        seed=1,
    )
    fit, fmeta = read_fit_table(tmp_path / "fit.parquet")
    bad_key = (str(det["video"][bad]), int(det["frame_id"][bad]))
    assert bad_key not in set(zip(fit["video"], fit["frame_id"].tolist())) and summary["frames_skipped"] == 1
    assert [(s["video"], s["frame_id"], s["reason"]) for s in fmeta["skipped"]] == [
        (*bad_key, "correspondence map too small")
    ]
    assert "covers 1 pixels" in fmeta["skipped"][0]["detail"] and "det.parquet" in fmeta["skipped"][0]["detail"]
    write_initial_estimate("skateboard", test, on(tmp_path / "det.parquet"), tmp_path / "initial.parquet")
    init = init_metrics(
        "skateboard",
        tmp_path / "initial.parquet",
        on(world / "test.truth.parquet"),
        tmp_path / "init.json",
        anny_body,
        n_samples=500,
    )
    rec = category_metrics(
        "skateboard",
        "isolation",
        tmp_path / "fit.parquet",
        on(world / "test.truth.parquet"),
        tmp_path / "m.json",
        tmp_path / "m.csv",
        None,
        anny_body,
        {
            "lambda_prior": 0.0,
            "lambda_contact": 0.0,
            "interaction": "wildhoi",
            "virtual_cameras": 2,
            "flow_supervision": "2d-knn",
        },
        n_samples=500,
        init_path=tmp_path / "init.json",
    )
    assert rec["frames"] == init["frames"] == len(fit["video"]) and rec["frames"] > 0
    assert rec["frames_skipped"] == init["frames_skipped"] == {"correspondence map too small": 1}
    # nothing left to fit: the job fails, and says why
    det["correspondence"] = [encode_correspondence(one, coords) if c else c for c in det["correspondence"]]
    write_table(tmp_path / "none.parquet", det, "detections", 1, meta)
    with pytest.raises(ValueError, match=r"no test frames .* skipped: \{'correspondence map too small': \d+\}"):
        category_fit(
            "skateboard",
            "isolation",
            settings,
            test,
            on(tmp_path / "none.parquet"),
            tmp_path / "f2.parquet",
            anny_body,
            seed=1,
        )
    assert not (tmp_path / "f2.parquet").exists()


# ---- no test data chooses a model: the dry-run DAG of every source
#: the jobs that learn or select something from data (the KNN grouping, the flows, the mean occlusion maps, the fits
#: of held-out train videos that settings are chosen on)
MODEL_RULES = ("knn", "knn_variant", "flow", "flow_variant", "mean_occlusion", "validation_fit")


def planned_inputs(proc) -> list[tuple[str, list[str]]]:
    """``(rule, input paths)`` of every job in a dry run's listing."""
    jobs, rule = [], None
    for line in (proc.stdout + proc.stderr).splitlines():
        if line.startswith("rule ") and line.rstrip().endswith(":"):
            rule = line[5:].strip().rstrip(":")
            jobs.append((rule, []))
        elif rule is not None and line.startswith("    input: "):
            jobs[-1][1].extend(p.strip() for p in line[len("    input: ") :].split(","))
    return jobs


def _test_video_files(jobs, test_videos: dict[str, list[str]]) -> dict[str, list[str]]:
    """The inputs of model-selecting jobs that hold a test video's data: a per-video file of a test video
    (``.../{category}/{video}.*``), a test split's folder (``.../{category}/test``) or a test split's table of the
    world (``.../{category}/test.*``)."""
    bad = {}
    for rule, inputs in jobs:
        if rule not in MODEL_RULES:
            continue
        for p in inputs:
            parts = Path(p).parts
            if len(parts) < 2:
                continue
            name, parent = parts[-1], parts[-2]
            test_file = parent in test_videos and (
                name.split(".")[0] in test_videos[parent] or name.startswith("test.")
            )
            if test_file or (name == "test" and parent in test_videos):
                bad.setdefault(rule, []).append(p)
    return bad


def test_no_knn_flow_or_mean_occlusion_job_lists_a_test_video_synthetic(tmp_path):
    from hoi.config import load_config_file, world_settings
    from hoi.synth.split import synthetic_videos

    cfg = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    test_videos = {
        c: [v for v, s in synthetic_videos(world_settings(cfg, c)["videos"], cfg["seed"], c).items() if s == "test"]
        for c in cfg["categories"]
    }
    proc = snakemake("-n", "all", "flow_variants", "ablation_supervision", results=str(tmp_path / "r"))
    jobs = planned_inputs(proc)
    counts = {r: sum(j[0] == r for j in jobs) for r in MODEL_RULES}
    assert counts["knn"] == 8 and counts["flow"] == 8 and counts["mean_occlusion"] == 8
    assert counts["knn_variant"] == 8 * 2  # the gt and the oracle groupings
    assert counts["flow_variant"] == 8 * len(cfg["flow"]["variants"])
    assert _test_video_files(jobs, test_videos) == {}
    # the check itself sees a test video's file where one is listed: the fits read them
    fits = [(r if r != "fit" else "flow", i) for r, i in jobs]
    assert _test_video_files(fits, test_videos)["flow"]


def test_no_knn_flow_or_mean_occlusion_job_lists_a_test_video_wildhoi(tmp_path):
    from test_wildhoi import CAT, OBJ, _track, _write_track, load_template  # the release-layout fixture writers

    rng = np.random.default_rng(3)
    template = load_template(CAT)
    root = tmp_path / "wildhoi"
    vids = {"0000": "train", "0001": "train", "0002": "train", "0003": "train", "0004": "test"}
    for v, split in vids.items():  # with frame images, and test annotations of the test track's first frames
        track = _track(rng, template, [f"{i:06d}" for i in range(4)], annotate={0, 1} if split == "test" else None)
        _write_track(root, v, "000", track, image_size=(64, 48))
    import json

    (root / "train_test_split.json").write_text(
        json.dumps(
            {
                OBJ: {
                    "train_videos": [v for v, s in vids.items() if s == "train"],
                    "test_videos": [v for v, s in vids.items() if s == "test"],
                }
            }
        )
    )
    cfg = write_config(
        tmp_path / "c.yaml", tmp_path / "r", categories=[CAT], data={"source": "wildhoi", "wildhoi_root": str(root)}
    )
    jobs = planned_inputs(snakemake("-n", config_file=cfg))
    rules = {r for r, _ in jobs}
    # the whole DAG: the release's annotations, detections and truth, frames from its images, through the metrics
    assert rules >= {"import_wildhoi", "extract_frames", "knn", "mean_occlusion", "flow", "fit", "metrics", "summary"}
    assert _test_video_files(jobs, {CAT: ["0004_000"]}) == {}
    fits = [i for r, i in jobs if r == "fit"]
    assert all(any(p.endswith(f"wildhoi/{CAT}/test.detections.parquet") for p in i) for i in fits)
    with_prior = [i for i in fits if any(p.endswith(f"flow/{CAT}.pt") for p in i)]  # ours: the crops of the test frames
    assert with_prior and all(any(p.endswith(f"frames/{CAT}/0004_000.parquet") for p in i) for i in with_prior)
    frames = [i for r, i in jobs if r == "extract_frames"]
    assert len(frames) == 5 and all(i == [str(root / OBJ / "images_temp" / i[0].rsplit("/", 1)[-1])] for i in frames)


def test_data_scale_dag_learns_from_nested_train_subsets_and_never_a_test_video(tmp_path):
    from hoi.config import load_config_file, world_settings
    from hoi.synth.split import synthetic_videos

    cfg = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    ds = yaml.safe_load((ROOT / "config/data_scale.yaml").read_text())
    cfg = {**cfg, "world": {**cfg["world"], "defaults": {**cfg["world"]["defaults"], **ds["world"]["defaults"]}}}
    splits = {c: synthetic_videos(world_settings(cfg, c)["videos"], cfg["seed"], c) for c in ds["categories"]}
    proc = snakemake(
        "-n", "ablation_data_scale", config_file=ROOT / "config/data_scale.yaml", results=str(tmp_path / "r")
    )
    jobs = planned_inputs(proc)
    assert _test_video_files(jobs, {c: [v for v, s in sp.items() if s == "test"] for c, sp in splits.items()}) == {}
    used = {}  # (category, N) -> the train videos its KNN job reads
    for rule, inputs in jobs:
        if rule == "knn":
            knn_out = [p for p in inputs if "/frames/" in p]  # one frames table per train video it reads
            c = Path(knn_out[0]).parts[-2]
            used[(c, len(knn_out))] = {Path(p).stem for p in knn_out}
    for c in ds["categories"]:
        sizes = sorted(n for cc, n in used if cc == c)
        assert sizes == [8, 16, 32, 64]
        for a, b in zip(sizes, sizes[1:]):
            assert used[(c, a)] < used[(c, b)]  # nested
        assert used[(c, 64)] == {v for v, s in splits[c].items() if s == "train"}
    counts = {r: sum(j[0] == r for j in jobs) for r in ("flow", "mean_occlusion", "metrics")}
    assert counts == {"flow": 12, "mean_occlusion": 12, "metrics": 24}


def test_prior_references_rule_writes_every_rung_and_both_landscape_references(tiny_run, tmp_path):
    """The prior diagnosis's reference rungs on the tiny world (rule ``prior_references``, a copy of the tiny run):
    the perfect density and the in-sample flow fitted with prior only and with contact, and the default flow's
    landscape at the annotated and at the true layouts, on train and test frames, each share a fraction of the
    frames it counts (the train frames' truth is read: the synthetic world has it)."""
    import json

    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)
    target = "results/metrics/prior_diagnosis/skateboard.references.json"
    snakemake("--keep-going", target, config_file=tmp / "config.yaml", cwd=tmp)  # an option ends --configfile
    rec = json.loads((tmp / target).read_text())
    for rung in ("perfect_density", "insample_flow"):
        assert set(rec[rung]) >= {"prior", "ours"} and all(rec[rung][m] > 0 for m in ("prior", "ours"))
    # each reference fit runs at its own method's weights (fit.defaults merged with fit.methods)
    fit = yaml.safe_load((tmp / "config/config.yaml").read_text())["fit"]
    run = yaml.safe_load((tmp / "config.yaml").read_text())["fit"]
    for m in ("prior", "ours"):
        merged = {**fit["defaults"], **run["defaults"], **fit["methods"][m], **run.get("methods", {}).get(m, {})}
        assert rec["weights"][m] == {k: merged[k] for k in ("lambda_prior", "lambda_contact")}, m
    assert rec["weights"]["prior"]["lambda_contact"] == 0.0 < rec["weights"]["ours"]["lambda_contact"]
    assert set(rec["landscape"]) == {"train", "test", "train_truth", "test_truth"}
    for split in ("train", "train_truth", "test_truth"):
        for tag in ("fixed", "optimised"):
            got = rec["landscape"][split][tag]
            assert got["frames"] > 0 and 0.0 <= got["share_min_within_10cm"] <= 1.0, (split, tag, got)
    # the true-layout landscape counts the test frames the fit does, the train one the annotation's kept frames
    assert rec["landscape"]["test_truth"]["fixed"]["frames"] == rec["frames"]
    assert rec["landscape"]["train_truth"]["fixed"]["frames"] == rec["landscape"]["train"]["fixed"]["frames"]


def test_prior_diagnosis_measures_each_flow_on_its_own_train_frames(tiny_run, tmp_path):
    """Rule ``prior_diagnosis`` on (a copy of) the tiny run: every ladder flow has its landscape on its own train
    frames (its held-out videos left out) besides the test frames'; the default flow's counts the same train frames
    as the reference rungs' train-frame landscape, which selects them independently (by annotation table)."""
    import json

    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)
    diag = "results/metrics/prior_diagnosis/skateboard.json"
    refs = "results/metrics/prior_diagnosis/skateboard.references.json"
    snakemake("--keep-going", diag, refs, config_file=tmp / "config.yaml", cwd=tmp)  # an option ends --configfile
    rec, rr = json.loads((tmp / diag).read_text()), json.loads((tmp / refs).read_text())
    assert len(rec["flows"]) >= 5
    for label, r in rec["flows"].items():
        for tag in ("fixed", "optimised"):
            got = r[f"train_landscape_{tag}"]
            assert got["frames"] > 0 and 0.0 <= got["share_min_within_10cm"] <= 1.0, (label, tag, got)
    default = rec["flows"]["default"]["train_landscape_fixed"]["frames"]
    assert default == rr["landscape"]["train_truth"]["fixed"]["frames"]
