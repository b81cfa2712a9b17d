"""The unseen-interaction probe's table (docs/evidence.md, "Unseen interactions"): the methods on the test frames
whose archetype no train video shows, apart from the headline.

With ``world.unseen_archetype`` (config/probe_unseen.yaml) each category of at least 3 archetypes has extra test
videos that all show the one archetype held out of every train video; the metrics flag their frames
``unseen_interaction`` and every other table leaves them out. This table reads the run's per-frame errors,
``metrics/<method>/<category>.frames.csv`` (:func:`read_probe_frames`), and gives, per category with probe frames
and as the mean over those categories (the summary's convention: a category's mean over its frames, then the
unweighted mean over categories):

- each method's mean object translation error (cm) over the probe's frames, beside its mean over the category's
  ordinary test frames, and the probe's frame and video counts;
- ours − contact only on the probe's frames: the paired per-frame difference (above zero: ours is worse), with a
  95% interval from a bootstrap over the probe videos within their category (a video's frames kept together:
  :func:`hoi.metrics.evidence.bootstrap_means`), and the verdict against the target, ours at most 2 cm worse than
  contact only in the mean (:func:`target_verdict`): ``met`` where the interval lies at or below +2 cm, ``not met``
  where it lies above, a ``tie`` where it contains +2 cm, whatever the mean says (the evidence table's rule, with
  the target's margin in place of zero).

It is written only where some frame is unseen (:func:`unseen_probe` returns None otherwise).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..evidence import bootstrap_means, paired_differences, paired_mean, verdict
from ..per_frame import UNSEEN, read_per_frame
from .markdown import _md_table
from .records import MEAN

__all__ = ["TARGET_CM", "read_probe_frames", "target_verdict", "unseen_markdown", "unseen_probe"]

#: the probe's target: ours at most this much worse than contact only, in the mean object translation (cm)
TARGET_CM = 2.0
REFERENCE, BASELINE = "ours", "contact"
#: the methods the probe reports first (the question is about these three), then any other method of the run
FIRST = ("ours", "prior", "contact")


def read_probe_frames(paths: Iterable[str | os.PathLike]) -> pd.DataFrame:
    """Every frame (seen and unseen) of the per-frame tables ``.../metrics/<method>/<category>.frames.csv``: a
    DataFrame ``method, category, video, frame_id, translation_cm, unseen_interaction`` (method and category from
    each path)."""
    parts = []
    for p in paths:
        p = Path(p)
        if not p.name.endswith(".frames.csv"):
            raise ValueError(f"{p}: not a metrics/<method>/<category>.frames.csv")
        t = read_per_frame(p, keep="all")
        parts.append(t.assign(method=p.parent.name, category=p.name.removesuffix(".frames.csv")))
    cols = ["method", "category", "video", "frame_id", "translation_cm", UNSEEN]
    if not parts:
        return pd.DataFrame(columns=cols)
    return pd.concat(parts, ignore_index=True)[cols]


def target_verdict(low: float, high: float, target_cm: float = TARGET_CM) -> str:
    """Against the target ours − contact ≤ ``target_cm``, from the interval of ours − contact: ``met`` (the
    interval's upper end at or below it), ``not met`` (its lower end above it), else ``tie``."""
    if high <= target_cm:
        return "met"
    if low > target_cm:
        return "not met"
    return "tie"


def _pair(frames: pd.DataFrame, reference: str, baseline: str, n_resamples: int, seed: int, level: float, target):
    """ours − contact on ``frames`` (unseen, of one or more categories): mean, interval and verdicts."""
    d = paired_differences(frames.assign(seed=0), baseline, reference)  # reference - baseline per frame
    tail = (1 - level) / 2 * 100
    low, high = (float(x) for x in np.percentile(bootstrap_means(d, n_resamples, seed), [tail, 100 - tail]))
    return {
        "cm": paired_mean(d),
        "low": low,
        "high": high,
        "target": target_verdict(low, high, target),
        # the evidence module's wording, on baseline − reference (above zero: ours better)
        "versus": verdict(-high, -low),
    }


def unseen_probe(
    frames: pd.DataFrame,
    archetypes: Mapping[str, Sequence[str]] | None = None,
    reference: str = REFERENCE,
    baseline: str = BASELINE,
    target_cm: float = TARGET_CM,
    n_resamples: int = 10000,
    seed: int = 0,
    level: float = 0.95,
) -> dict | None:
    """The probe's table from :func:`read_probe_frames`'s frames (module docstring); None where no frame is unseen.

    Args:
        archetypes: ``{category: held-out archetype names}`` for the table (the records' ``unseen_archetypes``).

    Returns:
        ``{"methods", "categories", "reference", "baseline", "target_cm", "n_resamples", "bootstrap_seed", "level",
        "archetypes": {category: [names]}, "rows": {category | "mean": {"frames", "videos", "unseen": {method: cm},
        "seen": {method: cm | nan}, "pair": {"cm", "low", "high", "target", "versus"} | None}}}``; ``pair`` is None
        where the run has no frames of ``reference`` or ``baseline``.
    """
    flagged = frames[frames[UNSEEN].astype(bool)]
    if flagged.empty:
        return None
    present = list(dict.fromkeys(frames["method"]))
    methods = [m for m in FIRST if m in present] + [m for m in present if m not in FIRST]
    cats = sorted(flagged["category"].unique())
    counter = reference if reference in present else methods[0]  # every method fits the same frames
    paired = reference in present and baseline in present
    rows: dict = {}
    for c in cats:
        cat = frames[frames["category"] == c]
        un = cat[cat[UNSEEN].astype(bool)]
        ref = un[un["method"] == counter]
        rows[c] = {
            "frames": len(ref),
            "videos": int(ref["video"].nunique()),
            "unseen": un.groupby("method")["translation_cm"].mean().to_dict(),
            "seen": cat[~cat[UNSEEN].astype(bool)].groupby("method")["translation_cm"].mean().to_dict(),
            "pair": _pair(un, reference, baseline, n_resamples, seed, level, target_cm) if paired else None,
        }
    mean = lambda part, m: float(np.mean([rows[c][part].get(m, np.nan) for c in cats]))  # noqa: E731
    rows[MEAN] = {
        "frames": sum(rows[c]["frames"] for c in cats),
        "videos": sum(rows[c]["videos"] for c in cats),
        "unseen": {m: mean("unseen", m) for m in methods},
        "seen": {m: mean("seen", m) for m in methods},
        "pair": _pair(flagged, reference, baseline, n_resamples, seed, level, target_cm) if paired else None,
    }
    return {
        "methods": methods,
        "categories": cats,
        "reference": reference,
        "baseline": baseline,
        "target_cm": target_cm,
        "n_resamples": n_resamples,
        "bootstrap_seed": seed,
        "level": level,
        "archetypes": {c: list((archetypes or {}).get(c, [])) for c in cats},
        "rows": rows,
    }


def _cm(x: float) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.2f}"


def _signed(x: float) -> str:
    return f"{x:+.2f}"


def unseen_markdown(probe: dict) -> str:
    """The probe's section of ``metrics/summary.md`` (a heading, the table, and what it answers)."""
    ref, base, target = probe["reference"], probe["baseline"], probe["target_cm"]
    methods, level = probe["methods"], probe["level"]
    out = [
        "## Unseen interactions (probe)",
        "",
        "Test videos whose interaction no train video shows (`world.unseen_archetype`: in each category with at "
        "least 3 archetypes one is held out of every train video and only these extra test videos show it; "
        "docs/evidence.md), scored apart: every other table is over the ordinary test frames only. Object "
        "translation error (cm) of each method on the probe's frames, then (after the slash) on the category's "
        "ordinary test frames. "
        f"{ref} − {base}: the paired per-frame difference on the probe's frames (above zero: {ref} is worse), its "
        f"{level:.0%} interval from {probe['n_resamples']} bootstrap resamples of the probe videos within their "
        f"category (a video's frames kept together; bootstrap seed {probe['bootstrap_seed']}). Target: {ref} at most "
        f"{target:g} cm worse than {base} in the mean; **met** where the interval lies at or below +{target:g} cm, "
        f"**not met** where it lies above, a **tie** where it contains +{target:g} cm, whatever the mean says.",
        "",
    ]
    rows = []
    for c in [*probe["categories"], MEAN]:
        r = probe["rows"][c]
        pair = r["pair"]
        rows.append(
            [
                c,
                ", ".join(probe["archetypes"].get(c, [])) or ("–" if c != MEAN else ""),
                f"{r['frames']} ({r['videos']})",
                *(f"{_cm(r['unseen'].get(m))} / {_cm(r['seen'].get(m))}" for m in methods),
                *(
                    [_signed(pair["cm"]), f"[{_signed(pair['low'])}, {_signed(pair['high'])}]", pair["target"]]
                    if pair
                    else ["–", "–", "–"]
                ),
            ]
        )
    out += _md_table(
        [
            "category",
            "held out",
            "frames (videos)",
            *(f"{m} (unseen / seen)" for m in methods),
            f"{ref} − {base} (cm)",
            f"{level:.0%} interval",
            f"target (≤ +{target:g} cm)",
        ],
        rows,
    )
    mean = probe["rows"][MEAN]
    out += [
        "",
        "- Degradation, unseen − seen in the mean over categories (cm): "
        + ", ".join(
            f"{m} {_signed(mean['unseen'][m] - mean['seen'][m])}" for m in methods if np.isfinite(mean["seen"][m])
        )
        + ".",
    ]
    pair = mean["pair"]
    if pair is None:
        out += [f"- No frames of {ref} or {base} in this run: the target is not checked."]
    else:
        lean = (
            f"the mean, {_signed(pair['cm'])} cm, is "
            + ("within" if pair["cm"] <= target else "beyond")
            + f" +{target:g} cm"
        )
        word = {
            "met": f"target **met** (the interval lies at or below +{target:g} cm)",
            "not met": f"target **not met** (the interval lies above +{target:g} cm)",
            "tie": f"a **tie** with the target (the interval contains +{target:g} cm; {lean})",
        }[pair["target"]]
        out += [
            f"- {ref} − {base} on the probe's frames, mean over categories: {_signed(pair['cm'])} cm, {level:.0%} "
            f"interval [{_signed(pair['low'])}, {_signed(pair['high'])}]: {word}. Against {base}: "
            + ("a tie (the interval contains zero)" if pair["versus"] == "tie" else f"{pair['versus']}")
            + "."
        ]
    return "\n".join(out) + "\n"
