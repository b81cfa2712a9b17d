"""The paper's result tables from the per-(method, category) metric JSON records.

A record (``metrics/{method}/{category}.json``)::

    {"method": "ours", "category": "bicycle", "frames": 24,
     "settings": {"lambda_prior": 0.1, "lambda_contact": 1.0, "interaction": "wildhoi",
                  "virtual_cameras": 8, "flow_supervision": "2d-knn"},
     "metrics": {six keys of hoi.metrics.METRIC_KEYS}, "init_metrics": {the same six}}

``interaction`` is ``"wildhoi"`` (the paper's prior/contact losses), ``"phosa"`` (PHOSA's interaction losses
instead) or ``"oracle"`` (the true layout as a fixed target: the prior diagnosis only, in no paper table);
``flow_supervision`` is ``"3d"``, ``"2d-gt"`` or ``"2d-knn"``.

Method means are unweighted means over the categories the method has records for (the paper's per-category
tables average categories the same way). Tables select rows by *settings*, never by method name:

- main comparison: every ``interaction == "phosa"`` method and every *full* method (``interaction ==
  "wildhoi"``, ``lambda_prior > 0``, ``lambda_contact > 0`` and the reference ``virtual_cameras`` and
  ``flow_supervision``); WildHOI-protocol columns, a BEHAVE-protocol table, and a per-category translation table of
  every
  method (methods as rows, categories as columns, as the paper's supplementary per-category table);
- loss ablation: wildhoi methods at the reference ``m`` and supervision (``reference``: the config's; the paper's
  ``m = 8``, 2d-knn by default), rows by (prior on/off, contact on/off);
- virtual cameras: wildhoi methods with prior and contact on, 2d-knn, sorted by ``m``;
- supervision: wildhoi methods with prior and contact on, the reference ``m``, ordered 3d, 2d-gt, 2d-knn.

Every table starts with an ``init`` row: the initial estimate's means (all methods share the init; per category
the record of the alphabetically first method is used), over the categories the table's rows cover.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import pandas as pd

from hoi.io.atomic import atomic_path, write_bytes
from hoi.settings.fit import INTERACTIONS, SETTING_KEYS, uses_contact, uses_prior
from hoi.settings.flow import SUPERVISIONS

from .evaluate import METRIC_KEYS

__all__ = [
    "PAPER_BEHAVE",
    "PAPER_LOSS_ABLATION",
    "SETTING_KEYS",
    "behave_markdown",
    "data_scale_figure",
    "data_scale_markdown",
    "loss_ordering",
    "prior_diagnosis_markdown",
    "read_metric_records",
    "summary_markdown",
    "summary_table",
    "validate_record",
    "write_summary",
]

#: each flow supervision's label, in the order of the paper's supervision table
SUPERVISION_LABELS = {"3d": "3D", "2d-gt": "2D (GT grouping)", "2d-knn": "2D (KNN)"}
#: The virtual-camera counts of the paper's ablation.
PAPER_VIRTUAL_CAMERAS = (1, 4, 8, 16, 32)
#: the paper's full method: m = 8 virtual cameras, 2D KNN supervision (the pipeline passes its own config's values)
PAPER_REFERENCE = {"virtual_cameras": 8, "flow_supervision": "2d-knn"}
_TOP_KEYS = ("method", "category", "frames", "settings", "metrics", "init_metrics")
_MAIN_COLS = (
    ("wildhoi_smpl_cm", "SMPL (cm)"),
    ("wildhoi_object_cm", "Obj. (cm)"),
    ("rotation_deg", "Rot. (deg)"),
    ("translation_cm", "Transl. (cm)"),
)
_BEHAVE_COLS = (("behave_smpl_cm", "SMPL (cm)"), ("behave_object_cm", "Obj. (cm)"))
MEAN = "mean"


# ----------------------------------------------------------------------------- records
def validate_record(record, source: str | os.PathLike | None = None) -> dict:
    """Check one metric record (see the module docstring); returns it.

    Raises:
        ValueError: a missing key or a wrong type, naming ``source`` (a file name) when given.
    """
    where = f"{source}: " if source is not None else ""
    if not isinstance(record, dict):
        raise ValueError(f"{where}a metric record must be a JSON object, got {type(record).__name__}")
    missing = [k for k in _TOP_KEYS if k not in record]
    if missing:
        raise ValueError(f"{where}metric record is missing keys {missing}")
    for k in ("method", "category"):
        if not isinstance(record[k], str) or not record[k]:
            raise ValueError(f"{where}{k!r} must be a non-empty string, got {record[k]!r}")
    if record["category"] == MEAN:
        raise ValueError(f"{where}category {MEAN!r} is reserved for the per-method means")
    if not _is_int(record["frames"]) or record["frames"] < 0:
        raise ValueError(f"{where}'frames' must be a non-negative integer, got {record['frames']!r}")
    settings = record["settings"]
    if not isinstance(settings, dict):
        raise ValueError(f"{where}'settings' must be an object")
    missing = [k for k in SETTING_KEYS if k not in settings]
    if missing:
        raise ValueError(f"{where}'settings' is missing keys {missing}")
    for k in ("lambda_prior", "lambda_contact"):
        if not _is_number(settings[k]):
            raise ValueError(f"{where}settings.{k} must be a finite number, got {settings[k]!r}")
    if settings["interaction"] not in INTERACTIONS:
        raise ValueError(f"{where}settings.interaction must be one of {INTERACTIONS}, got {settings['interaction']!r}")
    if not _is_int(settings["virtual_cameras"]) or settings["virtual_cameras"] < 1:
        raise ValueError(
            f"{where}settings.virtual_cameras must be a positive integer, got {settings['virtual_cameras']!r}"
        )
    if settings["flow_supervision"] not in SUPERVISIONS:  # hoi.settings.flow's
        raise ValueError(
            f"{where}settings.flow_supervision must be one of {SUPERVISIONS}, got {settings['flow_supervision']!r}"
        )
    for group in ("metrics", "init_metrics"):
        m = record[group]
        if not isinstance(m, dict):
            raise ValueError(f"{where}{group!r} must be an object")
        missing = [k for k in METRIC_KEYS if k not in m]
        if missing:
            raise ValueError(f"{where}{group!r} is missing keys {missing}")
        bad = [k for k in METRIC_KEYS if not _is_number(m[k])]
        if bad:
            raise ValueError(f"{where}{group}: {bad} must be finite numbers")
    return record


def read_metric_records(paths: Iterable[str | os.PathLike]) -> list[dict]:
    """Read and validate metric JSON files.

    Args:
        paths: the ``metrics/{method}/{category}.json`` files.

    Returns:
        The records, in the order of ``paths``.

    Raises:
        FileNotFoundError: a missing file (named).
        ValueError: a file that is not valid JSON or misses keys (named).
    """
    records = []
    for p in paths:
        path = Path(p)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such metrics file")
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: not valid JSON ({e})") from None
        records.append(validate_record(record, source=path))
    return records


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _checked(records: Sequence[dict], by_train_videos: bool = False) -> list[dict]:
    """Validated records, one per (method, category) (and, with ``by_train_videos``, per train-video count)."""
    records = [
        validate_record(
            r, source=f"record {i} ({r.get('method')}/{r.get('category')})" if isinstance(r, dict) else f"record {i}"
        )
        for i, r in enumerate(records)
    ]
    seen: dict[tuple, int] = {}
    settings: dict[str, dict] = {}
    for i, r in enumerate(records):
        if by_train_videos and "train_videos" not in r["settings"]:
            raise ValueError(f"record {i} ({r['method']}/{r['category']}): settings.train_videos is missing")
        key = (r["method"], r["category"]) + ((r["settings"]["train_videos"],) if by_train_videos else ())
        if key in seen:
            raise ValueError(
                f"records {seen[key]} and {i}: two records for method {key[0]!r}, category {key[1]!r}"
                + (f", {key[2]} train videos" if by_train_videos else "")
            )
        seen[key] = i
        s = {k: r["settings"][k] for k in SETTING_KEYS}
        if settings.setdefault(r["method"], s) != s:
            raise ValueError(
                f"method {r['method']!r} has different settings across categories: "
                f"{settings[r['method']]} vs {s} ({r['category']})"
            )
    return records


# ----------------------------------------------------------------------------- the CSV table
def summary_table(records: Sequence[dict]) -> pd.DataFrame:
    """One row per (method, category) and one per method with category ``"mean"``.

    Args:
        records: validated metric records (see the module docstring).

    Returns:
        DataFrame with columns ``method, category, frames``, the six metrics, the settings
        (:data:`SETTING_KEYS`) and the six ``init_`` metrics; methods sorted by name, categories sorted, each
        method's ``mean`` row (unweighted mean over its categories; ``frames`` summed) last.
    """
    records = _checked(records)
    columns = ["method", "category", "frames", *METRIC_KEYS, *SETTING_KEYS, *(f"init_{k}" for k in METRIC_KEYS)]
    rows = []
    for method in sorted({r["method"] for r in records}):
        own = sorted((r for r in records if r["method"] == method), key=lambda r: r["category"])
        for r in own:
            rows.append(
                {
                    "method": method,
                    "category": r["category"],
                    "frames": r["frames"],
                    **r["metrics"],
                    **{k: r["settings"][k] for k in SETTING_KEYS},
                    **{f"init_{k}": r["init_metrics"][k] for k in METRIC_KEYS},
                }
            )
        mean = {
            "method": method,
            "category": MEAN,
            "frames": sum(r["frames"] for r in own),
            **{k: r0 for k, r0 in own[0]["settings"].items() if k in SETTING_KEYS},
        }
        for k in METRIC_KEYS:
            mean[k] = sum(r["metrics"][k] for r in own) / len(own)
            mean[f"init_{k}"] = sum(r["init_metrics"][k] for r in own) / len(own)
        rows.append(mean)
    return pd.DataFrame(rows, columns=columns)


# ----------------------------------------------------------------------------- selection
def _full(s: dict, ref: dict) -> bool:
    return (
        uses_prior(s)
        and uses_contact(s)
        and s["virtual_cameras"] == ref["virtual_cameras"]
        and s["flow_supervision"] == ref["flow_supervision"]
    )


def _loss_ablation(s: dict, ref: dict) -> bool:
    return (
        s["interaction"] == "wildhoi"
        and s["virtual_cameras"] == ref["virtual_cameras"]
        and s["flow_supervision"] == ref["flow_supervision"]
    )


def _camera_ablation(s: dict, ref: dict) -> bool:
    return uses_prior(s) and uses_contact(s) and s["flow_supervision"] == ref["flow_supervision"]


def _supervision_ablation(s: dict, ref: dict) -> bool:
    return uses_prior(s) and uses_contact(s) and s["virtual_cameras"] == ref["virtual_cameras"]


def _ref_text(ref: dict) -> str:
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


# ----------------------------------------------------------------------------- markdown
def _fmt(x: float) -> str:
    return f"{x:.2f}"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def _coverage_note(db: _Methods, methods: Sequence[str]) -> list[str]:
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


def _main_section(db: _Methods) -> list[str]:
    out = [
        "## Main comparison",
        "",
        f"PHOSA-interaction methods vs the full method (prior and contact on, {_ref_text(db.ref)} supervision); "
        "WildHOI protocol (body frame, no alignment), means over categories.",
    ]
    phosa = db.select(lambda s, ref: s["interaction"] == "phosa")
    full = db.select(_full)
    missing = []
    if not phosa:
        missing.append("a PHOSA-interaction method (settings.interaction = 'phosa')")
    if not full:
        missing.append(
            "the full method (interaction 'wildhoi', lambda_prior > 0, lambda_contact > 0, "
            f"virtual_cameras = {db.ref['virtual_cameras']}, flow_supervision "
            f"'{db.ref['flow_supervision']}')"
        )
    rows = phosa + full
    if rows:
        lead = lambda m: ["init" if m is None else m]  # noqa: E731
        out += ["", *_md_table(["Method", *(h for _, h in _MAIN_COLS)], _metric_rows(db, rows, _MAIN_COLS, lead))]
        out += _coverage_note(db, rows)
        out += [
            "",
            "### BEHAVE protocol",
            "",
            "Chamfer distance after a similarity Procrustes alignment of the prediction onto the truth.",
            "",
            *_md_table(["Method", *(h for _, h in _BEHAVE_COLS)], _metric_rows(db, rows, _BEHAVE_COLS, lead)),
        ]
    if missing:
        out += ["", "Missing: " + "; ".join(missing) + "."]
    return out


def _per_category_section(db: _Methods) -> list[str]:
    out = [
        "### Object translation per category (cm)",
        "",
        "Every method; the last column is the mean over the method's categories (a dash: no record).",
    ]
    header = ["Method", *db.categories, "mean"]
    init = [
        "init",
        *(_fmt(db.init[c]["translation_cm"]) for c in db.categories),
        _fmt(db.init_mean("translation_cm", db.categories)),
    ]
    rows = [init]
    for m in db.names:
        rows.append(
            [
                m,
                *(
                    _fmt(db.by_cat[(m, c)]["metrics"]["translation_cm"]) if (m, c) in db.by_cat else "–"
                    for c in db.categories
                ),
                _fmt(db.mean(m, "translation_cm")),
            ]
        )
    return out + ["", *_md_table(header, rows)]


#: the paper's loss ablation on WildHOI (Huo et al., ACM MM 2024, "The effectiveness of different losses on the
#: reconstruction accuracy"): (L_prior, L_contact, SMPL cm, Obj. cm, Rot. deg, Transl. cm); quoted, not run here
PAPER_LOSS_ABLATION = (
    (False, False, 3.57, 1259.57, 7.12, 658.16),
    (False, True, 3.71, 363.40, 6.47, 195.62),
    (True, False, 4.36, 19.37, 10.26, 14.26),
    (True, True, 4.43, 17.48, 10.12, 13.13),
)


def loss_ordering(translation: Mapping[tuple[bool, bool], float]) -> str:
    """Whether the loss ablation's object translations order as the paper's do (both < prior only < contact only
    < isolation), as a sentence; ``translation``: ``{(prior on, contact on): cm}`` with all four combinations."""
    names = {
        (True, True): "both",
        (True, False): "prior only",
        (False, True): "contact only",
        (False, False): "isolation",
    }
    order = [(True, True), (True, False), (False, True), (False, False)]
    if any(k not in translation for k in order):
        return "Ordering: not all four combinations were run."
    got = " < ".join(names[k] for k in sorted(order, key=lambda k: translation[k]))
    ok = all(translation[a] < translation[b] for a, b in zip(order, order[1:]))
    return f"Ordering by object translation: {got} ({'as' if ok else 'not as'} the paper's: " + (
        "both < prior only < contact only < isolation)."
    )


def _loss_section(db: _Methods) -> list[str]:
    out = [
        "## Loss ablation",
        "",
        f"WildHOI-interaction methods at {_ref_text(db.ref)} supervision; WildHOI protocol. λ_prior: each method's"
        " prior weight (`fit.defaults` merged with the method's entry in `fit.methods`).",
    ]
    combos = lambda m: (uses_prior(db.settings[m]), uses_contact(db.settings[m]))  # noqa: E731
    rows = sorted(db.select(_loss_ablation), key=lambda m: (combos(m), m))
    mark = lambda on: "✓" if on else "✗"  # noqa: E731
    present = {combos(m) for m in rows}
    missing = [
        f"prior {mark(p)} contact {mark(c)}" for p in (False, True) for c in (False, True) if (p, c) not in present
    ]
    if rows:
        weight = lambda m: f"{db.settings[m]['lambda_prior']:g}" if combos(m)[0] else "–"  # noqa: E731
        lead = lambda m: ["init", "–", "–", "–"] if m is None else [m, *map(mark, combos(m)), weight(m)]  # noqa: E731
        out += [
            "",
            *_md_table(
                ["Method", "L_prior", "L_contact", "λ_prior", *(h for _, h in _MAIN_COLS)],
                _metric_rows(db, rows, _MAIN_COLS, lead),
            ),
        ]
        out += _coverage_note(db, rows)
        # one method per combination for the ordering: the first in the table's order
        first = {}
        for m in rows:
            first.setdefault(combos(m), db.mean(m, "translation_cm"))
        out += ["", loss_ordering(first)]
    if missing:
        out += ["", "Missing: " + ", ".join(missing) + "."]
    mark_paper = lambda on: "✓" if on else "✗"  # noqa: E731
    out += [
        "",
        "Quoted from the paper (WildHOI test set, not produced by this run):",
        "",
        *_md_table(
            ["L_prior", "L_contact", *(h for _, h in _MAIN_COLS)],
            [[mark_paper(p), mark_paper(c), *map(_fmt, vals)] for p, c, *vals in PAPER_LOSS_ABLATION],
        ),
    ]
    return out


def _camera_section(db: _Methods) -> list[str]:
    sup = SUPERVISION_LABELS.get(db.ref["flow_supervision"], db.ref["flow_supervision"])
    out = [
        "## Virtual cameras",
        "",
        f"Prior and contact on, {sup} supervision, varying the number of virtual cameras m; WildHOI protocol.",
    ]
    rows = sorted(db.select(_camera_ablation), key=lambda m: (db.settings[m]["virtual_cameras"], m))
    present = {db.settings[m]["virtual_cameras"] for m in rows}
    missing = [str(m) for m in PAPER_VIRTUAL_CAMERAS if m not in present]
    if rows:
        lead = lambda m: ["init", "–"] if m is None else [m, str(db.settings[m]["virtual_cameras"])]  # noqa: E731
        out += ["", *_md_table(["Method", "m", *(h for _, h in _MAIN_COLS)], _metric_rows(db, rows, _MAIN_COLS, lead))]
        out += _coverage_note(db, rows)
    if missing:
        out += [
            "",
            f"Missing: m = {', '.join(missing)} (the paper varies m over "
            f"{', '.join(map(str, PAPER_VIRTUAL_CAMERAS))}).",
        ]
    return out


def _supervision_section(db: _Methods) -> list[str]:
    out = [
        "## Supervision",
        "",
        f"Prior and contact on, m = {db.ref['virtual_cameras']}, varying the flow's "
        "training supervision; "
        "WildHOI protocol.",
    ]
    order = {s: i for i, s in enumerate(SUPERVISION_LABELS)}
    rows = sorted(db.select(_supervision_ablation), key=lambda m: (order[db.settings[m]["flow_supervision"]], m))
    present = {db.settings[m]["flow_supervision"] for m in rows}
    missing = [label for s, label in SUPERVISION_LABELS.items() if s not in present]
    if rows:
        lead = lambda m: (
            ["init", "–"]
            if m is None  # noqa: E731
            else [m, SUPERVISION_LABELS[db.settings[m]["flow_supervision"]]]
        )
        out += [
            "",
            *_md_table(
                ["Method", "Supervision", *(h for _, h in _MAIN_COLS)], _metric_rows(db, rows, _MAIN_COLS, lead)
            ),
        ]
        out += _coverage_note(db, rows)
    if missing:
        out += ["", "Missing: " + ", ".join(missing) + "."]
    return out


def summary_markdown(records: Sequence[dict], reference: dict | None = None) -> str:
    """The paper's tables as Markdown (sections and row selection in the module docstring).

    Args:
        records: metric records (validated here).
        reference: the full method's ``virtual_cameras`` and ``flow_supervision`` (the pipeline passes the config's
            ``fit.defaults.virtual_cameras`` and ``flow.defaults.supervision``); default: the paper's m = 8, 2D KNN.

    Returns:
        Markdown text: main comparison (WildHOI and BEHAVE protocol, per-category translation), loss ablation,
        virtual cameras, supervision. A section whose rows are missing says which ones.
    """
    records = _checked(records)
    if not records:
        return "# Results\n\nNo metric records.\n"
    db = _Methods(records, {**PAPER_REFERENCE, **(reference or {})})
    out = [
        "# Results",
        "",
        f"{len(db.names)} methods over {len(db.categories)} categories ({', '.join(db.categories)}). "
        "Errors: chamfer distances of the body (SMPL) and object meshes from 10,000 surface samples each, "
        "object rotation error (symmetry-aware) and translation error relative to the body; lower is better. "
        "Means are unweighted over categories. The `init` row is the initial estimate.",
    ]
    if db.init_mismatch:
        out += [
            "",
            "Note: the methods' initial estimates differ for "
            + ", ".join(db.init_mismatch)
            + "; the init row uses "
            + ", ".join(f"{c}: {db.init_source[c]}" for c in db.init_mismatch)
            + ".",
        ]
    out += ["", *test_frames_note(records)]
    for section in (_main_section, _per_category_section, _loss_section, _camera_section, _supervision_section):
        out += ["", *section(db)]
    return "\n".join(out) + "\n"


def test_frames_note(records: Sequence[dict]) -> list[str]:
    """Which test frames are scored, per category (from the records' ``frames``, ``frames_skipped`` and
    ``frame_selection``; the first record of each category speaks for all, as every method fits the same frames):
    the paper scores interaction images, so frames the interaction filter rejects are counted apart."""
    first: dict = {}
    for r in records:
        first.setdefault(r["category"], r)
    parts, fallback = [], []
    for c in sorted(first):
        r = first[c]
        skipped = r.get("frames_skipped") or {}
        extra = "; ".join(f"{n} {why}" for why, n in sorted(skipped.items()))
        parts.append(f"{c} {r['frames']}" + (f" ({extra})" if extra else ""))
        if r.get("frame_selection", "interaction frames") != "interaction frames":
            fallback.append(c)
    lines = [
        "Test frames scored (the interaction frames, as the paper's test images; frames left out counted apart): "
        + ", ".join(parts)
        + "."
    ]
    if fallback:
        lines += [
            "",
            f"No test frame of {', '.join(fallback)} passed the interaction filter: every detected test frame of "
            + ("it" if len(fallback) == 1 else "them")
            + " is fitted and scored instead.",
        ]
    return lines


def write_summary(
    records: Sequence[dict],
    csv_path: str | os.PathLike,
    md_path: str | os.PathLike,
    reference: dict | None = None,
    sections: Sequence[str] = (),
) -> None:
    """Write :func:`summary_table` as CSV and :func:`summary_markdown` as Markdown, each atomically; ``sections``:
    more Markdown tables appended to it (the human-in-the-loop annotation's, where the run used it)."""
    table = summary_table(records)
    text = summary_markdown(records, reference) + "".join("\n" + s.rstrip() + "\n" for s in sections)
    with atomic_path(csv_path) as tmp:
        table.to_csv(tmp, index=False)
    write_bytes(md_path, text.encode("utf-8"))


def prior_diagnosis_markdown(
    records: Sequence[dict],
    ladder: Sequence[str],
    diagnoses: Sequence[dict],
    labels: dict | None = None,
    references: Sequence[dict] | None = None,
) -> str:
    """The prior diagnosis (``metrics/ablation_prior_diagnosis.md``): the oracle ladder and the direct measures.

    Args:
        records: metric records of the ladder's methods (validated here).
        ladder: the methods in ladder order (``fit.ablations.prior_diagnosis``); rows missing a record are noted.
        diagnoses: per-category records of :func:`hoi.fit.diagnosis.category_prior_diagnosis`.
        labels: optional ``{method: what the rung is}``.
        references: per-category records of the reference rungs (:func:`references_markdown`), or None.
    """
    records = _checked(records)
    db = _Methods(records, PAPER_REFERENCE) if records else None
    labels = labels or {}
    out = [
        "# Prior diagnosis",
        "",
        "Where the prior's gain is lost, on the synthetic world's test frames. Object translation relative to "
        "the body (cm) per category; the last columns are the means of translation and of the object chamfer "
        "(WildHOI protocol). Rows follow `fit.ablations.prior_diagnosis`.",
    ]
    if db is not None:
        out += ["", *_ladder_section(db, ladder, labels)]
    if diagnoses:
        out += ["", *_flow_measures_section(diagnoses)]
    if references:
        out += ["", *references_markdown(references)]
    return "\n".join(out) + "\n"


def _ladder_section(db, ladder: Sequence[str], labels: dict) -> list[str]:
    """The oracle ladder's table: translation per category and the means, the initial estimate first."""
    cats = db.categories
    rows = [
        [
            "init",
            "initial estimate",
            *(_fmt(db.init[c]["translation_cm"]) for c in cats),
            _fmt(db.init_mean("translation_cm", cats)),
            _fmt(db.init_mean("wildhoi_object_cm", cats)),
        ]
    ]
    missing = []
    for m in ladder:
        if m not in db.names:
            missing.append(m)
            continue
        rows.append(
            [
                m,
                labels.get(m, ""),
                *(_fmt(db.by_cat[(m, c)]["metrics"]["translation_cm"]) if (m, c) in db.by_cat else "–" for c in cats),
                _fmt(db.mean(m, "translation_cm")),
                _fmt(db.mean(m, "wildhoi_object_cm")),
            ]
        )
    out = _md_table(["Method", "rung", *cats, "transl. mean", "obj. chamfer mean"], rows)
    return out + (["", "No records for: " + ", ".join(missing) + "."] if missing else [])


def _flow_measures_section(diagnoses: Sequence[dict]) -> list[str]:
    """The flows' direct measures on the test frames' truth: the true items' NLL and the landscape figures."""
    flows = list(dict.fromkeys(f for d in diagnoses for f in d["flows"]))
    out = [
        "## The flows on the test frames' truth",
        "",
        "NLL: -log p (nats, whole item) of each test frame's true 2.5D item (true 3D keypoints from the true "
        "camera), median over frames. Landscape: L_prior at the true layout with the object moved along the "
        "test camera's ray (image unchanged), virtual cameras drawn from the flow as the fit draws them "
        "(fixed) or then optimised at each offset (optimised); |argmin|: median distance (cm) of the "
        "minimum from the truth; <=10 cm: share of frames whose minimum is within 10 cm; rise: median "
        "L_prior(-50 cm) - L_prior(0) / L_prior(+50 cm) - L_prior(0), per dimension (0 = flat). Train "
        "<=10 cm: the same share on the flow's own train frames (its held-out videos left out) at their true "
        "layouts, cameras fixed / optimised (reads the train truth; where the dataset has it).",
    ]
    header = [
        "category",
        "flow",
        "NLL (true item)",
        "|argmin| fixed",
        "<=10 cm fixed",
        "|argmin| optimised",
        "<=10 cm optimised",
        "rise -50 / +50 (optimised)",
        "train <=10 cm fixed / optimised",
    ]

    def train_share(r) -> str:
        if "train_landscape_fixed" not in r:
            return "–"
        return f"{_fmt(r['train_landscape_fixed']['share_min_within_10cm'])} / " + _fmt(
            r["train_landscape_optimised"]["share_min_within_10cm"]
        )

    rows = []
    for d in sorted(diagnoses, key=lambda d: d["category"]):
        for f in flows:
            r = d["flows"].get(f)
            if r is None:
                continue
            lf, lo = r["landscape_fixed"], r["landscape_optimised"]
            rows.append(
                [
                    d["category"],
                    f,
                    _fmt(r["true_item_nll_median"]),
                    _fmt(lf["median_abs_min_offset_cm"]),
                    _fmt(lf["share_min_within_10cm"]),
                    _fmt(lo["median_abs_min_offset_cm"]),
                    _fmt(lo["share_min_within_10cm"]),
                    f"{lo['median_rise_at_-50cm']:.3f} / {lo['median_rise_at_+50cm']:.3f}",
                    train_share(r),
                ]
            )
    for f in flows:
        rs = [d["flows"][f] for d in diagnoses if f in d["flows"]]
        mean = lambda g: sum(g(r) for r in rs) / len(rs)  # noqa: E731
        rows.append(
            [
                "mean",
                f,
                _fmt(mean(lambda r: r["true_item_nll_median"])),
                _fmt(mean(lambda r: r["landscape_fixed"]["median_abs_min_offset_cm"])),
                _fmt(mean(lambda r: r["landscape_fixed"]["share_min_within_10cm"])),
                _fmt(mean(lambda r: r["landscape_optimised"]["median_abs_min_offset_cm"])),
                _fmt(mean(lambda r: r["landscape_optimised"]["share_min_within_10cm"])),
                f"{mean(lambda r: r['landscape_optimised']['median_rise_at_-50cm']):.3f} / "
                f"{mean(lambda r: r['landscape_optimised']['median_rise_at_+50cm']):.3f}",
                f"{_fmt(mean(lambda r: r['train_landscape_fixed']['share_min_within_10cm']))} / "
                + _fmt(mean(lambda r: r["train_landscape_optimised"]["share_min_within_10cm"]))
                if all("train_landscape_fixed" in r for r in rs)
                else "–",
            ]
        )
    return out + ["", *_md_table(header, rows), "", "Landscapes: `metrics/prior_diagnosis/<category>.png`."]


def references_markdown(references: Sequence[dict]) -> list[str]:
    """The reference rungs' section of the prior diagnosis (records of
    :func:`hoi.fit.references.category_reference_rungs`): object translation (cm) of the fits with the perfect
    density and with the in-sample flow, and the default flow's landscape on its train and the test frames."""
    refs = sorted(references, key=lambda r: r["category"])
    cats = [r["category"] for r in refs]
    mean = lambda g: sum(g(r) for r in refs) / len(refs)  # noqa: E731
    rungs = [
        (f"{label}, {m}", lambda r, k=key, m=m: r[k][m])
        for key, label in (("perfect_density", "perfect density"), ("insample_flow", "in-sample flow"))
        for m in ("prior", "ours")
        if all(m in r[key] for r in refs)
    ]
    rows = [[name, *(_fmt(g(r)) for r in refs), _fmt(mean(g))] for name, g in rungs]
    sigmas = sorted({r["perfect_density"]["sigma"] for r in refs})
    weights = [r["weights"] for r in refs if "weights" in r]  # older records lack them
    weight_text = (
        " Each method at its own weights: "
        + ", ".join(f"{m} λ_prior {w['lambda_prior']:g}" for m, w in weights[0].items())
        + "."
        if weights and all(w == weights[0] for w in weights)
        else ""
    )

    def share(r, split, tag):
        land = r["insample_flow"].get("landscape", {}) if split == "in-sample" else r["landscape"].get(split, {})
        return land[tag]["share_min_within_10cm"] if tag in land else None  # None: no (annotated) frame

    names = {
        "train": "train, annotated layout",
        "train_truth": "train, true layout",
        "test": "test, annotated layout",
        "test_truth": "test, true layout",
        "in-sample": "in-sample flow on its own frames (true layout)",
    }
    srows = []
    for split, name in names.items():
        for tag in ("fixed", "optimised"):
            vals = [share(r, split, tag) for r in refs]
            if split not in ("train", "test") and all(v is None for v in vals):
                continue
            have = [v for v in vals if v is not None]
            srows.append(
                [
                    f"{name}, cameras {tag}",
                    *("–" if v is None else _fmt(v) for v in vals),
                    _fmt(sum(have) / len(have)) if have else "–",
                ]
            )
    return [
        "## Reference rungs (diagnostics that read the test frames' truth)",
        "",
        "Object translation (cm), mean over the fitted test frames. *Perfect density*: the fit's own L_prior path "
        "with a Gaussian at each test frame's true layout at the default flow's training noise (sigma "
        + ", ".join(f"{x:g}" for x in sigmas)
        + "), the best any density at that noise could do. *In-sample flow*: the default flow's architecture and "
        "training settings, trained on the test frames' own true layouts (no generalisation gap). Prior: no "
        "contact term; ours: prior and contact." + weight_text,
        "",
        *_md_table(["rung", *cats, "mean"], rows),
        "",
        "The default flow's landscape: share of frames whose minimum lies within 10 cm of the layout, the object "
        "slid along the camera's ray, on the flow's own train frames (its validation videos left out) and on the "
        "test frames. *Annotated layout*: the flow's own convention (the annotation's refit body, solved object "
        "and assumed intrinsics; its object depth is the annotation's least reliable output, and the flow is "
        "trained only on its 2D projections). *True layout*: the frame's true layout from its true camera (reads "
        "the truth). Last, the in-sample flow's on its own frames (the test frames' true layouts and cameras).",
        "",
        *_md_table(["frames", *cats, "mean"], srows),
    ]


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


# ----------------------------------------------------------------------------- the BEHAVE table
#: the paper's BEHAVE numbers (Huo et al., ACM MM 2024: Table "Performance comparison between the 3D supervised
#: methods and the 2D supervised methods on the BEHAVE dataset" and the supervision ablation); quoted, not run here
PAPER_BEHAVE = (
    ("CHORE", "3D", 5.55, 10.02),
    ("StackFLOW", "3D", 4.79, 9.12),
    ("PHOSA", "-", 12.86, 26.90),
    ("Ours", "2D (KNN)", 4.55, 11.32),
    ("Ours", "2D (GT grouping)", 4.51, 10.99),
    ("Ours", "3D", 4.34, 10.23),
)


def _behave_label(s: dict) -> tuple[str, str]:
    """(method, supervision) of a record's settings, as the paper's BEHAVE table names them."""
    if s["interaction"] == "phosa":
        return "PHOSA (adapted)", "-"
    if uses_prior(s):
        return "Ours", SUPERVISION_LABELS[s["flow_supervision"]]
    return "isolation (no prior)", "-"


def behave_markdown(records: Sequence[dict], notes: Sequence[str] = ()) -> str:
    """The paper's BEHAVE table: per method (rows in the order of ``records``' methods), the BEHAVE protocol's
    body (SMPL) and object chamfer distances after one similarity Procrustes of the concatenated meshes onto the
    truth (:func:`hoi.metrics.frame_errors`), means over all test frames (each category weighted by its frames),
    with the initial estimate first and the paper's published numbers below, labelled as quoted.

    Args:
        records: metric records of the BEHAVE run (validated here). A PHOSA record whose fit skipped the fine
            interaction term (``phosa_fine_skipped``, from the fit table) adds a note under the table saying why.
        notes: further lines under the table.
    """
    records = _checked(records)
    skipped = {r["category"]: r["phosa_fine_skipped"] for r in records if r.get("phosa_fine_skipped")}
    phosa = [f"PHOSA (adapted): {why}; its coarse and depth terms remain." for _, why in sorted(skipped.items())]
    notes = [*dict.fromkeys(phosa), *notes]
    if not records:
        return "# BEHAVE\n\nNo metric records.\n"
    methods = list(dict.fromkeys(r["method"] for r in records))
    cats = sorted({r["category"] for r in records})

    def mean(rs: Sequence[dict], group: str, key: str) -> float:
        n = sum(r["frames"] for r in rs)
        return sum(r[group][key] * r["frames"] for r in rs) / n if n else float("nan")

    first = [r for r in records if r["method"] == methods[0]]
    rows = [["initial estimate", "-", "-", *(_fmt(mean(first, "init_metrics", k)) for k, _ in _BEHAVE_COLS)]]
    for m in methods:
        own = [r for r in records if r["method"] == m]
        label, sup = _behave_label(own[0]["settings"])
        rows.append([label, f"`{m}`", sup, *(_fmt(mean(own, "metrics", k)) for k, _ in _BEHAVE_COLS)])
    frames = sum(r["frames"] for r in first)
    out = [
        "# BEHAVE",
        "",
        f"{frames} test frames (Kinect views of the key frames) of {len(cats)} object{'s' * (len(cats) != 1)} "
        f"({', '.join(cats)}). "
        "Chamfer distances (cm) between 10,000 surface samples of the reconstructed and the true meshes, after "
        "one similarity Procrustes alignment of the reconstruction onto the truth (the BEHAVE protocol); means "
        "over frames; lower is better.",
        "",
        "## This run",
        "",
        *_md_table(["Method", "fit method", "Supervision", *(h for _, h in _BEHAVE_COLS)], rows),
    ]
    if notes:
        out += ["", *notes]
    out += [
        "",
        "## Quoted from the paper (not produced by this run)",
        "",
        "Huo et al., ACM MM 2024, the BEHAVE comparison and the supervision ablation (full BEHAVE test split, "
        "ProHMR and EPro-PnP initialisation):",
        "",
        *_md_table(
            ["Method", "Supervision", *(h for _, h in _BEHAVE_COLS)],
            [[m, s, _fmt(a), _fmt(b)] for m, s, a, b in PAPER_BEHAVE],
        ),
    ]
    return "\n".join(out) + "\n"
