"""The unseen-interaction probe (world.unseen_archetype, docs/evidence.md "Unseen interactions"): the world's
assignment (the held-out archetype in no train video, in every probe video, the default world unchanged), the metrics'
flag and the headline's exclusion against naive loops, the probe's table against a naive recomputation from
frames.csv files written here, the evidence's read, the config schema, and the probe config's dry-run DAG."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from dag import ROOT, snakemake

from hoi.config import ConfigError, load_config_file, world_settings
from hoi.io import write_table
from hoi.metrics.evaluate import METRIC_KEYS
from hoi.metrics.evidence import read_frames
from hoi.metrics.per_frame import UNSEEN, read_per_frame
from hoi.metrics.summary.unseen import read_probe_frames, target_verdict, unseen_markdown, unseen_probe
from hoi.seeding import rng as make_rng
from hoi.synth import load_archetypes, synthetic_videos
from hoi.synth.split import UNSEEN_MIN_ARCHETYPES, probe_videos, unseen_count, world_job_settings, world_videos
from hoi.synth.world import assign_archetypes, plan_video, unseen_archetype, video_archetypes
from hoi.tables.truth import unseen_archetypes

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
CONFIG = ROOT / "config/config.yaml"
PROBE = ROOT / "config/probe_unseen.yaml"
THREE = ("barbell", "baseball_bat", "basketball", "bicycle", "skateboard", "tennis_racket")
TWO = ("cello", "violin")


def _settings(category, videos=0, **over):
    s = world_settings(load_config_file(CONFIG, SCHEMA), category)
    return {**s, "unseen_archetype": {"videos": videos}, **over}


def _before_probe(split, archetypes, seed, category):
    """assign_archetypes as it was before the probe existed, written out again."""
    r = make_rng(seed, "archetypes", category)
    train = [v for v, sp in split.items() if sp == "train"]
    order = r.permutation(len(archetypes))
    out = {v: archetypes[int(order[i % len(order)])] for i, v in enumerate(train)}
    pool = [a for a in archetypes if a.name in sorted({a.name for a in out.values()})]
    w = np.array([a.weight for a in pool])
    for v, sp in split.items():
        if sp == "test":
            out[v] = pool[int(r.choice(len(pool), p=w / w.sum()))]
    return out


# ---- the world
def test_the_categories_with_three_archetypes_are_the_probes():
    assert {c for c in (*THREE, *TWO) if len(load_archetypes(c)) >= UNSEEN_MIN_ARCHETYPES} == set(THREE)
    assert all(unseen_count(_settings(c, 16), c) == 16 for c in THREE)
    assert all(unseen_count(_settings(c, 16), c) == 0 for c in TWO)


@pytest.mark.parametrize("category", THREE)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_held_out_archetype_is_in_no_train_video_and_in_every_probe_video(category, seed):
    s, arch = _settings(category, 16), load_archetypes(category)
    split, probe = world_videos(s, seed, category), probe_videos(s, category)
    held = unseen_archetype(arch, s, seed, category)
    got = assign_archetypes(split, arch, seed, category, held, probe)
    ordinary = synthetic_videos(s["videos"], seed, category)
    # the ordinary split is unchanged; the probe's ids continue after it, all test
    assert {v: sp for v, sp in split.items() if v not in probe} == ordinary
    assert probe == [f"v{i:03d}" for i in range(40, 56)] and all(split[v] == "test" for v in probe)
    train = {got[v].name for v, sp in split.items() if sp == "train"}
    assert held.name not in train and len(train) == len(arch) - 1  # the others all have train videos
    assert {got[v].name for v in probe} == {held.name}
    assert {got[v].name for v, sp in ordinary.items() if sp == "test"} <= train
    # its own stream: the same archetype whatever the number of probe videos, and seeded
    assert unseen_archetype(arch, _settings(category, 1), seed, category) == held
    assert held.name == arch[int(make_rng(seed, "unseen_archetype", category).integers(len(arch)))].name


@pytest.mark.parametrize("category", [*THREE, *TWO])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_without_the_probe_the_world_is_what_it_was(category, seed):
    """videos: 0 (and any count for a category of two archetypes): the same split, the same assignment as before the
    probe existed, every archetype to draw from, and the world job's settings without the key."""
    arch = load_archetypes(category)
    for s in [_settings(category, 0)] + ([_settings(category, 16)] if category in TWO else []):
        split = world_videos(s, seed, category)
        assert split == synthetic_videos(s["videos"], seed, category) and probe_videos(s, category) == []
        assert unseen_archetype(arch, s, seed, category) is None
        old = _before_probe(split, arch, seed, category)
        assert assign_archetypes(split, arch, seed, category) == old
        drawn_from, assigned = video_archetypes(split, arch, s, seed, category)
        assert drawn_from == arch and assigned == old
        assert "unseen_archetype" not in world_job_settings(s, category)
    assert "unseen_archetype" in world_job_settings(_settings(category, 16), category) or category in TWO


def test_the_default_worlds_assignment_is_the_one_recorded_before_the_probe():
    """seed 0's assignment of every category of config/config.yaml, hashed when the probe did not exist yet."""
    cfg = load_config_file(CONFIG, SCHEMA)
    names = []
    for c in cfg["categories"]:
        s = world_settings(cfg, c)
        split = world_videos(s, 0, c)
        _, got = video_archetypes(split, load_archetypes(c), s, 0, c)
        names += [(c, v, sp, got[v].name) for v, sp in sorted(split.items())]
    digest = hashlib.sha256(json.dumps(names).encode()).hexdigest()
    assert digest == "0327edd4aef4a6ec08cceed729160dc25eb4c25420eb8afa97e29c9019c96ba0"


class _Body:
    """What plan_video asks of a body model."""

    def sample_betas(self, rng, n, scale):
        return rng.normal(0.0, scale, (n, 10))


@pytest.mark.parametrize("mode", ["balanced", "drawn"])
def test_the_plans_follow_the_assignment_and_are_unchanged_without_the_probe(mode):
    """The video plans of both archetype modes: with the probe no train or ordinary test plan has the held-out
    archetype and every probe plan has it; without it the plans are those drawn from every archetype as before (the
    same draws: the archetype drawn first, then everything else)."""
    c, seed, arch = "skateboard", 3, load_archetypes("skateboard")
    s = _settings(c, 6, archetypes=mode)
    split = world_videos(s, seed, c)
    drawn_from, assigned = video_archetypes(split, arch, s, seed, c)
    held = unseen_archetype(arch, s, seed, c)
    plans = {v: plan_video(c, v, sp, s, seed, _Body(), drawn_from, assigned.get(v)) for v, sp in split.items()}
    probe = set(probe_videos(s, c))
    assert all((p.archetype.name == held.name) == (v in probe) for v, p in plans.items())
    off = _settings(c, 0, archetypes=mode)
    split = world_videos(off, seed, c)
    drawn_from, assigned = video_archetypes(split, arch, off, seed, c)
    old = _before_probe(split, arch, seed, c) if mode == "balanced" else {}
    for v, sp in split.items():
        new, before = (
            plan_video(c, v, sp, off, seed, _Body(), drawn_from, assigned.get(v)),
            plan_video(c, v, sp, off, seed, _Body(), arch, old.get(v)),
        )
        assert new.archetype.name == before.archetype.name and np.array_equal(new.betas, before.betas)
        assert new.azimuth == before.azimuth and new.n_away == before.n_away


def test_the_probe_config_holds_out_one_archetype_in_each_of_its_categories():
    cfg = load_config_file(CONFIG, SCHEMA, [PROBE])
    assert cfg["categories"] == list(THREE) and cfg["fit"]["run"] == ["contact", "prior", "ours"]
    assert cfg["fit"]["tuning"]["enabled"] and cfg["results"] == "results-probe"
    counts = {c: len(probe_videos(world_settings(cfg, c), c)) for c in THREE}
    assert counts == {**dict.fromkeys(THREE, 16), "tennis_racket": 24}
    # the per-category override keeps the category's own world settings (its object sizes)
    assert (
        world_settings(cfg, "tennis_racket")["object_size"]
        == world_settings(load_config_file(CONFIG, SCHEMA), "tennis_racket")["object_size"]
    )


def test_the_schema_takes_a_count_of_probe_videos_and_refuses_a_negative_one(tmp_path):
    assert load_config_file(CONFIG, SCHEMA)["world"]["defaults"]["unseen_archetype"] == {"videos": 0}
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump({"world": {"defaults": {"unseen_archetype": {"videos": 3}}}}))
    assert load_config_file(CONFIG, SCHEMA, [good])["world"]["defaults"]["unseen_archetype"] == {"videos": 3}
    for bad in ({"videos": -1}, {"videos": 1.5}, {"count": 2}):
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump({"world": {"per_category": {"cello": {"unseen_archetype": bad}}}}))
        with pytest.raises(ConfigError, match="unseen_archetype"):
            load_config_file(CONFIG, SCHEMA, [path])
    with pytest.raises(ValueError, match=">= 0"):
        unseen_count({"unseen_archetype": {"videos": -2}}, "skateboard")


# ---- the metrics' flag
def _truth_table(path, rows, unseen=None):
    """A truth table of only what the flag reads: ``rows`` [(video, frame_id, archetype)]."""
    cols = {
        "video": [r[0] for r in rows],
        "frame_id": np.array([r[1] for r in rows], dtype=np.int64),
        "archetype": [r[2] for r in rows],
    }
    write_table(path, cols, "truth", 1, {} if unseen is None else {"unseen_archetypes": unseen})
    return path


def _errors(rng, keys):
    rows = pd.DataFrame({"video": [k[0] for k in keys], "frame_id": [k[1] for k in keys]})
    for k in METRIC_KEYS:
        rows[k] = rng.uniform(0, 50, len(keys))
        rows[f"init_{k}"] = rng.uniform(0, 90, len(keys))
    return rows


def test_the_flag_and_the_headline_means_against_a_naive_loop(tmp_path):
    from hoi.metrics.stage import flag_unseen, split_means

    rng = np.random.default_rng(5)
    keys = [(f"v{v:03d}", f) for v in range(6) for f in range(3)]
    archs = {f"v{v:03d}": ("push_off" if v >= 4 else ("riding_sideways", "carry_at_side")[v % 2]) for v in range(6)}
    truth = _truth_table(tmp_path / "t.parquet", [(v, f, archs[v]) for v, f in keys], ["push_off"])
    paths = {v: truth for v in archs}
    rows = _errors(rng, keys).sample(frac=1.0, random_state=1).reset_index(drop=True)  # any order
    flagged = flag_unseen(rows, paths)
    expect = [archs[v] == "push_off" for v in flagged["video"]]
    assert flagged[UNSEEN].tolist() == expect and sum(expect) == 6
    seen, unseen = split_means(flagged)
    init_seen, init_unseen = split_means(flagged, "init_")
    for k in METRIC_KEYS:
        s = [x for x, u in zip(flagged[k], expect) if not u]
        n = [x for x, u in zip(flagged[k], expect) if u]
        assert seen[k] == pytest.approx(sum(s) / len(s)) and unseen[k] == pytest.approx(sum(n) / len(n))
        s = [x for x, u in zip(flagged[f"init_{k}"], expect) if not u]
        assert init_seen[k] == pytest.approx(sum(s) / len(s))
    assert unseen_archetypes(paths) == ["push_off"]
    # a table before the probe (no metadata), an empty list, real data ("" archetype): nothing is unseen
    for name, meta, arch in (("old", None, "push_off"), ("empty", [], "push_off"), ("real", ["push_off"], "")):
        t = _truth_table(tmp_path / f"{name}.parquet", [(v, f, arch) for v, f in keys], meta)
        got = flag_unseen(rows, {v: t for v in archs})
        assert not got[UNSEEN].any()
        means, none = split_means(got)
        assert none is None and means == {k: float(rows[k].mean()) for k in METRIC_KEYS}
    every = flagged.assign(**{UNSEEN: True})
    with pytest.raises(ValueError, match="no ordinary test frame"):
        split_means(every)


def test_the_records_and_the_frames_csv_keep_the_probe_apart(tmp_path, monkeypatch):
    """category_metrics and init_metrics on stubbed fits (the scoring itself is tested elsewhere): the headline is
    over the seen frames, the unseen ones are counted and averaged apart, the frames.csv carries the flag; without
    unseen frames the record has none of the probe's keys."""
    import hoi.metrics.stage as stage

    rng = np.random.default_rng(2)
    keys = [(f"v{v:03d}", f) for v in range(5) for f in range(2)]
    archs = {f"v{v:03d}": ("dribble" if v >= 3 else "toss_in_air") for v in range(5)}
    rows = _errors(rng, keys)
    monkeypatch.setattr(stage, "read_fit_table", lambda p: ({"video": [k[0] for k in keys]}, {}))
    monkeypatch.setattr(stage, "read_concat", lambda *a, **k: {})
    monkeypatch.setattr(stage, "load_template", lambda c: None)
    monkeypatch.setattr(stage, "table_frame", lambda cols: None)
    monkeypatch.setattr(stage, "evaluate_fit", lambda *a, **k: (rows.copy(), {}))
    settings = {"lambda_prior": 1.0, "lambda_contact": 1.0, "interaction": "wildhoi", "virtual_cameras": 2}
    settings["flow_supervision"] = "2d-knn"
    for meta, n_unseen in ((["dribble"], 4), ([], 0)):
        truth = _truth_table(tmp_path / "t.parquet", [(v, f, archs[v]) for v, f in keys], meta)
        paths = {v: truth for v in archs}
        init = stage.init_metrics("basketball", "i.parquet", paths, tmp_path / "init.json", None)
        rec = stage.category_metrics(
            "basketball",
            "ours",
            "f.parquet",
            paths,
            tmp_path / "m.json",
            tmp_path / "m.csv",
            None,
            None,
            settings,
            init_path=tmp_path / "init.json",
        )
        csv = pd.read_csv(tmp_path / "m.csv", dtype={"video": str})
        unseen = np.array([archs[v] == "dribble" for v, _ in keys]) & bool(meta)
        assert csv[UNSEEN].tolist() == unseen.tolist()
        assert rec["frames"] == init["frames"] == len(keys) - n_unseen
        for k in METRIC_KEYS:
            assert rec["metrics"][k] == pytest.approx(rows.loc[~unseen, k].mean())
            assert rec["init_metrics"][k] == pytest.approx(rows.loc[~unseen, f"init_{k}"].mean())
        if n_unseen:
            assert rec["frames_unseen"] == init["frames_unseen"] == n_unseen
            assert rec["unseen_archetypes"] == ["dribble"]
            assert rec["unseen_metrics"]["translation_cm"] == pytest.approx(rows.loc[unseen, "translation_cm"].mean())
            assert rec["unseen_init_metrics"] == init["unseen_init_metrics"]
        else:
            probe_keys = {"frames_unseen", "unseen_metrics", "unseen_init_metrics", "unseen_archetypes"}
            assert not probe_keys & (set(rec) | set(init))


# ---- the readers
def _write_frames(path, rows, flag=True):
    """A frames.csv: rows [(video, frame_id, translation_cm, unseen)] (without the flag column: as before it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    t = pd.DataFrame(rows, columns=["video", "frame_id", "translation_cm", UNSEEN])
    t.insert(2, "rotation_deg", 1.0)
    (t if flag else t.drop(columns=[UNSEEN])).to_csv(path, index=False)
    return path


def test_the_evidence_reads_the_headline_frames_only(tmp_path):
    rows = [("v000", 0, 10.0, False), ("v000", 1, 12.0, False), ("v040", 0, 90.0, True), ("v041", 2, 80.0, True)]
    for s in (0, 1, 2):
        for m in ("ours", "contact"):
            _write_frames(tmp_path / f"seed{s}/metrics/{m}/skateboard.frames.csv", rows, flag=s != 2)
    got = read_frames(tmp_path, (0, 1, 2), ("ours", "contact"))
    assert set(got["video"][got["seed"] < 2]) == {"v000"} and len(got[got["seed"] < 2]) == 8
    assert len(got[got["seed"] == 2]) == 8  # a table written before the flag: every frame is the headline's
    assert read_per_frame(tmp_path / "seed0/metrics/ours/skateboard.frames.csv", keep="unseen")["video"].tolist() == [
        "v040",
        "v041",
    ]
    _write_frames(tmp_path / "seed0/metrics/ours/skateboard.frames.csv", [("v040", 0, 1.0, True)])
    with pytest.raises(ValueError, match="no frames but the unseen-interaction probe's"):
        read_frames(tmp_path, (0, 1, 2), ("ours", "contact"))


def test_the_target_verdict_reads_the_interval_against_the_margin():
    assert target_verdict(-3.0, 1.9) == "met" and target_verdict(-3.0, 2.0) == "met"
    assert target_verdict(2.1, 5.0) == "not met"
    assert target_verdict(0.5, 2.5) == "tie" and target_verdict(-1.0, 4.0, 5.0) == "met"


def _naive_interval(diffs, n, seed=0, level=0.95):
    """The bootstrap written out: per category in sorted order, n resamples of its probe videos (a video's frames
    together), the ratio of summed differences to summed frames; the mean over categories; the percentiles."""
    g = np.random.default_rng(seed)
    reps = np.zeros(n)
    cats = sorted(diffs)
    for c in cats:
        videos = sorted(diffs[c])
        idx = g.integers(0, len(videos), size=(n, len(videos)))
        for i in range(n):
            total = count = 0.0
            for j in idx[i]:
                total += sum(diffs[c][videos[j]])
                count += len(diffs[c][videos[j]])
            reps[i] += total / count / len(cats)
    tail = (1 - level) / 2 * 100
    return tuple(float(x) for x in np.percentile(reps, [tail, 100 - tail]))


def test_the_probe_table_against_a_naive_recomputation(tmp_path):
    rng = np.random.default_rng(11)
    methods = ("contact", "prior", "ours", "isolation")
    cats = {"basketball": ["dribble"], "skateboard": ["push_off"]}
    frames = {}  # (category, video, frame) -> unseen
    for c in cats:
        for v in range(10):
            for f in range(int(rng.integers(1, 4))):
                frames[(c, f"v{v:03d}", f)] = v >= 6  # videos 6-9: the probe's
    errors = {
        (m, *k): float(rng.uniform(2, 40)) + (5.0 if m == "ours" and frames[k] else 0.0)
        for m in methods
        for k in frames
    }
    paths = []
    for m in methods:
        for c in cats:
            rows = [(v, f, errors[(m, c, v, f)], frames[(c, v, f)]) for (cc, v, f) in frames if cc == c]
            paths.append(_write_frames(tmp_path / f"metrics/{m}/{c}.frames.csv", rows))
    n = 2000
    probe = unseen_probe(read_probe_frames(paths), cats, n_resamples=n)
    assert probe["methods"] == ["ours", "prior", "contact", "isolation"] and probe["categories"] == sorted(cats)
    mean = lambda xs: sum(xs) / len(xs)  # noqa: E731
    diffs = {}
    for c in cats:
        unseen = [k for k in frames if k[0] == c and frames[k]]
        seen = [k for k in frames if k[0] == c and not frames[k]]
        row = probe["rows"][c]
        assert row["frames"] == len(unseen) and row["videos"] == len({k[1] for k in unseen}) == 4
        for m in methods:
            assert row["unseen"][m] == pytest.approx(mean([errors[(m, *k)] for k in unseen]))
            assert row["seen"][m] == pytest.approx(mean([errors[(m, *k)] for k in seen]))
        d = {}
        for k in unseen:
            d.setdefault(k[1], []).append(errors[("ours", *k)] - errors[("contact", *k)])
        diffs[c] = d
        assert row["pair"]["cm"] == pytest.approx(mean([x for xs in d.values() for x in xs]))
        low, high = _naive_interval({c: d}, n)
        assert (row["pair"]["low"], row["pair"]["high"]) == pytest.approx((low, high))
        assert row["pair"]["target"] == target_verdict(low, high)
    m_row = probe["rows"]["mean"]
    assert m_row["frames"] == sum(probe["rows"][c]["frames"] for c in cats) and m_row["videos"] == 8
    for m in methods:
        assert m_row["unseen"][m] == pytest.approx(mean([probe["rows"][c]["unseen"][m] for c in cats]))
        assert m_row["seen"][m] == pytest.approx(mean([probe["rows"][c]["seen"][m] for c in cats]))
    assert m_row["pair"]["cm"] == pytest.approx(mean([probe["rows"][c]["pair"]["cm"] for c in cats]))
    low, high = _naive_interval(diffs, n)
    assert (m_row["pair"]["low"], m_row["pair"]["high"]) == pytest.approx((low, high))
    text = unseen_markdown(probe)
    assert text.startswith("## Unseen interactions (probe)") and "| basketball | dribble |" in text
    assert f"[{m_row['pair']['low']:+.2f}, {m_row['pair']['high']:+.2f}]" in text
    assert {"met": "target **met**", "not met": "target **not met**", "tie": "a **tie** with the target"}[
        m_row["pair"]["target"]
    ] in text
    # nothing unseen (or tables from before the flag): no table
    old = [
        _write_frames(tmp_path / f"old/metrics/{m}/cello.frames.csv", [("v0", 0, 1.0, False)], flag=False)
        for m in methods
    ]
    assert unseen_probe(read_probe_frames(old)) is None and unseen_probe(read_probe_frames([])) is None


# ---- the DAG
#: the jobs that learn or select something from data (tests/test_workflow.py's MODEL_RULES, and the tuning's)
TRAINING_RULES = ("knn", "knn_variant", "flow", "flow_variant", "mean_occlusion", "validation_fit", "tuning_fit")
TRAINING_RULES += ("tuning_choice", "tuning_summary")


def test_the_probe_dag_fits_the_probe_videos_and_learns_from_no_test_video(tmp_path):
    from test_workflow import _test_video_files, planned_inputs

    cfg = load_config_file(CONFIG, SCHEMA, [PROBE])
    test_videos = {
        c: [v for v, s in world_videos(world_settings(cfg, c), cfg["seed"], c).items() if s == "test"] for c in THREE
    }
    assert {c: len(v) for c, v in test_videos.items()} == {**dict.fromkeys(THREE, 24), "tennis_racket": 32}
    proc = snakemake("-n", "all", "--configfile", str(CONFIG), str(PROBE), results=str(tmp_path / "r"))
    jobs = planned_inputs(proc)
    counts = {r: sum(j[0] == r for j in jobs) for r in {r for r, _ in jobs}}
    assert counts["world"] == counts["flow"] == 6 and counts["fit"] == counts["metrics"] == 18
    assert counts["tuning_fit"] == 3 * 9 * 6 and counts["extract_frames"] == 5 * 56 + 64
    import test_workflow

    bad = _test_video_files([(r, i) for r, i in jobs if r in TRAINING_RULES], test_videos)
    assert bad == {} and set(test_workflow.MODEL_RULES) <= set(TRAINING_RULES)
    # the probe's videos are fitted and scored with the ordinary test videos; the summary reads their frames.csv
    fits = [i for r, i in jobs if r == "metrics" and any("/skateboard.parquet" in p for p in i)]
    assert fits and all(any(p.endswith("frames/skateboard/v055.parquet") for p in i) for i in fits)
    summary = next(i for r, i in jobs if r == "summary")
    assert sum(p.endswith(".frames.csv") for p in summary) == 3 * 6
    # the default DAG's summary reads none
    plain = planned_inputs(snakemake("-n", "summary", results=str(tmp_path / "d")))
    assert not [p for r, i in plain if r == "summary" for p in i if p.endswith(".frames.csv")]
    assert Path(PROBE).is_file()
