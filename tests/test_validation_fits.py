"""Fits of held-out train videos (hoi.fit.validation): which videos, the score against a loop, the DAG target."""

import json
import shutil

import numpy as np
import pytest
from dag import ROOT, snakemake, write_config
from test_workflow import _test_video_files, planned_inputs

from hoi.fit.validation import held_out_videos, translation_errors_cm, validation_markdown
from hoi.flow import FlowConfig, HOIFlow
from hoi.flow.model import flow_metadata, save_flow
from hoi.tables import gather_rows
from hoi.tables import truth as truth_table
from hoi.tables.fits import read_fit_table


def _flow_file(path, held):
    save_flow(HOIFlow(FlowConfig(dim=9, depth=1, width=8, condition="none")), path, {"validation_videos": held})
    return path


def test_held_out_videos_are_the_default_flows_and_every_flow_must_agree(tmp_path):
    ref = _flow_file(tmp_path / "default.pt", ["v003", "v001"])
    same = _flow_file(tmp_path / "same.pt", ["v001", "v003"])
    other = _flow_file(tmp_path / "other.pt", ["v001", "v002"])
    assert held_out_videos(ref, [same]) == ["v001", "v003"]
    with pytest.raises(ValueError, match="other.pt: held out train videos"):
        held_out_videos(ref, [same, other])
    with pytest.raises(ValueError, match="none.pt: the flow held no train video out"):
        held_out_videos(_flow_file(tmp_path / "none.pt", []))


def test_validation_table_means_each_method_over_categories_and_marks_gaps():
    rec = lambda m, c, t, n: {"method": m, "category": c, "translation_cm_mean": t, "frames": n}  # noqa: E731
    md = validation_markdown(
        [rec("ours", "cello", 4.0, 10), rec("ours", "violin", 8.0, 9), rec("prior", "cello", 5, 10)]
    )
    assert "| ours | 4.00 | 8.00 | 6.00 |" in md
    assert "| prior | 5.00 | – | – |" in md  # no mean over a missing category
    assert "cello 10" in md and "violin 9" in md
    with pytest.raises(ValueError, match="no validation records"):
        validation_markdown([])


def _tiny_copy(tiny_run, tmp_path):
    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)
    return tmp


def test_validation_fits_fit_the_held_out_train_videos_and_score_them(tiny_run, tmp_path):
    """The target on (a copy of) the tiny run: each job fits exactly the videos the default flow held out, all train
    videos, and its score is the mean of |t_pred - t_true| written out again as a loop over the fit table's rows."""
    tmp = _tiny_copy(tiny_run, tmp_path)
    cfg = write_config(tmp / "val.yaml", "results", **{"fit.validation": ["isolation", "ours"]})
    snakemake("--keep-going", "validation_fits", config_file=cfg, cwd=tmp)  # an option ends --configfile
    res = tmp / "results"
    md = (res / "metrics/validation_fits.md").read_text()
    assert "| isolation |" in md and "| ours |" in md
    world = {c: (res / f"world/{c}/manifest.csv").read_text() for c in ("basketball", "skateboard")}
    for c in ("basketball", "skateboard"):
        held = flow_metadata(res / f"flow/{c}.pt")["validation_videos"]
        train = [ln.split(",")[1] for ln in world[c].splitlines()[1:] if ln.split(",")[3] == "train"]
        assert held and set(held) <= set(train), (held, train)
        for m in ("isolation", "ours"):
            rec = json.loads((res / f"validation/fit/{m}/{c}.json").read_text())
            assert rec["videos"] == sorted(held) and rec["frames"] > 0
            assert {v for v, _ in rec["keys"]} <= set(held)
            truth = {v: res / f"world/{c}/train.truth.parquet" for v in held}
            keys, err = translation_errors_cm(res / f"validation/fit/{m}/{c}.parquet", truth)
            fit, _ = read_fit_table(res / f"validation/fit/{m}/{c}.parquet")
            loop = []
            for j in range(len(fit["video"])):
                t = gather_rows(truth, truth_table.SCHEMA, [fit["video"][j]], [fit["frame_id"][j]], ["obj_t"])["obj_t"][
                    0
                ]
                loop.append(100 * np.sqrt(sum((float(fit["obj_t"][j][a]) - float(t[a])) ** 2 for a in range(3))))
            assert np.allclose(err, loop) and np.isclose(rec["translation_cm_mean"], np.mean(loop))


def test_validation_fit_jobs_list_no_test_video(tmp_path):
    """The dry run of the default config's target: every validation fit reads train videos' files only."""
    from hoi.config import load_config_file, world_settings
    from hoi.synth.split import synthetic_videos

    cfg = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    test_videos = {
        c: [v for v, s in synthetic_videos(world_settings(cfg, c)["videos"], cfg["seed"], c).items() if s == "test"]
        for c in cfg["categories"]
    }
    jobs = planned_inputs(snakemake("-n", "validation_fits", results=str(tmp_path / "r")))
    val = [(r, i) for r, i in jobs if r == "validation_fit"]
    assert len(val) == 8 * len(cfg["fit"]["validation"])
    assert _test_video_files(val, test_videos) == {}
    assert all(any(p.endswith("/train") for p in i) for _, i in val)  # the train split's annotations
