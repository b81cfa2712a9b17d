"""hoi.settings.run: the stages' typed settings of one run, with the category's entry and the method or variant
merged, and what each job reads (needs()), checked against the merge and the rules written out again here."""

import copy
import subprocess
import sys
from pathlib import Path

import pytest

from hoi.config import load_config_file
from hoi.settings.run import RunSettings

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def config():
    config = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    config["fit"]["per_category"] = {"cello": {"lr": 0.5, "virtual_cameras": 4}}
    config["flow"]["per_category"] = {"cello": {"width": 32}}
    return config


def test_the_run_settings_import_without_torch():
    code = "import sys, hoi.settings.run; assert 'torch' not in sys.modules, 'torch imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_fits_settings_merge_defaults_then_the_category_then_the_method(config):
    run = RunSettings(config)
    defaults, cello = config["fit"]["defaults"], config["fit"]["per_category"]["cello"]
    for method, entry in config["fit"]["methods"].items():
        job = run.fit(method, "cello")
        expected = dict(defaults)
        for layer in (cello, entry):
            for k, v in layer.items():
                expected[k] = v
        assert job.settings == expected, method
        assert "flow" not in job.params and job.params == {k: v for k, v in expected.items() if k != "flow"}
        assert job.flow.variant == entry.get("flow") and job.flow.category == "cello"
    assert run.fit("ours_m8", "cello").settings["virtual_cameras"] == 8  # the method beats the category
    assert run.fit("ours", "cello").settings["lr"] == 0.5 and run.fit("ours", "violin").settings["lr"] == defaults["lr"]
    assert run.fit("ours", "cello") is run.fit("ours", "cello")  # built once


def test_a_flows_settings_merge_the_category_then_the_variant(config):
    run = RunSettings(config)
    for variant, overrides in config["flow"]["variants"].items():
        job = run.flow("cello", variant)
        expected = {**config["flow"]["defaults"], "width": 32, **overrides}
        assert job.settings == expected, variant
    assert run.fit("ours_sup_3d", "cello").flow.supervision == "3d"
    assert run.fit("ours", "cello").flow.supervision == config["flow"]["defaults"]["supervision"]
    with pytest.raises(ValueError, match="unknown flow variant 'nosuch'"):
        run.flow("cello", "nosuch")


def test_each_jobs_needs_follow_its_settings(config):
    """needs() against the rules written out: the prior reads the flow and the crops; the contact term the mean
    occlusion maps; the oracles (the true layout, a flow of the true archetype or items) the test truth; the 2d-gt
    and 3d flows the train truth, 2d-gt the gt grouping; the gt and oracle groupings the train truth."""
    run = RunSettings(config)
    variants = config["flow"]["variants"]
    for method, entry in config["fit"]["methods"].items():
        s = {**config["fit"]["defaults"], **entry}
        flow = {**config["flow"]["defaults"], **variants.get(entry.get("flow"), {})}
        prior = s["interaction"] == "wildhoi" and s["lambda_prior"] > 0
        oracle_flow = flow["condition"] == "archetype" or flow["annotations"] == "oracle"
        assert run.fit(method, "violin").needs() == {
            "flow": prior,
            "frames": prior,
            "mean": s["interaction"] == "wildhoi" and s["lambda_contact"] > 0,
            "truth": s["interaction"] == "oracle" or (prior and oracle_flow),
        }, method
    assert run.fit("isolation", "violin").needs() == dict.fromkeys(("flow", "frames", "mean", "truth"), False)
    assert run.flow("violin").needs() == {"knn": None, "truth": []}
    assert run.flow("violin", "sup-2d-gt").needs()["knn"] == "gt"
    assert run.flow("violin", "oracle-annotations").needs() == {"knn": "oracle", "truth": ["annotations 'oracle'"]}
    assert not run.knn("violin").needs()["truth"] and run.knn("violin", "gt").needs()["truth"]
    assert run.knn("violin", "oracle").needs()["truth"]
    with pytest.raises(ValueError, match="unknown knn variant"):
        run.knn("violin", "nosuch")


def test_the_tables_settings_the_ablations_methods_and_the_diagnosis(config):
    run = RunSettings(config)
    rec = run.fit("ours_sup_3d", "cello").table_settings(8)
    assert rec["flow_supervision"] == "3d" and rec["train_videos"] == 8 and rec["virtual_cameras"] == 4
    assert run.methods() == config["fit"]["run"]
    assert run.methods("losses") == ["isolation", "phosa", "ours", "contact", "prior"]  # run first, once each
    ladder = config["fit"]["ablations"]["prior_diagnosis"]
    expected = {}
    for m in ladder:
        s = {**config["fit"]["defaults"], **config["fit"]["methods"][m]}
        if s["interaction"] == "wildhoi" and s["lambda_prior"] > 0:
            expected[s.get("flow") or "default"] = s.get("flow")
    assert run.diagnosis_flows("cello") == expected and expected["default"] is None and len(expected) > 4
    landscape = run.diagnosis_landscape("cello")
    assert landscape["virtual_cameras"] == 4 and landscape["offsets_cm"] == [-50, 50, 10]
    assert run.rung_label("ours_noise_001") == "flow noise-001 (noise 0.01)"
    assert run.rung_label("ours") == "ours (default)"


def test_bad_method_names_fail_when_the_settings_are_built(config):
    bad = copy.deepcopy(config)
    bad["fit"]["methods"]["init"] = {}
    with pytest.raises(ValueError, match="may not name a method 'init'"):
        RunSettings(bad)
    bad = copy.deepcopy(config)
    bad["fit"]["ablations"]["losses"] = ["ours", "nosuch"]
    with pytest.raises(ValueError, match=r"not in fit.methods: \['nosuch'\]"):
        RunSettings(bad)
    with pytest.raises(ValueError, match="no fit method 'nosuch'"):
        RunSettings(config).fit("nosuch", "cello")


# ---- hoi.settings.inputs: each job's input paths


def _inputs(config, **data):
    from types import SimpleNamespace

    from hoi.settings.inputs import JobInputs
    from hoi.tables.manifest import Manifest, VideoEntry

    config = copy.deepcopy(config)
    config["data"].update(data)
    vids = {f"v{i:03d}": ("train" if i < 6 else "test") for i in range(8)}
    entries = {
        c: {
            v: VideoEntry(c, v, f"/videos/{c}/{v}.mp4", s, f"/det/{c}/{v}.parquet", f"/gt/{c}/{v}.parquet")
            for v, s in vids.items()
        }
        for c in ("cello", "skateboard")
    }
    return JobInputs(Path("res"), config, RunSettings(config), Manifest(entries)), SimpleNamespace, vids


def _files(inputs) -> list[str]:
    out = []
    for v in inputs.values():
        out += [v] if isinstance(v, str) else list(v)
    return out


def test_no_learning_job_lists_a_test_videos_file_and_the_fits_read_only_test_videos(config):
    paths, wc, vids = _inputs(config)
    test = [v for v, s in vids.items() if s == "test"]
    learning = [
        paths.knn(wc(category="cello")),
        paths.flow(wc(category="cello")),
        paths.validation_fit(wc(category="cello", method="ours")),
        paths.loop_train(wc(category="cello", round="2")),
    ]
    for inputs in learning:
        assert not [f for f in _files(inputs) if any(f"/{v}." in f for v in test)], inputs
    fit = paths.fit(wc(category="cello", method="ours", subset=""))
    assert sorted(fit["detections"]) == [f"/det/cello/{v}.parquet" for v in test]
    assert fit["flow"] == "res/flow/cello.pt" and fit["mean"] == "res/occlusion/cello.mean.npz"
    # a data-scale subset's fit reads the subset's flow and maps
    scaled = paths.fit(wc(category="cello", method="ours", subset="scale/n4/"))
    assert scaled["flow"] == "res/scale/n4/flow/cello.pt" and len(paths.train_videos("cello", "scale/n4/")) == 4


def test_the_stages_read_the_loops_tables_with_object_annotation_loop(config):
    clicks, wc, vids = _inputs(config)
    loop, _, _ = _inputs(config, object_annotation="loop")
    assert clicks.detections("cello", ["v000", "v007"]) == ["/det/cello/v000.parquet", "/det/cello/v007.parquet"]
    assert loop.detections("cello", ["v000", "v007"]) == [
        "res/loop/cello/train.detections.parquet",
        "res/loop/cello/test.detections.parquet",
    ]
    # the loop's own merge reads the producer's tables, never its own output
    merge = loop.loop_annotations(wc(category="cello", split="test"))
    assert merge["detections"] == ["/det/cello/v006.parquet", "/det/cello/v007.parquet"]
    assert loop.loop_tasks("cello", "r0").endswith("start.tasks.parquet")
    assert loop.loop_tasks("cello", "r2") == "res/loop/cello/r1/review.tasks.parquet"


def test_the_summary_reference_is_the_configured_full_method(config):
    ref = RunSettings(config).summary_reference()
    assert ref == {
        "virtual_cameras": config["fit"]["defaults"]["virtual_cameras"],
        "flow_supervision": config["flow"]["defaults"]["supervision"],
    }
