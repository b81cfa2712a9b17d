"""The evidence over world seeds (``make seeds``, docs/evidence.md): the five-method comparison's object translation
on each seed, with paired intervals, as one table.

Each seed is a results root ``<root>/seed<S>`` of its own (its world, KNN, flows, tuning and fits); this module
reads every seed's per-frame errors, ``metrics/<method>/<category>.frames.csv`` (``video, frame_id,
translation_cm``, :mod:`hoi.metrics.stage`; the ordinary test frames only, not the unseen-interaction probe's), and
writes ``<root>/evidence.md`` and ``.csv``:

- per method: the mean over seeds and each seed's value; a seed's value is the mean over categories of each
  category's mean over its test frames (the summary's convention);
- per category: the mean over seeds;
- ours against each other method: the paired per-frame difference ``other - ours`` (> 0: ours is better), averaged
  as the seed values are (frames within a category, then categories, then seeds: the difference of the two
  methods' means over seeds); its 95% interval from a bootstrap over test videos within seeds (each seed's videos
  of a category resampled with replacement, a video's frames kept together, as they are not independent;
  :func:`bootstrap_means`); how many seeds ours wins (its seed value lower);
- the paper's ablation order (ours < prior only < contact only < isolation) on each seed's means;
- each tuned method's chosen weights on each seed (``<root>/seed<S>/tuning/<method>.json``, :mod:`hoi.fit.tuning`),
  with the grid they came from, a choice on the grid's edge marked (the best may lie beyond it).

Where a pair's interval contains zero, the table and the text call the pair a tie, whatever the means say.

    python -m hoi.metrics.evidence --root results-seeds
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hoi.io.atomic import atomic_path

from .per_frame import read_per_frame
from .summary.markdown import _md_table

__all__ = [
    "FIXED_SEEDS",
    "METHODS",
    "PAPER_ORDER",
    "ablation_order",
    "bootstrap_means",
    "evidence",
    "evidence_markdown",
    "paired_differences",
    "paired_mean",
    "read_frames",
    "read_tuning",
    "seed_values",
    "tuning_markdown",
    "verdict",
    "write_evidence",
]

#: the world seeds fixed in advance: more may be added, none dropped (the CLI refuses a table without them)
FIXED_SEEDS = (0, 1, 2)
#: the five-method comparison (config/seeds.yaml's fit.run) and the method the others are paired with
METHODS = ("isolation", "contact", "prior", "ours", "phosa")
REFERENCE = "ours"
#: the paper's loss ablation, best first: both terms < prior only < contact only < isolation
PAPER_ORDER = ("ours", "prior", "contact", "isolation")
MIN_RESAMPLES = 2000
_KEYS = ["seed", "category", "video", "frame_id"]


def read_frames(root, seeds: Sequence[int], methods: Sequence[str], categories: Sequence[str] | None = None):
    """Every seed's per-frame object translation errors: a DataFrame ``seed, method, category, video, frame_id,
    translation_cm``, of the ordinary test frames (a frame flagged ``unseen_interaction``, the unseen-interaction
    probe's, is left out: :func:`hoi.metrics.per_frame.read_per_frame`). ``categories`` None: every category any
    seed has a table of; each (seed, method, category) must have its table (FileNotFoundError naming the missing
    ones)."""
    root = Path(root)
    if categories is None:
        found = {
            p.name.removesuffix(".frames.csv") for s in seeds for p in root.glob(f"seed{s}/metrics/*/*.frames.csv")
        }
        categories = sorted(found)
    if not categories:
        raise FileNotFoundError(f"{root}: no seed{{S}}/metrics/<method>/<category>.frames.csv of seeds {list(seeds)}")
    paths = {
        (s, m, c): root / f"seed{s}/metrics/{m}/{c}.frames.csv" for s in seeds for m in methods for c in categories
    }
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise FileNotFoundError(
            f"{len(missing)} per-frame tables missing (run make seeds SEEDS=...): " + ", ".join(missing[:5])
        )
    parts = []
    for (s, m, c), p in paths.items():
        t = read_per_frame(p)  # the headline's frames: the unseen-interaction probe's are left out
        if t.empty:
            raise ValueError(f"{p}: no frames" + (" but the unseen-interaction probe's" if _any_row(p) else ""))
        parts.append(t.assign(seed=s, method=m, category=c))
    return pd.concat(parts, ignore_index=True)[["seed", "method", "category", "video", "frame_id", "translation_cm"]]


def _any_row(path) -> bool:
    return not read_per_frame(path, keep="all").empty


def read_tuning(root, seeds: Sequence[int], methods: Sequence[str]) -> dict:
    """Each seed's tuning choices: ``{method: {seed: choice}}`` from ``<root>/seed<S>/tuning/<method>.json``
    (:func:`hoi.fit.tuning.choose_setting`'s record: ``grid``, ``chosen: {index, weights, mean_cm}``), for the methods
    some seed tuned; a method tuned on some seeds and not others has only those. ValueError naming the file where
    one is not such a record."""
    out: dict = {}
    for m in methods:
        for s in seeds:
            p = Path(root) / f"seed{s}/tuning/{m}.json"
            if not p.is_file():
                continue
            try:
                rec = json.loads(p.read_text())
                chosen, grid = rec["chosen"], rec["grid"]
                chosen = {
                    "index": int(chosen["index"]),
                    "weights": dict(chosen["weights"]),
                    "mean_cm": float(chosen["mean_cm"]),
                }
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
                raise ValueError(f"{p}: not a tuning record (grid, chosen: index, weights, mean_cm): {e}") from e
            out.setdefault(m, {})[s] = {"grid": [dict(g) for g in grid], "chosen": chosen}
    return out


def _grid_values(grid: Sequence[Mapping[str, float]], key: str) -> list[float]:
    """The values ``grid``'s settings give ``key``, sorted, each once."""
    return sorted({float(g[key]) for g in grid if key in g})


def _on_edge(grid: Sequence[Mapping[str, float]], weights: Mapping[str, float]) -> list[str]:
    """The weights of ``weights`` that sit at the smallest or largest value ``grid`` gives them (of weights the
    grid varies)."""
    edge = []
    for k, v in weights.items():
        values = _grid_values(grid, k)
        if len(values) > 1 and float(v) in (values[0], values[-1]):
            edge.append(k)
    return edge


def tuning_markdown(tuning: Mapping, seeds: Sequence[int]) -> list[str]:
    """The evidence's tuning section: per tuned method its grid (each weight's values) and each seed's choice, a
    choice on the grid's edge marked; ``[]`` when no method was tuned."""
    if not tuning:
        return []
    rows = []
    for m, by_seed in tuning.items():
        grids = {json.dumps(c["grid"], sort_keys=True) for c in by_seed.values()}
        grid = next(iter(by_seed.values()))["grid"]
        keys = list(dict.fromkeys(k for g in grid for k in g))
        span = "; ".join(f"{k} " + "/".join(f"{v:g}" for v in _grid_values(grid, k)) for k in keys)
        span = f"{len(grid)} settings: {span}" + ("" if len(grids) == 1 else " (the seeds' grids differ)")
        cells = []
        for s in seeds:
            c = by_seed.get(s)
            if c is None:
                cells.append("–")
                continue
            w = ", ".join(f"{k} {v:g}" for k, v in c["chosen"]["weights"].items())
            edge = _on_edge(c["grid"], {k: c["chosen"]["weights"][k] for k in keys if k in c["chosen"]["weights"]})
            cells.append(w + (" (edge: " + ", ".join(edge) + ")" if edge else ""))
        rows.append([m, span, *cells])
    return [
        "## Tuning on each seed",
        "",
        "Each tuned method's weights as chosen on the seed's held-out train videos (no test video is read), and the "
        "grid they came from (one budget per method). *edge*: the choice sits at the smallest or largest value the "
        "grid gives that weight, so a better value may lie beyond the grid.",
        "",
        *_md_table(["method", "grid", *(f"seed {s}" for s in seeds)], rows),
        "",
    ]


def seed_values(frames: pd.DataFrame) -> pd.DataFrame:
    """``(method, seed, category) -> mean translation (cm)`` over the frames, as a DataFrame with those columns and
    ``translation_cm``; a seed's value per method is the mean of its categories' rows."""
    return frames.groupby(["method", "seed", "category"], as_index=False)["translation_cm"].mean()


def paired_differences(frames: pd.DataFrame, reference: str, other: str) -> pd.DataFrame:
    """``other - reference`` per frame, frames paired by (seed, category, video, frame_id): columns ``seed,
    category, video, frame_id, diff``. ValueError when the two methods scored different frames of a seed's
    category (a paired difference needs the same frames)."""
    a = frames[frames["method"] == reference].set_index(_KEYS)["translation_cm"]
    b = frames[frames["method"] == other].set_index(_KEYS)["translation_cm"]
    if a.empty or b.empty:
        raise ValueError(f"paired difference: no frames of {reference if a.empty else other!r}")
    if a.index.duplicated().any() or b.index.duplicated().any():
        raise ValueError(f"paired difference {other} - {reference}: a frame appears twice")
    if set(a.index) != set(b.index):
        only = sorted(set(a.index) ^ set(b.index))[:3]
        raise ValueError(f"paired difference {other} - {reference}: the methods scored different frames, e.g. {only}")
    diff = (b - a.reindex(b.index)).rename("diff")
    return diff.reset_index().sort_values(_KEYS, ignore_index=True)


def paired_mean(diffs: pd.DataFrame) -> float:
    """The mean of the paired differences as the seed values average: frames within a category, then categories
    within a seed, then seeds."""
    per_cat = diffs.groupby(["seed", "category"])["diff"].mean()
    return float(per_cat.groupby(level="seed").mean().mean())


def _video_sums(diffs: pd.DataFrame):
    """``[(seed, [(category, per-video sums, per-video frame counts)])]`` in sorted order."""
    out = []
    for s, by_seed in diffs.groupby("seed", sort=True):
        cats = []
        for c, by_cat in by_seed.groupby("category", sort=True):
            per_video = by_cat.groupby("video", sort=True)["diff"]
            cats.append((c, per_video.sum().to_numpy(np.float64), per_video.size().to_numpy(np.float64)))
        out.append((s, cats))
    return out


def bootstrap_means(diffs: pd.DataFrame, n_resamples: int = 10000, seed: int = 0) -> np.ndarray:
    """``(n_resamples,)`` bootstrap replicates of :func:`paired_mean`: in each, every seed's test videos of each
    category are drawn with replacement (as many as it has; a video's frames come together), the draws made in
    order of seed then category from ``numpy.random.default_rng(seed)``, each ``integers(0, n, (n_resamples, n))``.
    """
    if n_resamples < MIN_RESAMPLES:
        raise ValueError(f"bootstrap: {n_resamples} resamples; at least {MIN_RESAMPLES}")
    rng = np.random.default_rng(seed)
    per_seed = []
    for _, cats in _video_sums(diffs):
        per_cat = []
        for _, sums, counts in cats:
            idx = rng.integers(0, len(sums), size=(n_resamples, len(sums)))
            per_cat.append(sums[idx].sum(axis=1) / counts[idx].sum(axis=1))
        per_seed.append(np.mean(per_cat, axis=0))
    return np.mean(per_seed, axis=0)


def verdict(low: float, high: float) -> str:
    """``ours better`` (the interval of other - ours above zero), ``ours worse`` (below), else ``tie``."""
    if low > 0:
        return "ours better"
    if high < 0:
        return "ours worse"
    return "tie"


def ablation_order(means: Mapping[str, float], order: Sequence[str] = PAPER_ORDER) -> tuple[bool | None, str]:
    """Whether ``means`` (``{method: cm}``) order as ``order`` does, strictly, and the order they have (``a < b <
    ...``); ``None`` where a method of ``order`` is missing."""
    missing = [m for m in order if m not in means]
    if missing:
        return None, "not checked: no " + ", ".join(missing)
    got = sorted(order, key=lambda m: (means[m], order.index(m)))
    return all(means[a] < means[b] for a, b in zip(order, order[1:])), " < ".join(got)


def evidence(
    frames: pd.DataFrame, reference: str = REFERENCE, n_resamples: int = 10000, seed: int = 0, level: float = 0.95
) -> dict:
    """The evidence's tables from :func:`read_frames`'s frames (see the module docstring).

    Returns:
        ``{"seeds", "categories", "methods", "reference", "n_resamples", "bootstrap_seed", "level", "videos": (the
        fewest, the most test videos of a seed's category),
        "values": {method: {seed: cm}}, "mean": {method: cm}, "per_category": {method: {category: cm}},
        "pairs": [{"other", "diff_cm", "low", "high", "seeds_won", "per_seed": {seed: diff}, "ratio", "verdict"}],
        "order": {seed: (holds, order)}}``.
    """
    cells = seed_values(frames)
    seeds = sorted(int(s) for s in cells["seed"].unique())
    methods = list(dict.fromkeys(frames["method"]))
    if reference not in methods:
        raise ValueError(f"evidence: no frames of the reference method {reference!r}")
    per_seed = cells.groupby(["method", "seed"])["translation_cm"].mean()
    values = {m: {s: float(per_seed[(m, s)]) for s in seeds} for m in methods}
    mean = {m: float(np.mean(list(values[m].values()))) for m in methods}
    per_cat = cells.groupby(["method", "category"])["translation_cm"].mean()
    cats = sorted(cells["category"].unique())
    per_category = {m: {c: float(per_cat[(m, c)]) for c in cats} for m in methods}
    pairs = []
    tail = (1 - level) / 2 * 100
    for other in [m for m in methods if m != reference]:
        d = paired_differences(frames, reference, other)
        reps = bootstrap_means(d, n_resamples, seed)
        low, high = (float(x) for x in np.percentile(reps, [tail, 100 - tail]))
        by_seed = {
            int(s): float(v) for s, v in d.groupby(["seed", "category"])["diff"].mean().groupby("seed").mean().items()
        }
        pairs.append(
            {
                "other": other,
                "diff_cm": paired_mean(d),
                "low": low,
                "high": high,
                "per_seed": by_seed,
                "seeds_won": sum(v > 0 for v in by_seed.values()),
                "ratio": mean[reference] / mean[other] if mean[other] else float("nan"),
                "verdict": verdict(low, high),
            }
        )
    order = {s: ablation_order({m: values[m][s] for m in methods}) for s in seeds}
    ref_frames = frames[frames["method"] == reference]
    videos = ref_frames.groupby(["seed", "category"])["video"].nunique()
    return {
        "videos": (int(videos.min()), int(videos.max())),
        "seeds": seeds,
        "categories": cats,
        "methods": methods,
        "reference": reference,
        "n_resamples": n_resamples,
        "bootstrap_seed": seed,
        "level": level,
        "values": values,
        "mean": mean,
        "per_category": per_category,
        "pairs": pairs,
        "order": order,
    }


def _signed(x: float) -> str:
    return f"{x:+.2f}"


def _pair_sentence(ev: dict, p: dict) -> str:
    ref, n = ev["reference"], len(ev["seeds"])
    ci = f"{ev['level']:.0%} interval [{_signed(p['low'])}, {_signed(p['high'])}] cm"
    head = f"{ref} against {p['other']}: {p['other']} − {ref} = {_signed(p['diff_cm'])} cm, {ci}"
    won = f"{ref} wins {p['seeds_won']} of {n} seeds"
    if p["verdict"] == "tie":
        lean = "favour " + (ref if p["diff_cm"] > 0 else p["other"]) if p["diff_cm"] != 0 else "are equal"
        return f"- {head}: a **tie** (the interval contains zero; the means {lean}); {won}."
    return f"- {head}: **{p['verdict']}** (the interval excludes zero); {won}."


def evidence_markdown(ev: dict, tuning: Mapping | None = None) -> str:
    """``evidence.md``: the headline pairs first, then the methods' values, the ablation order, the categories and
    (``tuning``: :func:`read_tuning`'s) each seed's tuning choices."""
    ref, seeds = ev["reference"], ev["seeds"]
    seed_list = ", ".join(map(str, seeds))
    out = [
        f"# Evidence over world seeds {seed_list}",
        "",
        "Object translation error (cm, `|t_pred - t_true|` relative to the body) on each seed's test frames; each "
        "seed has its own world, KNN, flows, tuning (one budget per method, on its held-out train videos) and fits "
        "(`make seeds`, docs/evidence.md). A seed's value is the mean over categories of each category's mean over "
        f"its test frames. Categories: {', '.join(ev['categories'])}.",
        "",
        f"## {ref} against each other method",
        "",
        f"Paired per-frame difference other − {ref} (cm; above zero: {ref} is better), averaged as the seed values "
        f"are; its {ev['level']:.0%} interval from {ev['n_resamples']} bootstrap resamples of each seed's test videos "
        f"within their category (a video's frames kept together; bootstrap seed {ev['bootstrap_seed']}). Where the "
        "interval contains zero the pair is a tie, whatever the means say. Test videos per seed and category: "
        + (f"{ev['videos'][0]}" if ev["videos"][0] == ev["videos"][1] else f"{ev['videos'][0]} to {ev['videos'][1]}")
        + ".",
        "",
        *(
            [
                "**A seed's category has a single test video**: the resamples cannot vary it, so the interval "
                "leaves out its video-to-video spread and is too narrow.",
                "",
            ]
            if ev["videos"][0] < 2
            else []
        ),
        *_md_table(
            [
                "other",
                f"other − {ref} (cm)",
                f"{ev['level']:.0%} interval",
                f"seeds {ref} wins",
                f"{ref} ÷ other",
                "verdict",
            ],
            [
                [
                    p["other"],
                    _signed(p["diff_cm"]),
                    f"[{_signed(p['low'])}, {_signed(p['high'])}]",
                    f"{p['seeds_won']} of {len(seeds)}",
                    f"{p['ratio']:.2f}",
                    p["verdict"],
                ]
                for p in ev["pairs"]
            ],
        ),
        "",
        *(_pair_sentence(ev, p) for p in ev["pairs"]),
        "",
        "## Object translation per method (cm)",
        "",
        *_md_table(
            ["method", "mean over seeds", *(f"seed {s}" for s in seeds)],
            [[m, f"{ev['mean'][m]:.2f}", *(f"{ev['values'][m][s]:.2f}" for s in seeds)] for m in ev["methods"]],
        ),
        "",
        "## The paper's ablation order (" + " < ".join(PAPER_ORDER) + "), on each seed's means",
        "",
        *_md_table(
            ["seed", "order by mean", "as the paper's"],
            [[s, ev["order"][s][1], {True: "yes", False: "no", None: "–"}[ev["order"][s][0]]] for s in seeds],
        ),
        "",
    ]
    checked = [s for s in seeds if ev["order"][s][0] is not None]
    if checked:
        holds = sum(bool(ev["order"][s][0]) for s in checked)
        out += [f"The order holds on {holds} of {len(checked)} seeds.", ""]
    out += [
        "## Per category (cm, mean over seeds)",
        "",
        *_md_table(
            ["method", *ev["categories"], "mean"],
            [
                [m, *(f"{ev['per_category'][m][c]:.2f}" for c in ev["categories"]), f"{ev['mean'][m]:.2f}"]
                for m in ev["methods"]
            ],
        ),
    ]
    if tuning:
        out += ["", *tuning_markdown(tuning, ev["seeds"])]
    return "\n".join(out).rstrip("\n") + "\n"


def evidence_table(ev: dict) -> pd.DataFrame:
    """The evidence as one long CSV table: ``section`` (translation, paired_difference, ablation_order) with
    ``method, seed, category, value_cm, low_cm, high_cm, seeds_won, verdict`` (``mean``: over seeds or categories)."""
    rows = []
    for m in ev["methods"]:
        for s in ev["seeds"]:
            rows.append(
                {"section": "translation", "method": m, "seed": s, "category": "mean", "value_cm": ev["values"][m][s]}
            )
        rows.append(
            {"section": "translation", "method": m, "seed": "mean", "category": "mean", "value_cm": ev["mean"][m]}
        )
        for c in ev["categories"]:
            rows.append(
                {
                    "section": "translation",
                    "method": m,
                    "seed": "mean",
                    "category": c,
                    "value_cm": ev["per_category"][m][c],
                }
            )
    for p in ev["pairs"]:
        for s, v in p["per_seed"].items():
            rows.append(
                {"section": "paired_difference", "method": p["other"], "seed": s, "category": "mean", "value_cm": v}
            )
        rows.append(
            {
                "section": "paired_difference",
                "method": p["other"],
                "seed": "mean",
                "category": "mean",
                "value_cm": p["diff_cm"],
                "low_cm": p["low"],
                "high_cm": p["high"],
                "seeds_won": p["seeds_won"],
                "verdict": p["verdict"],
            }
        )
    for s, (holds, order) in ev["order"].items():
        rows.append(
            {
                "section": "ablation_order",
                "seed": s,
                "verdict": {True: "holds", False: "fails", None: "not checked"}[holds],
                "method": order,
            }
        )
    cols = ["section", "method", "seed", "category", "value_cm", "low_cm", "high_cm", "seeds_won", "verdict"]
    return pd.DataFrame(rows, columns=cols)


def seed_folders(root) -> list[int]:
    """The seeds with a results root ``<root>/seed<S>``, sorted."""
    return sorted(
        int(m.group(1)) for p in Path(root).iterdir() if (m := re.fullmatch(r"seed(\d+)", p.name)) and p.is_dir()
    )


def write_evidence(
    root,
    seeds: Sequence[int] | None = None,
    methods: Sequence[str] = METHODS,
    reference: str = REFERENCE,
    n_resamples: int = 10000,
    bootstrap_seed: int = 0,
    out_md=None,
    out_csv=None,
    required: Sequence[int] = FIXED_SEEDS,
) -> dict:
    """Read the seeds' per-frame tables under ``root`` (``seeds`` None: every ``seed<S>`` folder), check that the
    ``required`` seeds are among them, and write ``<root>/evidence.md`` and ``.csv`` (or ``out_md``, ``out_csv``)."""
    seeds = sorted(seed_folders(root) if seeds is None else seeds)
    if missing := [s for s in required if s not in seeds]:
        raise ValueError(f"{root}: seeds {missing} are missing; the seeds {list(required)} are fixed in advance")
    ev = evidence(read_frames(root, seeds, methods), reference, n_resamples, bootstrap_seed)
    ev["tuning"] = read_tuning(root, seeds, methods)
    out_md = Path(out_md or Path(root) / "evidence.md")
    out_csv = Path(out_csv or out_md.with_suffix(".csv"))
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(evidence_markdown(ev, ev["tuning"]))
    with atomic_path(out_csv) as tmp:
        evidence_table(ev).to_csv(tmp, index=False)
    return ev


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hoi.metrics.evidence", description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default="results-seeds", help="the folder of the seeds' results roots seed<S>/")
    ap.add_argument("--seeds", type=int, nargs="+", help="default: every seed<S> folder (0, 1 and 2 must be there)")
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--reference", default=REFERENCE)
    ap.add_argument("--resamples", type=int, default=10000)
    ap.add_argument("--bootstrap-seed", type=int, default=0)
    ap.add_argument("--out", help="default: <root>/evidence.md (and .csv beside it)")
    args = ap.parse_args(argv)
    ev = write_evidence(
        args.root, args.seeds, args.methods, args.reference, args.resamples, args.bootstrap_seed, out_md=args.out
    )
    md = Path(args.out or Path(args.root) / "evidence.md")
    print(md.read_text())
    print(f"Written: {md} and {md.with_suffix('.csv')} ({len(ev['seeds'])} seeds)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
