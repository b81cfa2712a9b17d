"""The side-by-side benchmark's readers (benchmarks/side_by_side.py): a Snakemake log's job walls and an MLflow
store's durations per rule, against values written out by hand."""

import sqlite3
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from side_by_side import job_walls, mlflow_durations, report  # noqa: E402

LOG = """Building DAG of jobs...
Select jobs to execute...
Execute 1 jobs...

[Mon Dec 21 15:24:32 2026]
localrule world:
    output: results/world/cello/manifest.csv
    jobid: 3
Finished jobid: 3 (Rule: world)
[Mon Dec 21 15:24:39 2026]

[Mon Dec 21 15:24:39 2026]
localrule extract_frames:
    output: results/frames/cello/v000.parquet
[Mon Dec 21 15:24:40 2026]
Finished jobid: 5 (Rule: extract_frames)

[Mon Dec 21 15:24:40 2026]
rule extract_frames:
[Mon Dec 21 15:24:42 2026]
Finished jobid: 6 (Rule: extract_frames)

[Mon Dec 21 23:59:59 2026]
localrule flow:
[Tue Dec 22 00:01:01 2026]
Finished jobid: 7 (Rule: flow)
"""


def test_job_walls_pairs_each_start_with_the_next_finished_line():
    walls = job_walls(LOG)
    # world's Finished line has no stamp before it (a stamp followed by neither a rule nor a Finished line is no
    # job's), so it is no complete pair; extract_frames 1 s + 2 s; the flow job crosses midnight (62 s)
    assert walls == {"extract_frames": (2, 3.0), "flow": (1, 62.0)}


def test_job_walls_of_an_empty_log_is_empty():
    assert job_walls("") == {}
    assert job_walls("[Mon Dec 21 15:24:32 2026]\nlocalrule world:\n") == {}  # started, never finished


def _store(path, runs):
    con = sqlite3.connect(path)
    con.execute("create table runs (run_uuid text, start_time integer, end_time integer)")
    con.execute("create table tags (key text, value text, run_uuid text)")
    for i, (rule, start, end) in enumerate(runs):
        con.execute("insert into runs values (?, ?, ?)", (f"r{i}", start, end))
        con.execute("insert into tags values ('rule', ?, ?)", (rule, f"r{i}"))
        con.execute("insert into tags values ('other', 'x', ?)", (f"r{i}",))
    con.commit()
    con.close()


def test_mlflow_durations_sum_finished_runs_per_rule(tmp_path):
    db = tmp_path / "mlflow.db"
    _store(db, [("fit", 1000, 3500), ("fit", 5000, 5250), ("flow", 0, 60_000), ("metrics", 10, None)])
    assert mlflow_durations(db) == {"fit": (2, 2.75), "flow": (1, 60.0)}  # the unfinished metrics run is left out


def test_report_prints_ratios_with_and_without_the_flows():
    run = lambda c, wall, walls, ml: {"commit": c, "wall": wall, "cpu": wall * 0.9, "walls": walls, "mlflow": ml}  # noqa: E731
    text = report(
        "w",
        {
            "head": run("aaa", 100.0, {"fit": (2, 30.0), "flow": (1, 50.0)}, {"fit": (2, 20.0), "flow": (1, 45.0)}),
            "base": run("bbb", 200.0, {"fit": (2, 60.0), "flow": (1, 25.0)}, {"fit": (2, 40.0), "flow": (1, 20.0)}),
        },
    )
    lines = {ln.split("  ")[0].strip(): ln.split() for ln in text.splitlines()[1:]}
    assert lines["wall (s)"][-1] == "0.50"
    assert lines["job walls (s)"][-1] == f"{80 / 85:.2f}"
    assert lines["job walls without flow (s)"][-1] == "0.50"
    assert lines["MLflow without flow (s)"][-1] == "0.50"
    assert "fit" in text and "1/1" in text


@pytest.mark.parametrize("bad", ["[Mon Dec 21 25:99:00 2026]\nrule x:\n[Mon Dec 21 15:00:00 2026]\nFinished\n"])
def test_job_walls_names_a_bad_stamp(bad):
    with pytest.raises(ValueError):
        job_walls(bad)
