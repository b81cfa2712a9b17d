import json

import numpy as np
import pytest

from hoi import tracking
from hoi.io import SchemaError, read_table, write_json, write_table


def test_table_round_trip_with_array_columns(tmp_path):
    p = tmp_path / "t.parquet"
    arr = np.random.default_rng(0).random((5, 23, 3)).astype(np.float32)
    write_table(p, {"frame": np.arange(5), "x": arr, "blob": [b"a", b"", b"ccc", b"d", b"e"]}, "demo", 2, {"fps": 3})
    cols, meta = read_table(p, "demo", 2)
    np.testing.assert_array_equal(cols["x"], arr)
    assert cols["blob"][2] == b"ccc" and meta["fps"] == 3 and list(cols["frame"]) == list(range(5))
    with pytest.raises(SchemaError, match="version 2"):
        read_table(p, "demo", 3)
    with pytest.raises(SchemaError, match="expected 'frames'"):
        read_table(p, "frames")
    with pytest.raises(SchemaError, match="missing columns"):
        read_table(p, "demo", columns=["nope"])
    with pytest.raises(ValueError, match="rows"):
        write_table(tmp_path / "bad.parquet", {"a": np.arange(3), "b": np.arange(4)}, "demo", 1)
    assert not (tmp_path / "bad.parquet").exists()
    assert [f.name for f in tmp_path.iterdir()] == ["t.parquet"]  # no temporary files left behind


def test_write_json_refuses_nan_and_is_atomic(tmp_path):
    write_json(tmp_path / "a.json", {"x": np.float32(1.5), "y": np.arange(2)})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1.5, "y": [0, 1]}
    with pytest.raises(ValueError):
        write_json(tmp_path / "b.json", {"x": float("nan")})
    assert not (tmp_path / "b.json").exists()


@pytest.mark.slow
def test_mlflow_job_runs_are_tagged_and_failures_marked(tmp_path, monkeypatch):
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = tracking.resolve_tracking_uri(tmp_path)
    assert uri.startswith("sqlite:///") and uri.endswith("mlflow.db")
    tracking.init_tracking(uri, "hoi", tmp_path / "art")
    import os

    assert "MLFLOW_TRACKING_URI" not in os.environ  # never leaks into the environment of later subprocesses
    params = {"world": {"videos": 4, "fps": 6}, "seed": 1}
    with tracking.job_run(uri, "hoi", tmp_path / "art", "world", params, category="bicycle") as run:
        run.log_metrics({"frames": 12, "nan_is_dropped": float("nan")})
        (tmp_path / "plot.txt").write_text("x")
        run.log_artifact(tmp_path / "plot.txt")
    with pytest.raises(RuntimeError):
        with tracking.job_run(uri, "hoi", tmp_path / "art", "world", params, category="cello"):
            raise RuntimeError("boom")
    client = mlflow.MlflowClient(uri)
    exp = client.get_experiment_by_name("hoi")
    runs = {r.data.tags["category"]: r for r in client.search_runs([exp.experiment_id])}
    ok, failed = runs["bicycle"], runs["cello"]
    assert ok.info.status == "FINISHED" and failed.info.status == "FAILED"
    assert ok.data.tags["rule"] == "world" and ok.data.tags["config_hash"] == tracking.config_hash(params)
    assert ok.data.params["world.videos"] == "4" and ok.data.metrics == {"frames": 12.0}
    assert [a.path for a in client.list_artifacts(ok.info.run_id)] == ["plot.txt"]
    # the UI opens the experiment on its runs: MLflow 3's experiment kind for model training
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    old = client.create_experiment("made-before", artifact_location=(tmp_path / "art2").as_uri())
    assert "mlflow.experimentKind" not in client.get_experiment(old).tags
    assert tracking.init_tracking(uri, "made-before", tmp_path / "art2") == old  # a store an older hoi made
    assert client.get_experiment(old).tags["mlflow.experimentKind"] == "custom_model_development"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://example.invalid:5000")
    assert tracking.resolve_tracking_uri(tmp_path) == "http://example.invalid:5000"


@pytest.mark.slow
def test_recorded_runs_are_imported_once(tmp_path, monkeypatch):
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = tracking.resolve_tracking_uri(tmp_path)
    rec = tmp_path / "records" / "frames" / "v000.json"
    with tracking.job_run(
        uri,
        "hoi",
        tmp_path / "art",
        "frames",
        {"fps": 3},
        category="cello",
        extra_tags={"video": "v000"},
        record_to=rec,
    ) as run:
        run.log_metrics({"n_frames": 9})
    assert not (tmp_path / "mlflow.db").exists()  # nothing touched MLflow yet
    with pytest.raises(ValueError):
        with tracking.job_run(
            uri,
            "hoi",
            tmp_path / "art",
            "frames",
            {"fps": 3},
            category="cello",
            extra_tags={"video": "v001"},
            record_to=tmp_path / "records" / "frames" / "v001.json",
        ):
            raise ValueError("corrupt video")
    assert (tmp_path / "records/frames/v001.failed.json").exists()  # not the job's output, which Snakemake deletes
    assert not (tmp_path / "records/frames/v001.json").exists()
    assert tracking.import_records(uri, tmp_path / "art", tmp_path / "records") == 2
    assert tracking.import_records(uri, tmp_path / "art", tmp_path / "records") == 0
    assert rec.exists()  # the records are the jobs' declared outputs: they stay
    client = mlflow.MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("hoi").experiment_id])
    by_video = {r.data.tags["video"]: r for r in runs}
    assert by_video["v000"].info.status == "FINISHED" and by_video["v000"].data.metrics == {"n_frames": 9.0}
    assert by_video["v001"].info.status == "FAILED" and by_video["v000"].data.params == {"fps": "3"}
    # a rerun job rewrites its record: imported again, once; a half-written record (".name...") is left alone
    with tracking.recorded_run(rec, "hoi", "frames", {"fps": 3}, category="cello", extra_tags={"video": "v000"}) as run:
        run.log_metrics({"n_frames": 10})
    (rec.parent / ".v002.json.abc.tmp.json").write_text("{")
    assert tracking.import_records(uri, tmp_path / "art", tmp_path / "records") == 1
    assert tracking.import_records(uri, tmp_path / "art", tmp_path / "records") == 0
    exp = client.get_experiment_by_name("hoi").experiment_id
    runs = client.search_runs([exp])  # the current runs: one per job, the rerun's replaces the first
    assert sorted(r.data.metrics.get("n_frames", 0) for r in runs) == [0, 10.0]
    assert sorted(r.data.tags["job"] for r in runs) == ["frames/v000", "frames/v001"]
    from mlflow.entities import ViewType

    (old,) = client.search_runs([exp], run_view_type=ViewType.DELETED_ONLY)  # kept, marked and out of the way
    assert old.data.metrics == {"n_frames": 9.0}
    assert old.data.tags["superseded_by"] == by_job(runs)["frames/v000"].info.run_id


def by_job(runs):
    return {r.data.tags["job"]: r for r in runs}


def test_job_keys_join_a_jobs_failed_and_finished_records(tmp_path):
    assert tracking.job_key(tmp_path, tmp_path / "fit/ours/cello.json") == "fit/ours/cello"
    assert tracking.job_key(tmp_path, tmp_path / "fit/ours/cello.failed.json") == "fit/ours/cello"
    assert tracking.scalar_metrics({"a": 1, "b": {"c": 2.5, "d": "x", "e": float("nan"), "f": True}}) == {
        "a": 1.0,
        "b.c": 2.5,
    }


def test_a_rerun_that_succeeds_after_a_failure_replaces_the_failed_run_and_two_roots_stay_apart(tmp_path, monkeypatch):
    """The failed record and the rerun's stay on disk side by side: imported in time order, the later one is the
    job's current run; another results root's run of the same job, in the same store, is left alone."""
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{tmp_path / 'shared.db'}"
    roots = [tmp_path / "a", tmp_path / "b"]
    for root in roots:
        rec = root / "tracking/records/fit/ours/cello.json"
        with pytest.raises(RuntimeError):
            with tracking.recorded_run(rec, "hoi", "fit", {"x": 1}, category="cello", method="ours"):
                raise RuntimeError("diverged")
        with tracking.recorded_run(rec, "hoi", "fit", {"x": 1}, category="cello", method="ours") as run:
            run.log_metrics({"cm": 14.0})
        assert tracking.import_records(uri, tmp_path / "art", root / "tracking/records") == 2
    client = mlflow.MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("hoi").experiment_id])
    assert len(runs) == 2 and all(r.info.status == "FINISHED" for r in runs)
    ids = [tracking.results_id(root / "tracking/records") for root in roots]
    assert ids[0] != ids[1] and sorted(r.data.tags["results"] for r in runs) == sorted(ids)


def test_the_watcher_imports_a_record_while_the_workflow_runs(tmp_path, monkeypatch):
    """A job's run is in MLflow shortly after the job writes its record, before the workflow's end."""
    import time

    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    wt = tracking.WorkflowTracking.of_run(tmp_path, {"uri": None, "experiment": "hoi"})
    wt.start(watch_s=0.2)
    try:
        with tracking.recorded_run(wt.record("knn", "cello"), "hoi", "knn", {"knn": {"k": 16}}, category="cello"):
            pass
        client = mlflow.MlflowClient(wt.uri)
        exp = client.get_experiment_by_name("hoi").experiment_id
        deadline = time.monotonic() + 60
        while not client.search_runs([exp]) and time.monotonic() < deadline:
            time.sleep(0.2)
        (run,) = client.search_runs([exp])
        assert run.data.tags["job"] == "knn/cello" and run.data.params == {"knn.k": "16"}
    finally:
        wt.finish()
    assert len(client.search_runs([exp])) == 1  # the end imports nothing twice


def test_the_workflows_tracking_lies_under_the_results_root_and_imports_what_jobs_recorded(
    tmp_path, monkeypatch, capsys
):
    """WorkflowTracking: the store, artifacts and records under the results root (unless configured); finish()
    imports each job's record once and, after a successful run, says where the results are."""
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    wt = tracking.WorkflowTracking.of_run(tmp_path, {"uri": None, "experiment": "hoi"})
    assert wt.uri == f"sqlite:///{tmp_path.resolve() / 'mlflow.db'}" and wt.artifacts == str(tmp_path / "mlartifacts")
    assert wt.record("fit", "ours/cello") == str(tmp_path / "tracking/records/fit/ours/cello.json")
    assert (
        tracking.WorkflowTracking.of_run(tmp_path, {"uri": "sqlite:///x.db", "experiment": "e"}).uri == "sqlite:///x.db"
    )
    wt.start()
    with tracking.recorded_run(wt.record("frames", "cello/v000"), "hoi", "frames", {"fps": 3}, category="cello") as run:
        run.log_metrics({"n_frames": 9})
    wt.finish()
    assert "imported 1 job runs" in capsys.readouterr().out
    wt.finish(tmp_path)
    out = capsys.readouterr().out
    assert "imported" not in out and f"Results under {tmp_path.resolve()}" in out and "mlflow ui" in out


_WRITE_OR_IMPORT = """
import sys, time
from pathlib import Path
from hoi import tracking

root, role, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
uri = f"sqlite:///{root}/mlflow.db"
if role == "write":  # a job recording n runs, one after another
    for i in range(n):
        with tracking.recorded_run(root / "records" / "w" / f"r{i:03d}.json", "hoi", "fit", {"i": i},
                                   method=f"m{i}") as run:
            run.log_metrics({"i": float(i)})
    (root / "written").touch()
else:  # a workflow importing its own records, then (again and again) the writer's while it writes
    print(tracking.import_records(uri, root / "art", root / role), flush=True)
    k = 0
    while not (root / "written").exists():
        k += tracking.import_records(uri, root / "art", root / "records")
    print(k + tracking.import_records(uri, root / "art", root / "records"), flush=True)
"""


@pytest.mark.slow
def test_two_workflows_and_a_writing_job_share_one_store_without_loss(tmp_path):
    """Two workflows (two record trees) importing into one SQLite store at once, while a job writes 200 records:
    every run arrives exactly once, nothing fails with "database is locked" or a schema-migration race."""
    import subprocess
    import sys

    import mlflow

    for tree in ("wf1", "wf2"):
        for i in range(40):
            with tracking.recorded_run(
                tmp_path / tree / "frames" / f"v{i:02d}.json",
                "hoi",
                "frames",
                {"v": i},
                category=tree,
                extra_tags={"video": f"v{i:02d}"},
            ) as run:
                run.log_metrics({"n": float(i)})
    script = tmp_path / "job.py"
    script.write_text(_WRITE_OR_IMPORT)
    procs = [
        subprocess.Popen(
            [sys.executable, str(script), str(tmp_path), role, "200"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for role in ("wf1", "wf2", "write")
    ]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
        assert "locked" not in err.lower()
    own = [int(o.split()[0]) for o, _ in outs[:2]]
    assert own == [40, 40]
    assert sum(int(o.split()[1]) for o, _ in outs[:2]) == 200  # the writer's runs, each imported once
    client = mlflow.MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("hoi").experiment_id], max_results=1000)
    names = sorted(r.info.run_name for r in runs)
    assert len(names) == 280 and len(set(names)) == 280


def test_the_ui_link_opens_the_runs_view_and_the_check_names_what_is_missing(tmp_path):
    """The printed link asks for MLflow 3's model-training view of the experiment (its runs); the UI check fails,
    naming the store, on an unknown experiment and on an experiment without runs (before serving anything). The
    full check (server, browser, screenshot) is `make ui-check`."""
    from hoi.tracking import experiment_url
    from hoi.viz.mlflow_ui_check import check_mlflow_ui
    from hoi.viz.report_check import ReportError

    assert experiment_url("http://127.0.0.1:5000/", "7") == (
        "http://127.0.0.1:5000/#/experiments/7?workflowType=machine_learning"
    )
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    exp_id = tracking.init_tracking(uri, "hoi", tmp_path / "art")
    assert tracking.browse_hint(uri, "hoi", tmp_path / "art").endswith(
        f"/#/experiments/{exp_id}?workflowType=machine_learning"
    )
    with pytest.raises(ReportError, match="no experiment 'nope'"):
        check_mlflow_ui(uri, "nope")
    with pytest.raises(ReportError, match="has no runs"):
        check_mlflow_ui(uri, "hoi")


def test_pipeline_job_opens_the_log_and_the_record_and_keeps_a_failure(tmp_path):
    """The scripts' opening (hoi.joblog.pipeline_job) against the two things it replaces, written out here: the log
    gets the job's lines and a failure's traceback; the record is the one recorded_run writes for the same rule,
    params, category and method, FINISHED, or FAILED in ``<record>.failed.json`` when the block raises."""
    import json
    from types import SimpleNamespace

    from hoi.joblog import pipeline_job

    def job(name):
        return SimpleNamespace(
            log=[str(tmp_path / f"{name}.log")],
            output=SimpleNamespace(tracking=str(tmp_path / f"{name}.json")),
            config={"tracking": {"experiment": "hoi"}, "data": {"source": "synthetic"}, "seed": 7},
            wildcards=SimpleNamespace(category="cello", subset="scale/n8/"),
            params=SimpleNamespace(seed=3),
            input=SimpleNamespace(),
            threads=2,
        )

    with pipeline_job(job("a"), "fit", {"fit": {"lr": 0.5}}, method="ours") as j:
        assert j.threads == 2 and j.params.seed == 3 and j.wildcards.category == "cello"
        j.log.info("hello from the job")
        j.run.log_metrics({"loss": 1.5})
    rec = json.loads((tmp_path / "a.json").read_text())
    # the workflow's tags: the data source, the world seed and the data-scale subset
    workflow_tags = {"data_source": "synthetic", "world_seed": "7", "data_subset": "scale/n8"}
    with tracking.recorded_run(
        tmp_path / "ref.json", "hoi", "fit", {"fit": {"lr": 0.5}}, "cello", "ours", extra_tags=workflow_tags
    ) as run:
        run.log_metrics({"loss": 1.5})
    ref = json.loads((tmp_path / "ref.json").read_text())
    same = ("experiment", "name", "tags", "params", "status")
    assert {k: rec[k] for k in same} == {k: ref[k] for k in same} and rec["status"] == "FINISHED"
    assert [m[:2] for m in rec["metrics"]] == [["loss", 1.5]]
    assert "hello from the job" in (tmp_path / "a.log").read_text()
    with pytest.raises(RuntimeError, match="broken input"):
        with pipeline_job(job("b"), "fit", {"fit": {"lr": 0.5}}, method="ours"):
            raise RuntimeError("broken input")
    assert not (tmp_path / "b.json").exists()
    assert json.loads((tmp_path / "b.failed.json").read_text())["status"] == "FAILED"
    log = (tmp_path / "b.log").read_text()
    assert "job failed: RuntimeError: broken input" in log and "Traceback" in log
    with pipeline_job(job("c")) as j:  # no rule: the log only
        assert j.run is None
    assert not (tmp_path / "c.json").exists()


def test_run_tags_name_the_source_the_world_seed_and_the_subset():
    from types import SimpleNamespace

    from hoi.joblog import run_tags

    assert run_tags({"data": {"source": "synthetic"}, "seed": 2}, SimpleNamespace(subset="")) == {
        "data_source": "synthetic",
        "world_seed": "2",
        "data_subset": "all",
    }
    # real data has no world: no world seed
    assert run_tags({"data": {"source": "wildhoi"}, "seed": 2}, SimpleNamespace()) == {
        "data_source": "wildhoi",
        "data_subset": "all",
    }


def test_metric_names_mlflow_refuses_are_renamed_and_a_bad_record_keeps_no_other_out(tmp_path, monkeypatch, caplog):
    import json

    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert tracking.metric_name("landscape.median_rise_at_+50cm") == "landscape.median_rise_at_plus50cm"
    assert tracking.metric_name("ours better %") == "ours better pct" and tracking.metric_name("a/b:c d-e_f") == (
        "a/b:c d-e_f"
    )
    records = tmp_path / "records"
    with tracking.recorded_run(records / "prior_diagnosis/cello.json", "hoi", "prior_diagnosis", {}) as run:
        run.log_metrics({"rise_at_+50cm": 1.5})
    bad = records / "fit/ours/cello.json"
    bad.parent.mkdir(parents=True)
    good = json.loads((records / "prior_diagnosis/cello.json").read_text())
    bad.write_text(json.dumps({**good, "name": "fit/ours/cello", "metrics": [["loss", "not a number", 0, 0]]}))
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    assert tracking.import_records(uri, tmp_path / "art", records) == 1
    assert "fit/ours/cello.json not imported" in caplog.text and not bad.with_suffix(".imported").exists()
    client = mlflow.MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("hoi").experiment_id])  # the bad one left no run
    assert run.data.metrics == {"rise_at_plus50cm": 1.5}
