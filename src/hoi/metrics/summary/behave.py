"""The paper's BEHAVE table (``metrics/behave.md``): the BEHAVE protocol's chamfers after one similarity Procrustes,
frame-weighted means per method, with the paper's published numbers quoted below."""

from __future__ import annotations

from collections.abc import Sequence

from hoi.settings.fit import uses_prior

from .markdown import _BEHAVE_COLS, _fmt, _md_table
from .methods import SUPERVISION_LABELS
from .records import _checked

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
