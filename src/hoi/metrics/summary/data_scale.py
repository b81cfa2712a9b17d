"""The data-scale ablation (``metrics/ablation_data_scale.{md,png}``): object translation against the number of
train videos the prior was learned from (records whose ``settings`` carry ``train_videos``)."""

from __future__ import annotations

import os
from collections.abc import Sequence

from hoi.io.atomic import atomic_path

from .markdown import _fmt, _md_table
from .records import _checked


def data_scale_markdown(records: Sequence[dict]) -> str:
    """The data-scale ablation (``metrics/ablation_data_scale.md``): object translation (cm) against the number of
    train videos the prior was learned from, per method and category, and the mean over categories.

    Args:
        records: metric records whose ``settings`` carry ``train_videos`` (validated here).
    """
    records = _checked(records, by_train_videos=True)
    ns = sorted({int(r["settings"]["train_videos"]) for r in records})
    methods = sorted({r["method"] for r in records})
    cats = sorted({r["category"] for r in records})
    by = {
        (r["method"], r["category"], int(r["settings"]["train_videos"])): r["metrics"]["translation_cm"]
        for r in records
    }
    out = [
        "# Data scale",
        "",
        "Object translation relative to the body (cm) on the same test videos, with the prior (and the mean "
        "occlusion maps) learned from the first N train videos of a seeded order (nested subsets). "
        "Columns: N; the last row of each method is the mean over categories.",
    ]
    rows = []
    for m in methods:
        for c in cats:
            rows.append([m, c, *(_fmt(by[(m, c, n)]) if (m, c, n) in by else "–" for n in ns)])
        means = [[by[(m, c, n)] for c in cats if (m, c, n) in by] for n in ns]
        rows.append([m, "mean", *(_fmt(sum(v) / len(v)) if v else "–" for v in means)])
    return "\n".join(out + ["", *_md_table(["Method", "category", *map(str, ns)], rows)]) + "\n"


def data_scale_figure(records: Sequence[dict], path: str | os.PathLike) -> None:
    """Object translation (cm) against train videos (log scale), one line per method (mean over categories) and
    thin lines per category."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = _checked(records, by_train_videos=True)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    methods = sorted({r["method"] for r in records})
    for k, m in enumerate(methods):
        colour = f"C{k}"
        rs = [r for r in records if r["method"] == m]
        ns = sorted({int(r["settings"]["train_videos"]) for r in rs})
        for c in sorted({r["category"] for r in rs}):
            pts = sorted(
                (int(r["settings"]["train_videos"]), r["metrics"]["translation_cm"]) for r in rs if r["category"] == c
            )
            ax.plot(*zip(*pts), color=colour, lw=0.7, alpha=0.5)
        mean = [
            sum(r["metrics"]["translation_cm"] for r in rs if int(r["settings"]["train_videos"]) == n)
            / sum(1 for r in rs if int(r["settings"]["train_videos"]) == n)
            for n in ns
        ]
        ax.plot(ns, mean, color=colour, lw=2.2, marker="o", label=f"{m} (mean)")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("train videos per category")
    ax.set_ylabel("object translation error (cm)")
    ax.set_title("more 2D data, a better prior?", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
