"""The prior diagnosis (``metrics/ablation_prior_diagnosis.md``): where the prior's gain is lost, on the synthetic
world's test frames: the oracle ladder's fits, the flows' direct measures on the test frames' truth, and the
reference rungs (diagnostics that read that truth)."""

from __future__ import annotations

from collections.abc import Sequence

from .markdown import _fmt, _md_table
from .methods import PAPER_REFERENCE, _Methods, _per_category
from .records import _checked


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
            *_per_category(db, None, "translation_cm", cats),
            _fmt(db.init_mean("wildhoi_object_cm", cats)),
        ]
    ]
    missing = []
    for m in ladder:
        if m not in db.names:
            missing.append(m)
            continue
        rows.append(
            [m, labels.get(m, ""), *_per_category(db, m, "translation_cm", cats), _fmt(db.mean(m, "wildhoi_object_cm"))]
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
    rows = []
    for d in sorted(diagnoses, key=lambda d: d["category"]):
        for f in flows:
            r = d["flows"].get(f)
            if r is None:
                continue
            rows.append([d["category"], f, *_flow_measures(lambda g: g(r), "train_landscape_fixed" in r)])
    for f in flows:
        rs = [d["flows"][f] for d in diagnoses if f in d["flows"]]
        mean = lambda g: sum(g(r) for r in rs) / len(rs)  # noqa: E731
        rows.append(["mean", f, *_flow_measures(mean, all("train_landscape_fixed" in r for r in rs))])
    return out + ["", *_md_table(header, rows), "", "Landscapes: `metrics/prior_diagnosis/<category>.png`."]


def _flow_measures(value, train: bool) -> list[str]:
    """The measures' cells of one row of :func:`_flow_measures_section`; ``value(g)``: the number of the row (one
    record's or the mean over records) of the getter ``g`` (record -> float); ``train``: whether the row has the
    flow's train-frame landscapes."""
    fixed, opt = "landscape_fixed", "landscape_optimised"
    return [
        _fmt(value(lambda r: r["true_item_nll_median"])),
        _fmt(value(lambda r: r[fixed]["median_abs_min_offset_cm"])),
        _fmt(value(lambda r: r[fixed]["share_min_within_10cm"])),
        _fmt(value(lambda r: r[opt]["median_abs_min_offset_cm"])),
        _fmt(value(lambda r: r[opt]["share_min_within_10cm"])),
        f"{value(lambda r: r[opt]['median_rise_at_-50cm']):.3f} / "
        f"{value(lambda r: r[opt]['median_rise_at_+50cm']):.3f}",
        f"{_fmt(value(lambda r: r['train_landscape_fixed']['share_min_within_10cm']))} / "
        + _fmt(value(lambda r: r["train_landscape_optimised"]["share_min_within_10cm"]))
        if train
        else "–",
    ]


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
