"""hoi.metrics.evidence: the seeds' table. The paired difference and its bootstrap against naive loops written out
again here, the tie wording on constructed cases, the ablation-order check, and the CLI on tables in a seeds root."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from hoi.metrics.evidence import (
    ablation_order,
    bootstrap_means,
    evidence,
    evidence_markdown,
    main,
    paired_differences,
    paired_mean,
    read_frames,
    read_tuning,
    verdict,
    write_evidence,
)

CATS = ("cello", "violin")


def _frames(values: dict) -> pd.DataFrame:
    """``{(seed, method, category, video): [cm per frame]}`` as read_frames' DataFrame."""
    rows = [
        {"seed": s, "method": m, "category": c, "video": v, "frame_id": f, "translation_cm": x}
        for (s, m, c, v), xs in values.items()
        for f, x in enumerate(xs)
    ]
    return pd.DataFrame(rows)


def _random_world(rng, seeds=(0, 1, 2), methods=("ours", "prior"), videos=4):
    """Per seed and category a few videos of 1-3 frames (the same frames for every method), random errors."""
    values = {}
    for s in seeds:
        for c in CATS:
            for v in range(videos - (s == 1 and c == "violin")):  # one category with fewer videos
                n = int(rng.integers(1, 4))
                for m in methods:
                    values[(s, m, c, f"v{v:03d}")] = list(rng.uniform(0, 40, n))
    return _frames(values)


def _naive_cells(frames, ref, other):
    """``{seed: {category: [(video, other - ref)]}}``, frames paired by looping over both methods' rows."""
    rows = frames.to_dict("records")
    cells: dict = {}
    for a in rows:
        if a["method"] != other:
            continue
        for b in rows:
            if b["method"] == ref and all(a[k] == b[k] for k in ("seed", "category", "video", "frame_id")):
                cells.setdefault(a["seed"], {}).setdefault(a["category"], []).append(
                    (a["video"], a["translation_cm"] - b["translation_cm"])
                )
    return cells


def _mean(xs):
    return sum(xs) / len(xs)


def test_the_paired_difference_is_the_mean_of_frames_then_categories_then_seeds():
    frames = _random_world(np.random.default_rng(3))
    cells = _naive_cells(frames, "ours", "prior")
    naive = _mean([_mean([_mean([d for _, d in cells[s][c]]) for c in sorted(cells[s])]) for s in sorted(cells)])
    d = paired_differences(frames, "ours", "prior")
    assert len(d) == sum(len(cells[s][c]) for s in cells for c in cells[s])
    assert math.isclose(paired_mean(d), naive, rel_tol=1e-12)
    # and it is the difference of the two methods' means over seeds (each the mean of categories' means)
    ev = evidence(frames, n_resamples=2000)
    assert math.isclose(ev["pairs"][0]["diff_cm"], ev["mean"]["prior"] - ev["mean"]["ours"], rel_tol=1e-9)


def test_the_bootstrap_resamples_videos_within_each_seeds_categories_keeping_their_frames():
    frames = _random_world(np.random.default_rng(5))
    d = paired_differences(frames, "ours", "prior")
    n = 2000
    got = bootstrap_means(d, n, seed=7)
    # the naive loop: the same draws (seed, then category, in sorted order), each replicate built frame by frame
    cells = _naive_cells(frames, "ours", "prior")
    rng = np.random.default_rng(7)
    draws = {}
    for s in sorted(cells):
        for c in sorted(cells[s]):
            videos = sorted({v for v, _ in cells[s][c]})
            draws[(s, c)] = (videos, rng.integers(0, len(videos), size=(n, len(videos))))
    expected = []
    for b in range(n):
        seed_means = []
        for s in sorted(cells):
            cat_means = []
            for c in sorted(cells[s]):
                videos, idx = draws[(s, c)]
                picked = []
                for j in idx[b]:
                    picked += [x for v, x in cells[s][c] if v == videos[j]]  # all of the video's frames
                cat_means.append(_mean(picked))
            seed_means.append(_mean(cat_means))
        expected.append(_mean(seed_means))
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)
    assert got.std() > 0


def test_the_bootstrap_of_a_constant_difference_is_that_constant_and_needs_2000_resamples():
    values = {
        (s, m, c, f"v{v}"): [10.0 + v, 11.0 + v] for s in (0, 1) for c in CATS for v in range(3) for m in ["ours"]
    }
    values |= {(s, "prior", c, v): [x + 2.5 for x in xs] for (s, _, c, v), xs in list(values.items())}
    d = paired_differences(_frames(values), "ours", "prior")
    assert np.allclose(bootstrap_means(d, 2000, seed=1), 2.5)
    with pytest.raises(ValueError, match="at least 2000"):
        bootstrap_means(d, 1999)


def test_paired_frames_must_be_the_same_frames():
    values = {(0, "ours", "cello", "v0"): [1.0, 2.0], (0, "prior", "cello", "v0"): [1.0]}
    with pytest.raises(ValueError, match="different frames"):
        paired_differences(_frames(values), "ours", "prior")


def _tie_world(spread: float):
    """Three seeds, prior 0.5 cm worse than ours on average, its per-video differences +-``spread`` about that."""
    values = {}
    for s in (0, 1, 2):
        for c in CATS:
            for v, sign in enumerate((1, -1, 1, -1)):
                values[(s, "ours", c, f"v{v}")] = [20.0, 21.0]
                values[(s, "prior", c, f"v{v}")] = [20.5 + sign * spread, 21.5 + sign * spread]
    return _frames(values)


def test_an_interval_containing_zero_is_a_tie_whatever_the_means_say():
    ev = evidence(_tie_world(spread=6.0), n_resamples=4000)
    pair = ev["pairs"][0]
    assert math.isclose(pair["diff_cm"], 0.5) and pair["seeds_won"] == 3  # the means favour ours on every seed
    assert pair["low"] < 0 < pair["high"] and pair["verdict"] == "tie"
    md = evidence_markdown(ev)
    assert "| prior | +0.50 |" in md and "| 3 of 3 | " in md and "| tie |" in md
    assert (
        "prior: prior − ours = +0.50 cm" in md and "a **tie** (the interval contains zero; the means favour ours)" in md
    )
    assert "ours better" not in md
    assert "Test videos per seed and category: 4." in md and "single test video" not in md

    clear = evidence(_tie_world(spread=0.1), n_resamples=4000)["pairs"][0]
    assert clear["low"] > 0 and clear["verdict"] == "ours better"
    assert verdict(-2.0, -0.1) == "ours worse" and verdict(0.0, 1.0) == "tie" and verdict(0.1, 1.0) == "ours better"


def test_the_ablation_order_is_checked_on_each_seeds_means():
    assert ablation_order({"ours": 1, "prior": 2, "contact": 3, "isolation": 4, "phosa": 0}) == (
        True,
        "ours < prior < contact < isolation",
    )
    assert ablation_order({"ours": 2, "prior": 1, "contact": 3, "isolation": 4}) == (
        False,
        "prior < ours < contact < isolation",
    )
    assert ablation_order({"ours": 1, "prior": 1, "contact": 3, "isolation": 4})[0] is False  # strict
    assert ablation_order({"ours": 1, "prior": 2})[0] is None
    # on an evidence: seed 1's prior only beats ours there
    values = {}
    for s in (0, 1):
        means = {"ours": 10.0, "prior": 12.0 if s == 0 else 9.0, "contact": 15.0, "isolation": 30.0}
        for m, x in means.items():
            for c in CATS:
                values[(s, m, c, "v0")] = [x - 1, x + 1]
    ev = evidence(_frames(values), n_resamples=2000)
    assert ev["order"] == {
        0: (True, "ours < prior < contact < isolation"),
        1: (False, "prior < ours < contact < isolation"),
    }
    md = evidence_markdown(ev)
    assert "| 1 | prior < ours < contact < isolation | no |" in md and "The order holds on 1 of 2 seeds." in md
    assert "**A seed's category has a single test video**" in md  # one video: the interval cannot vary it


def test_the_cli_reads_each_seeds_frames_tables_and_writes_the_table(tmp_path, capsys):
    rng = np.random.default_rng(11)
    methods = ("isolation", "contact", "prior", "ours", "phosa")
    frames = _random_world(rng, seeds=(0, 1, 2, 3), methods=methods)
    for (s, m, c), t in frames.groupby(["seed", "method", "category"]):
        path = tmp_path / f"seed{s}/metrics/{m}/{c}.frames.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        t[["video", "frame_id", "translation_cm"]].assign(rotation_deg=1.0).to_csv(path, index=False)
    (tmp_path / "other").mkdir()
    assert main(["--root", str(tmp_path), "--resamples", "2000"]) == 0
    md = (tmp_path / "evidence.md").read_text()
    assert md.startswith("# Evidence over world seeds 0, 1, 2, 3") and md in capsys.readouterr().out
    table = pd.read_csv(tmp_path / "evidence.csv")
    for m in methods:  # each seed's value: the mean over categories of the category's mean over frames
        for s in range(4):
            sub = frames[(frames.method == m) & (frames.seed == s)]
            naive = _mean([_mean(list(sub[sub.category == c].translation_cm)) for c in CATS])
            row = table[(table.section == "translation") & (table.method == m) & (table.seed == str(s))]
            assert math.isclose(float(row.value_cm.iloc[0]), naive, rel_tol=1e-9)
    pairs = table[(table.section == "paired_difference") & (table.seed == "mean")]
    assert sorted(pairs.method) == ["contact", "isolation", "phosa", "prior"]
    assert set(pairs.verdict) <= {"tie", "ours better", "ours worse"}
    assert len(read_frames(tmp_path, [0], ["ours"])) == len(frames[(frames.seed == 0) & (frames.method == "ours")])

    (tmp_path / "seed3/metrics/phosa/violin.frames.csv").unlink()
    with pytest.raises(FileNotFoundError, match="seed3/metrics/phosa/violin.frames.csv"):
        write_evidence(tmp_path, n_resamples=2000)
    with pytest.raises(ValueError, match=r"seeds \[2\] are missing"):
        write_evidence(tmp_path, seeds=[0, 1, 3], n_resamples=2000)


def _write_choice(root, seed, method, grid, index):
    path = root / f"seed{seed}/tuning/{method}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    chosen = {"index": index, "overrides": grid[index], "weights": grid[index], "mean_cm": 10.0 + index}
    path.write_text(json.dumps({"method": method, "grid": grid, "scores": [], "chosen": chosen}))


def test_each_seeds_tuning_choice_is_tabled_with_its_grid_and_a_choice_on_the_grids_edge_is_marked(tmp_path):
    grid = [{"lambda_prior": p, "lambda_contact": c} for p in (0.3, 1.0, 3.0) for c in (0.3, 1.0, 3.0)]
    _write_choice(tmp_path, 0, "ours", grid, 4)  # (1, 1): the grid's middle
    _write_choice(tmp_path, 1, "ours", grid, 5)  # (1, 3): lambda_contact at the grid's top
    _write_choice(tmp_path, 0, "prior", [{"lambda_prior": v} for v in (0.1, 0.3, 1.0)], 0)
    tuning = read_tuning(tmp_path, [0, 1], ["contact", "prior", "ours"])
    assert sorted(tuning) == ["ours", "prior"] and sorted(tuning["ours"]) == [0, 1] and list(tuning["prior"]) == [0]
    assert tuning["ours"][1]["chosen"]["weights"] == {"lambda_prior": 1.0, "lambda_contact": 3.0}

    rng = np.random.default_rng(2)
    ev = evidence(_random_world(rng, seeds=(0, 1)), n_resamples=2000)
    md = evidence_markdown(ev, tuning)
    rows = {line.split(" | ")[0].strip("| "): line for line in md.splitlines() if line.startswith("| ")}
    ours = rows["ours"].split(" | ")
    assert ours[1] == "9 settings: lambda_prior 0.3/1/3; lambda_contact 0.3/1/3"
    assert ours[2] == "lambda_prior 1, lambda_contact 1"  # the middle: no edge
    assert ours[3].rstrip(" |") == "lambda_prior 1, lambda_contact 3 (edge: lambda_contact)"
    prior = rows["prior"].split(" | ")
    assert prior[2] == "lambda_prior 0.1 (edge: lambda_prior)" and prior[3].rstrip(" |") == "–"
    assert "## Tuning on each seed" not in evidence_markdown(ev)

    (tmp_path / "seed1/tuning/ours.json").write_text('{"grid": []}')
    with pytest.raises(ValueError, match=r"seed1/tuning/ours.json: not a tuning record"):
        read_tuning(tmp_path, [0, 1], ["ours"])
