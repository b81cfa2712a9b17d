"""The main results: the CSV table of every record, and ``metrics/summary.md`` with the main comparison.

The Markdown (:func:`summary_markdown`) has the main comparison (PHOSA-interaction methods vs the full method,
WildHOI and BEHAVE protocol), the per-category translation of every method, and the ablation sections of
:mod:`hoi.metrics.summary.ablations`; row selection as in :mod:`hoi.metrics.summary`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import pandas as pd

from hoi.io.atomic import atomic_path, write_bytes
from hoi.settings.fit import SETTING_KEYS, uses_contact, uses_prior

from ..evaluate import METRIC_KEYS
from .ablations import _camera_section, _loss_section, _supervision_section
from .markdown import _BEHAVE_COLS, _MAIN_COLS, _md_table
from .methods import PAPER_REFERENCE, _coverage_note, _Methods, _metric_table, _per_category, _ref_text
from .records import MEAN, _checked


def summary_table(records: Sequence[dict]) -> pd.DataFrame:
    """One row per (method, category) and one per method with category ``"mean"``.

    Args:
        records: validated metric records (:mod:`hoi.metrics.summary.records`).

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


def _full(s: dict, ref: dict) -> bool:
    return (
        uses_prior(s)
        and uses_contact(s)
        and s["virtual_cameras"] == ref["virtual_cameras"]
        and s["flow_supervision"] == ref["flow_supervision"]
    )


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
        out += ["", *_metric_table(db, rows, ["Method"], lead, _MAIN_COLS), *_coverage_note(db, rows)]
        out += [
            "",
            "### BEHAVE protocol",
            "",
            "Chamfer distance after a similarity Procrustes alignment of the prediction onto the truth.",
            "",
            *_metric_table(db, rows, ["Method"], lead, _BEHAVE_COLS),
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
    rows = [
        ["init" if m is None else m, *_per_category(db, m, "translation_cm", db.categories)] for m in [None, *db.names]
    ]
    return out + ["", *_md_table(header, rows)]


def summary_markdown(records: Sequence[dict], reference: dict | None = None) -> str:
    """The paper's tables as Markdown (sections and row selection: :mod:`hoi.metrics.summary`).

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
        if r.get("frames_unseen"):  # the unseen-interaction probe's frames, in none of these tables
            extra = "; ".join(filter(None, [extra, f"{r['frames_unseen']} unseen-interaction frames scored apart"]))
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
