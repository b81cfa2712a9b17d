"""The ablation tables of ``metrics/summary.md`` (and ``metrics/ablation_<name>.md``): losses, virtual cameras,
supervision; each beside the paper's numbers where it quotes them.

- loss ablation: wildhoi methods at the reference ``m`` and supervision, rows by (prior on/off, contact on/off);
- virtual cameras: wildhoi methods with prior and contact on, the reference supervision, sorted by ``m``;
- supervision: wildhoi methods with prior and contact on, the reference ``m``, ordered 3d, 2d-gt, 2d-knn.
"""

from __future__ import annotations

from collections.abc import Mapping

from hoi.settings.fit import uses_contact, uses_prior

from .markdown import _MAIN_COLS, _fmt, _md_table
from .methods import SUPERVISION_LABELS, _coverage_note, _Methods, _metric_table, _ref_text

#: The virtual-camera counts of the paper's ablation.
PAPER_VIRTUAL_CAMERAS = (1, 4, 8, 16, 32)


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


def _mark(on: bool) -> str:
    return "✓" if on else "✗"


def _loss_section(db: _Methods) -> list[str]:
    out = [
        "## Loss ablation",
        "",
        f"WildHOI-interaction methods at {_ref_text(db.ref)} supervision; WildHOI protocol. λ_prior: each method's"
        " prior weight (`fit.defaults` merged with the method's entry in `fit.methods`).",
    ]
    combos = lambda m: (uses_prior(db.settings[m]), uses_contact(db.settings[m]))  # noqa: E731
    rows = sorted(db.select(_loss_ablation), key=lambda m: (combos(m), m))
    present = {combos(m) for m in rows}
    missing = [
        f"prior {_mark(p)} contact {_mark(c)}" for p in (False, True) for c in (False, True) if (p, c) not in present
    ]
    if rows:
        weight = lambda m: f"{db.settings[m]['lambda_prior']:g}" if combos(m)[0] else "–"  # noqa: E731
        lead = lambda m: ["init", "–", "–", "–"] if m is None else [m, *map(_mark, combos(m)), weight(m)]  # noqa: E731
        header = ["Method", "L_prior", "L_contact", "λ_prior"]
        out += ["", *_metric_table(db, rows, header, lead, _MAIN_COLS), *_coverage_note(db, rows)]
        # one method per combination for the ordering: the first in the table's order
        first = {}
        for m in rows:
            first.setdefault(combos(m), db.mean(m, "translation_cm"))
        out += ["", loss_ordering(first)]
    if missing:
        out += ["", "Missing: " + ", ".join(missing) + "."]
    out += [
        "",
        "Quoted from the paper (WildHOI test set, not produced by this run):",
        "",
        *_md_table(
            ["L_prior", "L_contact", *(h for _, h in _MAIN_COLS)],
            [[_mark(p), _mark(c), *map(_fmt, vals)] for p, c, *vals in PAPER_LOSS_ABLATION],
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
        out += ["", *_metric_table(db, rows, ["Method", "m"], lead, _MAIN_COLS), *_coverage_note(db, rows)]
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
        lead = lambda m: ["init", "–"] if m is None else [m, SUPERVISION_LABELS[db.settings[m]["flow_supervision"]]]  # noqa: E731
        out += ["", *_metric_table(db, rows, ["Method", "Supervision"], lead, _MAIN_COLS), *_coverage_note(db, rows)]
    if missing:
        out += ["", "Missing: " + ", ".join(missing) + "."]
    return out
