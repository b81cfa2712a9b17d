"""The bad-input matrix: each bad input gives one clear error that names the file and the field (or key), and in
the DAG fails only its own jobs while ``--keep-going`` finishes the rest."""

import json
import pickle
import shutil
import subprocess

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from dag import ROOT, SNAKEMAKE

from hoi.config import ConfigError, validate_config
from hoi.io import SchemaError, read_table, write_table

SCHEMA_PATH = ROOT / "workflow/schemas/config.schema.yaml"


def _good_table(path):
    write_table(path, {"video": ["v000", "v000"], "frame_id": np.array([0, 1])}, "frames", 1, {})
    return path


def _corrupt(kind, tmp_path):
    p = tmp_path / f"{kind}.parquet"
    if kind == "missing":
        return p
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "truncated":
        data = _good_table(tmp_path / "good.parquet").read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif kind == "foreign":  # a valid Parquet file that hoi did not write
        pq.write_table(pa.table({"video": ["v000"], "frame_id": [0]}), p)
    elif kind == "newer":
        write_table(p, {"video": ["v000"], "frame_id": np.array([0])}, "frames", 99, {})
    elif kind == "other-schema":
        write_table(p, {"video": ["v000"], "frame_id": np.array([0])}, "detections", 1, {})
    elif kind == "missing-column":
        write_table(p, {"video": ["v000"]}, "frames", 1, {})
    return p


@pytest.mark.parametrize(
    "kind, message",
    [
        ("missing", "no such table"),
        ("empty", "not a readable Parquet file"),
        ("truncated", "not a readable Parquet file"),
        ("foreign", "no hoi metadata"),
        ("newer", "schema version 99, this code reads version 1"),
        ("other-schema", "is a 'detections' table, expected 'frames'"),
        ("missing-column", "missing columns ['frame_id']"),
    ],
)
def test_a_bad_table_names_the_file_and_the_problem(kind, message, tmp_path):
    path = _corrupt(kind, tmp_path)
    with pytest.raises(SchemaError) as err:
        read_table(path, "frames", 1, columns=["video", "frame_id"])
    assert str(path) in str(err.value) and message in str(err.value), str(err.value)


def test_the_good_table_reads():  # the control of the matrix above
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        cols, _ = read_table(_good_table(Path(d) / "t.parquet"), "frames", 1)
        assert list(cols["frame_id"]) == [0, 1]


@pytest.mark.parametrize(
    "override, message",
    [
        ({"categories": ["sofa"]}, "categories.0: 'sofa' is not one of"),
        ({"seed": "zero"}, "seed: 'zero' is not of type 'integer'"),
        ({"flow": {"defaults": {"depth": 2.5}}}, "flow.defaults.depth: 2.5 is not of type 'integer'"),
        ({"fit": {"defaults": {"lambda_prior": "high"}}}, "fit.defaults.lambda_prior: 'high' is not of type"),
        ({"knn": {"defaults": {"kk": 3}}}, "knn.defaults: Additional properties are not allowed ('kk'"),
    ],
)
def test_a_bad_config_names_the_key(override, message):
    cfg = {"results": "r", "seed": 0, "categories": ["cello"], **override}
    with pytest.raises(ConfigError) as err:
        validate_config(cfg, SCHEMA_PATH)
    assert message in str(err.value), str(err.value)


def test_a_video_listed_twice_names_the_manifest_line(tmp_path):
    from hoi.tables.manifest import read_manifest

    m = tmp_path / "manifest.csv"
    m.write_text("category,video,path,split\ncello,a,a.mp4,train\ncello,b,b.mp4,test\ncello,a,c.mp4,train\n")
    with pytest.raises(ValueError, match=rf"{m}:4: duplicate video cello/a"):
        read_manifest(m, ["cello"])


def test_a_pickle_with_a_disallowed_class_is_refused_naming_the_file_and_the_class(tmp_path):
    from hoi.io.safe_pickle import UnsafePickleError, safe_load_pickle

    p = tmp_path / "model.pkl"
    p.write_bytes(pickle.dumps({"v": subprocess.Popen}))  # a class no model file holds
    with pytest.raises(UnsafePickleError, match=rf"{p}: refusing to load global subprocess.Popen"):
        safe_load_pickle(p)
    p.write_bytes(pickle.dumps({"v": np.arange(3)}))  # the control: numpy arrays are allowed
    assert safe_load_pickle(p)["v"].tolist() == [0, 1, 2]
    p.write_bytes(pickle.dumps({"v": np.arange(3)})[:-7])  # truncated
    with pytest.raises(pickle.UnpicklingError, match=rf"{p}: not a readable pickle"):
        safe_load_pickle(p)


def test_a_corrupt_category_fails_alone_and_keep_going_finishes_the_others(tiny_run, tmp_path):
    """A truncated detections table of one category: its jobs fail with the file's name, the other category's
    jobs (whose metrics were deleted) rerun and finish under --keep-going."""
    src, _ = tiny_run
    run = tmp_path / "run"
    shutil.copytree(src, run, symlinks=True)
    det = run / "results/world/skateboard/train.detections.parquet"
    data = det.read_bytes()
    det.write_bytes(data[: len(data) // 3])
    for p in (run / "results/metrics/isolation").glob("basketball.*"):
        p.unlink()
    assert not (run / "results/metrics/isolation/basketball.json").exists()
    base = SNAKEMAKE + ["--snakefile", str(run / "Snakefile"), "--configfile", str(run / "config.yaml"), "--cores", "2"]
    proc = subprocess.run(base + ["--keep-going"], cwd=run, capture_output=True, text=True, timeout=900)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert (run / "results/metrics/isolation/basketball.json").exists()  # the other category finished
    rec = json.loads((run / "results/metrics/isolation/basketball.json").read_text())
    assert rec["category"] == "basketball" and rec["frames"] > 0
    logs = "\n".join(p.read_text() for p in (run / "results/logs").rglob("*skateboard*.log") if p.is_file())
    assert str(det) in logs or "world/skateboard/train.detections.parquet" in logs + out
    assert "not a readable Parquet file" in logs + out
    assert (run / "results/metrics/summary.md").read_bytes() == (src / "results/metrics/summary.md").read_bytes()
