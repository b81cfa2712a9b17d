"""The per-method view of the records that the comparison, ablation and prior-diagnosis tables share.

:class:`_Methods` holds each method's settings, per-category metrics and category means, and the initial
estimate per category; a table selects its rows with a predicate on the settings (never on the method's name)
against the reference full method (:data:`PAPER_REFERENCE`, or the config's), and prints them with
:func:`_metric_table`: an ``init`` row over the rows' categories first, then a row of metric means per method.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..evaluate import METRIC_KEYS
from .markdown import _fmt, _md_table

#: each flow supervision's label, in the order of the paper's supervision table
SUPERVISION_LABELS = {"3d": "3D", "2d-gt": "2D (GT grouping)", "2d-knn": "2D (KNN)"}
#: the paper's full method: m = 8 virtual cameras, 2D KNN supervision (the pipeline passes its own config's values)
PAPER_REFERENCE = {"virtual_cameras": 8, "flow_supervision": "2d-knn"}


def _ref_text(ref: dict) -> str:
    """The reference full method's m and supervision, as the tables' captions name them."""
    return f"m = {ref['virtual_cameras']}, {SUPERVISION_LABELS.get(ref['flow_supervision'], ref['flow_supervision'])}"


class _Methods:
    """Per-method settings, per-category metrics and category means, plus the shared init per category."""

    def __init__(self, records: list[dict], reference: dict):
        self.ref = dict(reference)
        self.names = sorted({r["method"] for r in records})
        self.categories = sorted({r["category"] for r in records})
        self.settings = {r["method"]: r["settings"] for r in records}
        self.by_cat = {(r["method"], r["category"]): r for r in records}
        self.init: dict[str, dict] = {}
        self.init_source: dict[str, str] = {}
        self.init_mismatch: list[str] = []
        for c in self.categories:
            own = [self.by_cat[(m, c)] for m in self.names if (m, c) in self.by_cat]
            self.init[c], self.init_source[c] = own[0]["init_metrics"], own[0]["method"]
            if any(
                any(
                    abs(o["init_metrics"][k] - self.init[c][k]) > 1e-6 * max(1.0, abs(self.init[c][k]))
                    for k in METRIC_KEYS
                )
                for o in own[1:]
            ):
                self.init_mismatch.append(c)

    def cats(self, method: str) -> list[str]:
        return [c for c in self.categories if (method, c) in self.by_cat]

    def mean(self, method: str, key: str) -> float:
        cs = self.cats(method)
        return sum(self.by_cat[(method, c)]["metrics"][key] for c in cs) / len(cs)

    def init_mean(self, key: str, categories: Iterable[str]) -> float:
        cs = sorted(set(categories))
        return sum(self.init[c][key] for c in cs) / len(cs)

    def select(self, pred) -> list[str]:
        return [m for m in self.names if pred(self.settings[m], self.ref)]


def _coverage_note(db: _Methods, methods: Sequence[str]) -> list[str]:
    """A note under a table whose rows average over different categories (none where they all cover the same)."""
    sets = {m: tuple(db.cats(m)) for m in methods}
    if len(set(sets.values())) <= 1:
        return []
    return [
        "",
        "Note: these rows average over different categories: "
        + "; ".join(f"{m}: {', '.join(c)}" for m, c in sets.items())
        + ".",
    ]


def _metric_rows(db: _Methods, methods: Sequence[str], cols, lead) -> list[list[str]]:
    """``[lead(m)..., metric means...]`` rows for ``methods``, after an init row over their categories."""
    cats = [c for m in methods for c in db.cats(m)]
    rows = [[*lead(None), *(_fmt(db.init_mean(k, cats)) for k, _ in cols)]]
    rows += [[*lead(m), *(_fmt(db.mean(m, k)) for k, _ in cols)] for m in methods]
    return rows


def _metric_table(db: _Methods, methods: Sequence[str], lead_header: Sequence[str], lead, cols) -> list[str]:
    """The lines of a metrics table: columns ``lead_header`` then ``cols``' headers, rows of :func:`_metric_rows`."""
    return _md_table([*lead_header, *(h for _, h in cols)], _metric_rows(db, methods, cols, lead))


def _per_category(db: _Methods, method: str | None, key: str, categories: Sequence[str]) -> list[str]:
    """``method``'s metric ``key`` per category (a dash: no record) and its mean over its categories; ``None``: the
    initial estimate's, with the mean over ``categories``."""
    if method is None:
        return [*(_fmt(db.init[c][key]) for c in categories), _fmt(db.init_mean(key, categories))]
    return [
        *(_fmt(db.by_cat[(method, c)]["metrics"][key]) if (method, c) in db.by_cat else "–" for c in categories),
        _fmt(db.mean(method, key)),
    ]
