"""One tuning budget per method (fit.tuning; hoi.settings.tuning, hoi.fit.tuning): the default grids, their checks,
the choice rule against a loop written out again here, the choice merged into a fit's settings, and the tiny DAG
with tuning on (no tuning job reads a test video; the fits read their method's choice and fit with it; the summary
shows the Tuning section)."""

import copy
import itertools
import json
import math
import random
import shutil
from pathlib import Path

import pytest
from dag import ROOT, snakemake, write_config

from hoi.config import deep_merge, load_config_file
from hoi.fit.tuning import choose_setting, tuning_markdown, tuning_section
from hoi.settings.run import RunSettings
from hoi.settings.tuning import TUNABLE, check_grid, tuned_settings

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
REGULARISATION = ("lambda_j", "lambda_coor", "lambda_norm", "lambda_scale", "pose_weight", "shape_weight")


@pytest.fixture(scope="module")
def config():
    return load_config_file(ROOT / "config/config.yaml", SCHEMA)


def _enabled(config, grids=None):
    cfg = copy.deepcopy(config)
    cfg["fit"]["tuning"]["enabled"] = True
    if grids is not None:
        cfg["fit"]["tuning"]["grids"] = grids
    return cfg


def test_the_default_grids_give_each_tuned_method_nine_settings_of_its_own_weights(config):
    tuning = config["fit"]["tuning"]
    assert tuning["enabled"] is False  # the default DAG is unchanged
    grids = tuning["grids"]
    assert sorted(grids) == ["contact", "ours", "phosa", "prior"]  # isolation has no weight of its own
    assert {m: len(g) for m, g in grids.items()} == {"contact": 9, "ours": 9, "phosa": 9, "prior": 9}
    ours = [(s["lambda_prior"], s["lambda_contact"]) for s in grids["ours"]]
    assert sorted(ours) == sorted(itertools.product({p for p, _ in ours}, {c for _, c in ours}))  # 3 x 3
    assert len({p for p, _ in ours}) == 3 and len({c for _, c in ours}) == 3 and (1.0, 1.0) in ours
    assert all(set(s) == {"lambda_prior"} for s in grids["prior"]) and {"lambda_prior": 0.1} in grids["prior"]
    assert all(set(s) == {"lambda_contact"} for s in grids["contact"]) and {"lambda_contact": 1.0} in grids["contact"]
    assert all(set(s) == set(TUNABLE["phosa"]) for s in grids["phosa"])
    assert {"lambda_coarse": 1.0, "lambda_fine": 1.0, "lambda_depth": 0.01} in grids["phosa"]  # the authors'
    assert not {k for g in grids.values() for s in g for k in s} & set(REGULARISATION)
    run = RunSettings(_enabled(config))  # the checks pass: distinct settings, the methods' own weights
    assert run.tuned_methods() == ["ours", "prior", "contact", "phosa"]
    assert run.tuned_methods(config["fit"]["run"]) == ["phosa", "ours"]
    assert RunSettings(config).tuned_methods() == []


def test_a_tuning_fit_is_the_methods_fit_with_the_setting_merged_over_it(config):
    run = RunSettings(_enabled(config))
    for method, grid in config["fit"]["tuning"]["grids"].items():
        for i, setting in enumerate(grid):
            job, base = run.tuning_fit(method, i, "cello"), run.fit(method, "cello")
            expected = dict(base.settings)
            for k, v in setting.items():
                expected[k] = v
            assert job.settings == expected and job.flow is base.flow
            assert job.needs() == base.needs()  # a setting changes how strongly a term pulls, not which terms
    with pytest.raises(ValueError, match="has 9 settings, no setting 9"):
        run.tuning_fit("ours", 9, "cello")
    with pytest.raises(ValueError, match="no grid"):
        run.tuning_grid("isolation")


def test_a_grid_may_only_scale_the_methods_own_terms(config):
    bad = {
        "a weight the method does not use": ({"contact": [{"lambda_prior": 0.1}]}, "own weights are"),
        "the other interaction's weight": ({"phosa": [{"lambda_contact": 1.0}]}, "own weights are"),
        "isolation": ({"isolation": [{"lambda_prior": 1.0}]}, "no weight of its own"),
        "a duplicate": ({"prior": [{"lambda_prior": 0.1}, {"lambda_prior": 0.1}]}, "the same weights as setting 0"),
        "the method's own values": ({"ours": [{"lambda_contact": 1.0}, {"lambda_prior": 1.0}]}, "same weights as"),
        "unequal budgets": ({"prior": [{"lambda_prior": 0.1}], "contact": [{}, {}]}, "same number of settings"),
        "an unknown method": ({"nosuch": [{"lambda_prior": 1.0}]}, "not in fit.methods"),
    }
    for name, (grids, message) in bad.items():
        with pytest.raises(ValueError, match=message):
            RunSettings(_enabled(config, grids))
            pytest.fail(name)
    with pytest.raises(ValueError, match="finite number > 0"):
        check_grid("prior", RunSettings(config).fit("prior", "cello").settings, [{"lambda_prior": 0.0}])
    RunSettings(
        copy.deepcopy(config) | {"fit": {**config["fit"], "tuning": {"enabled": False, "grids": bad["isolation"][0]}}}
    )


def _record(method, category, settings, cm, keys=(("v001", 0), ("v001", 1))):
    return {
        "method": method,
        "category": category,
        "settings": {"lambda_prior": 1.0, "lambda_contact": 1.0, "lr": 0.02, **settings},
        "videos": ["v001"],
        "frames": len(keys),
        "translation_cm_mean": cm,
        "keys": [list(k) for k in keys],
    }


def _naive_choice(grid, scores):
    """The rule written out: each setting's mean over categories; the lowest, the first of equal ones."""
    best, best_mean = None, None
    for i in range(len(grid)):
        vals = [scores[(i, c)] for c in sorted({c for _, c in scores})]
        mean = sum(vals) / len(vals)
        if not math.isfinite(mean):
            continue
        if best is None or mean < best_mean:
            best, best_mean = i, mean
    return best, best_mean


def test_the_choice_is_the_lowest_mean_over_categories_ties_to_the_lower_index():
    grid = [{"lambda_prior": v} for v in (0.1, 0.3, 1.0, 3.0)]
    rng = random.Random(2)
    for trial in range(20):
        scores = {(i, c): rng.choice([5.0, 6.0, 7.0, rng.uniform(4, 9)]) for i in range(4) for c in ("a", "b", "c")}
        if trial == 0:  # a tie between settings 1 and 3, both best
            scores |= {(1, "a"): 4.0, (1, "b"): 4.0, (1, "c"): 4.0, (3, "a"): 3.0, (3, "b"): 5.0, (3, "c"): 4.0}
        if trial == 1:  # a diverged fit ranks last
            scores[(0, "a")] = float("nan")
        records = [_record("prior", c, grid[i], scores[(i, c)]) for (i, c) in scores]
        rng.shuffle(records)
        choice = choose_setting("prior", grid, records)
        want, want_mean = _naive_choice(grid, scores)
        assert choice["chosen"]["index"] == want and math.isclose(choice["chosen"]["mean_cm"], want_mean)
        assert choice["chosen"]["overrides"] == grid[want] == choice["chosen"]["weights"] and choice["grid"] == grid
        assert [s["index"] for s in choice["scores"]] == [0, 1, 2, 3]
        for s in choice["scores"]:
            assert s["per_category"] == {c: scores[(s["index"], c)] for c in ("a", "b", "c")}
        if trial == 0:
            assert choice["chosen"]["index"] == 1
    assert choice["categories"] == ["a", "b", "c"] and choice["videos"] == {c: ["v001"] for c in "abc"}


def test_the_choice_refuses_records_that_do_not_make_a_full_comparable_grid():
    grid = [{"lambda_prior": 0.1}, {"lambda_prior": 0.3}]
    full = [_record("prior", c, s, 5.0) for s in grid for c in ("a", "b")]
    cases = {
        "no tuning record of": full[:-1],
        "a second record of setting 1": full + [full[-1]],
        "a record of method 'ours'": full[:-1] + [_record("ours", "b", grid[1], 5.0)],
        "match 0 settings": full[:-1] + [_record("prior", "b", {"lambda_prior": 2.0}, 5.0)],
        "different held-out frames": full[:-1] + [_record("prior", "b", grid[1], 5.0, keys=[("v001", 0)])],
    }
    for message, records in cases.items():
        with pytest.raises(ValueError, match=message):
            choose_setting("prior", grid, records)


def test_a_choice_is_merged_into_the_fit_and_the_metric_settings(tmp_path):
    grid = [
        {"lambda_coarse": 1.0, "lambda_fine": 1.0, "lambda_depth": 0.01},
        {"lambda_coarse": 3.0, "lambda_fine": 0.3, "lambda_depth": 0.03},
    ]
    records = [_record("phosa", c, s, cm) for s, cm in zip(grid, (9.0, 8.0)) for c in ("a", "b")]
    choice = choose_setting("phosa", grid, records)
    path = tmp_path / "phosa.json"
    path.write_text(json.dumps(choice))
    fit = {"lambda_coarse": 1.0, "lambda_fine": 1.0, "lambda_depth": 0.01, "lambda_prior": 0.0, "lr": 0.02}
    merged, tags = tuned_settings(fit, path, "phosa")
    assert merged == {**fit, **grid[1]} and tags == {"tuning_setting": "1"}
    table = {"lambda_prior": 0.0, "lambda_contact": 0.0, "interaction": "phosa"}
    assert tuned_settings(table, path, "phosa") == (table, {"tuning_setting": "1"})  # no PHOSA weight there
    assert tuned_settings(fit, None, "phosa") == (fit, {})
    with pytest.raises(ValueError, match="the choice of method 'phosa', not 'ours'"):
        tuned_settings(fit, path, "ours")
    md = tuning_markdown(choice)
    assert "| 1 (chosen) | 3 | 0.3 | 0.03 | 8.00 | 8.00 | 8.00 |" in md and "| 0 | 1 | 1 | 0.01 | 9.00" in md
    section = tuning_section([choice], ["isolation", "phosa"])
    assert (
        section.startswith("## Tuning")
        and "| phosa | 2 | 1 | lambda_coarse 3, lambda_fine 0.3, lambda_depth 0.03 | 8.00 |" in section
    )
    assert "Not tuned (no grid; their configured weights): isolation." in section and md.rstrip() in section


# ---- the tiny DAG with tuning on

#: small grids of two settings each (the real config's have 9: test above)
GRIDS = {
    "ours": [{"lambda_prior": 0.3}, {"lambda_prior": 3.0, "lambda_contact": 0.5}],
    "prior": [{"lambda_prior": 0.05}, {"lambda_prior": 0.3}],
    "contact": [{"lambda_contact": 0.5}, {"lambda_contact": 2.0}],
    "phosa": [{"lambda_coarse": 0.3}, {"lambda_coarse": 3.0, "lambda_depth": 0.03}],
}
TUNING_RULES = ("tuning_fit", "tuning_choice", "tuning_summary")


def _planned(proc) -> list[tuple[str, list[str], dict[str, str]]]:
    """``(rule, input paths, wildcards)`` of every job in a dry run's listing."""
    jobs = []
    for line in (proc.stdout + proc.stderr).splitlines():
        if line.startswith("rule ") and line.rstrip().endswith(":"):
            jobs.append((line[5:].strip().rstrip(":"), [], {}))
        elif jobs and line.startswith("    input: "):
            jobs[-1][1].extend(p.strip() for p in line[len("    input: ") :].split(","))
        elif jobs and line.startswith("    wildcards: "):
            jobs[-1][2].update(kv.strip().split("=", 1) for kv in line[len("    wildcards: ") :].split(","))
    return jobs


def _tiny_test_videos(cfg_path):
    from hoi.config import world_settings
    from hoi.synth.split import synthetic_videos

    cfg = load_config_file(ROOT / "config/config.yaml", SCHEMA, [cfg_path])
    return {
        c: [v for v, s in synthetic_videos(world_settings(cfg, c)["videos"], cfg["seed"], c).items() if s == "test"]
        for c in cfg["categories"]
    }


def _test_files(inputs, test_videos):
    """The inputs that hold a test video's data: its own file, a test split's folder or a world's test table."""
    bad = []
    for p in inputs:
        parts = Path(p).parts
        if len(parts) >= 2 and parts[-2] in test_videos:
            name = parts[-1]
            if name.split(".")[0] in test_videos[parts[-2]] or name.startswith("test.") or name == "test":
                bad.append(p)
    return bad


@pytest.mark.slow
def test_no_tuning_job_reads_a_test_video_and_the_tuned_fits_read_their_choice(tmp_path):
    cfg = write_config(tmp_path / "c.yaml", tmp_path / "r", **{"fit.tuning": {"enabled": True, "grids": GRIDS}})
    test_videos = _tiny_test_videos(cfg)
    assert all(test_videos.values())
    jobs = _planned(snakemake("-n", "all", "ablation_losses", "tuning", config_file=cfg))
    tuning = [(r, i) for r, i, _ in jobs if r in TUNING_RULES]
    assert sum(r == "tuning_fit" for r, _ in tuning) == 4 * 2 * 2  # methods x settings x categories
    assert sum(r == "tuning_choice" for r, _ in tuning) == 4 and sum(r == "tuning_summary" for r, _ in tuning) == 1
    bad = {r: _test_files(i, test_videos) for r, i in tuning if _test_files(i, test_videos)}
    assert bad == {}, bad
    # the check itself sees a test video's file: the test fits read the test split
    assert all(_test_files(i, test_videos) for r, i, _ in jobs if r == "fit")
    res = str(tmp_path / "r")
    scored = [(r, i, w) for r, i, w in jobs if r in ("fit", "metrics")]
    assert {w["method"] for _, _, w in scored} == {"isolation", "contact", "prior", "ours", "phosa"}
    for rule, inputs, wc in scored:
        choice = [p for p in inputs if p.startswith(f"{res}/tuning/")]
        assert choice == ([f"{res}/tuning/{wc['method']}.json"] if wc["method"] in GRIDS else []), (rule, inputs)
    summary = next(i for r, i, _ in jobs if r == "summary")
    assert f"{res}/metrics/tuning.md" in summary
    # tuning off: no tuning job, no fit reads a choice
    off = write_config(tmp_path / "off.yaml", tmp_path / "r", **{"fit.tuning": {"enabled": False, "grids": GRIDS}})
    plain = _planned(snakemake("-n", "all", "ablation_losses", config_file=off))
    assert not [r for r, _, _ in plain if r in TUNING_RULES]
    assert not [p for _, i, _ in plain for p in i if "/tuning/" in p]


def test_a_tuned_run_fits_with_its_choice_and_the_summary_shows_it(tiny_run, tmp_path):
    """On a copy of the finished tiny run: tuning on reruns the tuned methods' fits with the chosen weights (the
    choice the rule written out again picks from the tuning fits' records), leaves isolation's fit alone, and the
    summary gets the Tuning section."""
    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)
    res = tmp / "results"
    before = (res / "fit/isolation/basketball.parquet").stat().st_mtime_ns
    cfg = write_config(tmp / "tuned.yaml", "results", **{"fit.tuning": {"enabled": True, "grids": GRIDS}})
    snakemake("results/metrics/summary.md", config_file=cfg, cwd=tmp)  # a target ends --configfile
    summary = (res / "metrics/summary.md").read_text()
    assert "## Tuning" in summary and "Not tuned (no grid; their configured weights): isolation." in summary
    assert (res / "fit/isolation/basketball.parquet").stat().st_mtime_ns == before  # untuned: not refitted
    run = RunSettings(load_config_file(ROOT / "config/config.yaml", SCHEMA, [cfg]))
    from hoi.tables.fits import read_fit_table

    for method in ("ours", "phosa"):  # the run's tuned methods
        choice = json.loads((res / f"tuning/{method}.json").read_text())
        scores = {}
        for i in range(2):
            for c in ("basketball", "skateboard"):
                rec = json.loads((res / f"tuning/fit/{method}/s{i}/{c}.json").read_text())
                assert {v for v, _ in rec["keys"]} <= set(rec["videos"])
                scores[(i, c)] = rec["translation_cm_mean"]
        assert choice["chosen"]["index"] == _naive_choice(GRIDS[method], scores)[0]
        chosen = GRIDS[method][choice["chosen"]["index"]]
        assert f"### Tuning: {method}" in summary and f"| {choice['chosen']['index']} (chosen) |" in summary
        for c in ("basketball", "skateboard"):
            _, meta = read_fit_table(res / f"fit/{method}/{c}.parquet")
            want = deep_merge(run.fit(method, c).params, chosen)
            assert {k: meta["settings"][k] for k in want} == want
            fit_run = json.loads((res / f"tracking/records/fit/{method}/{c}.json").read_text())
            assert {k: fit_run["params"][f"fit.{k}"] for k in chosen} == {k: str(v) for k, v in chosen.items()}
            assert fit_run["tags"]["tuning_setting"] == str(choice["chosen"]["index"])
            record = json.loads((res / f"metrics/{method}/{c}.json").read_text())
            for k in ("lambda_prior", "lambda_contact"):
                assert record["settings"][k] == want[k]
