"""A tuned method's choice among the settings of its grid, made on held-out train videos only (``fit.tuning``).

Each setting of a method's grid (:mod:`hoi.settings.tuning`) is fitted on every category's held-out train videos
by :func:`hoi.fit.validation.validation_fit` (rule ``tuning_fit``), exactly as the validation fits are. The choice
(:func:`choose_setting`) is the setting with the lowest mean over categories of the held-out frames' object
translation error (cm; each category's score the mean over its frames, as ``metrics/validation_fits.md`` has
it); a tie goes to the lower index, and a setting whose score is not finite (a fit that diverged) ranks last.
``tuning/{method}.json`` records the grid, every setting's scores and the choice; ``tuning/{method}.md`` is its
table, and :func:`tuning_section` the ``Tuning`` section of ``metrics/summary.md``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence

from hoi.io import atomic_path
from hoi.settings.tuning import TUNABLE

__all__ = ["RULE", "choose_setting", "tuning_markdown", "tuning_section", "write_choice"]

#: how a setting is chosen, as the choice file and the tables state it
RULE = (
    "the lowest mean over categories of the held-out train videos' object translation (cm); "
    "ties: the lower index; no test video is read"
)


def _index_of(record: Mapping, grid: Sequence[Mapping], where: str) -> int:
    """The setting of ``grid`` whose weights ``record["settings"]`` holds (the settings of a grid are distinct)."""
    found = [i for i, s in enumerate(grid) if all(record["settings"].get(k) == v for k, v in s.items())]
    if len(found) != 1:
        raise ValueError(f"{where}: its settings match {len(found)} settings of the grid, not one")
    return found[0]


def choose_setting(method: str, grid: Sequence[Mapping[str, float]], records: Sequence[Mapping]) -> dict:
    """The choice among ``grid``'s settings from the tuning fits' records (:func:`hoi.fit.validation.validation_fit`'s,
    one per setting and category, in any order: each is matched to its setting by its weights).

    Returns:
        ``{"method", "rule", "categories", "videos": {category: held-out videos}, "frames": {category: n},
        "grid", "scores": [{"index", "overrides", "weights", "per_category": {category: cm}, "mean_cm"}],
        "chosen": {"index", "overrides", "weights", "mean_cm"}}``; ``weights``: the values the fits had of every
        weight the grid sets (the method's own where a setting leaves one out).
    Raises:
        ValueError: a record of another method, one matching no setting (or two), a setting without a record for
        every category (or with two), or settings of one category scored on different frames.
    """
    if not grid:
        raise ValueError(f"{method}: an empty grid")
    cells: dict[tuple[int, str], Mapping] = {}
    for n, r in enumerate(records):
        where = f"{method}: tuning record {n} ({r.get('category')})"
        if r.get("method") != method:
            raise ValueError(f"{where}: a record of method {r.get('method')!r}")
        key = (_index_of(r, grid, where), r["category"])
        if key in cells:
            raise ValueError(f"{where}: a second record of setting {key[0]} on {key[1]}")
        cells[key] = r
    cats = sorted({c for _, c in cells})
    missing = [f"s{i}/{c}" for i in range(len(grid)) for c in cats if (i, c) not in cells]
    if missing or not cats:
        raise ValueError(f"{method}: no tuning record of {missing or 'any setting'}")
    for c in cats:
        keys = {json.dumps(cells[(i, c)]["keys"]) for i in range(len(grid))}
        if len(keys) > 1:
            raise ValueError(f"{method}/{c}: the settings were scored on different held-out frames")
    order = [k for ks in TUNABLE.values() for k in ks]
    keys = sorted({k for s in grid for k in s}, key=lambda k: (order.index(k) if k in order else len(order), k))
    scores = []
    for i, setting in enumerate(grid):
        per = {c: float(cells[(i, c)]["translation_cm_mean"]) for c in cats}
        weights = {k: cells[(i, cats[0])]["settings"][k] for k in keys}
        mean = sum(per.values()) / len(per)
        scores.append(
            {"index": i, "overrides": dict(setting), "weights": weights, "per_category": per, "mean_cm": mean}
        )
    rank = lambda s: (s["mean_cm"] if math.isfinite(s["mean_cm"]) else math.inf, s["index"])  # noqa: E731
    best = min(scores, key=rank)
    return {
        "method": method,
        "rule": RULE,
        "categories": cats,
        "videos": {c: list(cells[(0, c)]["videos"]) for c in cats},
        "frames": {c: int(cells[(0, c)]["frames"]) for c in cats},
        "grid": [dict(s) for s in grid],
        "scores": scores,
        "chosen": {k: best[k] for k in ("index", "overrides", "weights", "mean_cm")},
    }


def _weights(overrides: Mapping[str, float]) -> str:
    return ", ".join(f"{k} {v:g}" for k, v in overrides.items())


def tuning_markdown(choice: Mapping) -> str:
    """A method's tuning table: every setting's weights, its score per category and their mean; the chosen row
    marked."""
    cats, keys = choice["categories"], list(choice["chosen"]["weights"])
    lines = [
        f"### Tuning: {choice['method']}",
        "",
        f"{len(choice['grid'])} settings on the held-out train videos ("
        + ", ".join(f"{c} {choice['frames'][c]} frames" for c in cats)
        + f"); object translation (cm), each setting's weights as fitted. Rule: {RULE}.",
        "",
        "| setting | " + " | ".join(keys) + " | " + " | ".join(cats) + " | mean |",
        "|---|" + "---|" * (len(keys) + len(cats) + 1),
    ]
    for s in choice["scores"]:
        mark = " (chosen)" if s["index"] == choice["chosen"]["index"] else ""
        weights = [f"{s['weights'][k]:g}" for k in keys]
        per = [f"{s['per_category'][c]:.2f}" for c in cats]
        lines.append(f"| {s['index']}{mark} | " + " | ".join(weights + per) + f" | {s['mean_cm']:.2f} |")
    chosen = choice["chosen"]
    lines += ["", f"Chosen: setting {chosen['index']} ({_weights(chosen['weights'])}), {chosen['mean_cm']:.2f} cm."]
    return "\n".join(lines) + "\n"


def tuning_section(choices: Sequence[Mapping], methods: Sequence[str]) -> str:
    """The ``Tuning`` section of ``metrics/summary.md``: each tuned method's chosen weights, then its grid's table;
    the table's other methods (``methods``) named as fitted with their configured weights."""
    tuned = {c["method"]: c for c in choices}
    lines = [
        "## Tuning",
        "",
        "Each tuned method had the same budget: one grid of settings of its own interaction weights, each fitted on "
        "the train videos the default flow held out (the validation fits); the regularisation weights are shared. "
        f"Chosen: {RULE}. The test fits use the chosen weights.",
        "",
        "| method | settings | chosen | weights | held-out mean (cm) |",
        "|---|---|---|---|---|",
    ]
    for m in [m for m in methods if m in tuned]:
        c = tuned[m]["chosen"]
        lines.append(
            f"| {m} | {len(tuned[m]['grid'])} | {c['index']} | {_weights(c['weights'])} | {c['mean_cm']:.2f} |"
        )
    untuned = [m for m in methods if m not in tuned]
    if untuned:
        lines += ["", "Not tuned (no grid; their configured weights): " + ", ".join(untuned) + "."]
    for m in [m for m in methods if m in tuned]:
        lines += ["", tuning_markdown(tuned[m]).rstrip("\n")]
    return "\n".join(lines) + "\n"


def write_choice(
    method: str, grid: Sequence[Mapping[str, float]], records: Sequence[Mapping], out_json, out_md
) -> dict:
    """:func:`choose_setting` written to ``out_json`` (``tuning/{method}.json``) and its table to ``out_md``."""
    choice = choose_setting(method, grid, records)
    for path, text in ((out_json, json.dumps(choice, indent=1)), (out_md, tuning_markdown(choice))):
        with atomic_path(os.fspath(path)) as tmp:
            with open(tmp, "w") as f:
                f.write(text)
    return choice
