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
