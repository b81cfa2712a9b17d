"""The human evaluation's tally (the paper's supplementary "Human Evaluation on WildHOI-test"): blind pairwise
votes between two methods' reconstructions of the same test frames, counted per category as the paper's table
(method A better %, method B better %, draw %), with what the paper leaves out.

The votes (:func:`hoi.review.pairwise.read_votes`, the shuffle undone) are a DataFrame with one row per
(task, voter): ``category, video, frame_id, key, voter, vote``, ``vote`` one of :data:`CHOICES` (``"A"``,
``"B"``, ``"draw"``: method A better, method B better, alike or both failed).

- **Shares** are shares of votes: a frame seen by three voters counts three times (with the same number of voters
  per frame, the mean over frames of each frame's share). The ``mean`` row is the unweighted mean of the
  categories' shares (the paper's "on average"; every other table of the summary averages categories the same
  way).
- **95% intervals** are percentile bootstraps over **videos** (:func:`bootstrap_shares`): the frames of a video
  share its person, object, camera and light, so they are not independent draws. Each of :data:`N_BOOTSTRAP`
  resamples draws the category's videos with replacement, takes every vote of every drawn video's frames, and
  recomputes the shares; the interval is the 2.5th and 97.5th percentile. The ``mean`` row resamples each
  category's videos on its own and averages the categories' shares. A category with a single video has no
  interval (``nan``): resampling one video gives back the point.
- **Agreement** (:func:`agreement`), over the tasks with two or more votes, in method terms (A / B / draw; the
  left/right order is a per-frame relabelling that voters of one task share): **Cohen's kappa** when all of those
  tasks were voted by the same two voters; otherwise **Fleiss' kappa** (raters not fixed per task), in the form
  that allows a different number of votes per task (each task's agreement over its own pairs of votes; with the
  same number per task it is Fleiss' 1971 kappa). ``nan`` when the chance agreement is 1 (every vote the same
  choice).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from hoi.io.atomic import atomic_path
from hoi.seeding import rng as make_rng

__all__ = [
    "CHOICES",
    "N_BOOTSTRAP",
    "agreement",
    "bootstrap_shares",
    "cohen_kappa",
    "fleiss_kappa",
    "tally",
    "tally_markdown",
    "write_tally",
]

#: a vote, the shuffle undone: method A better, method B better, a draw
CHOICES = ("A", "B", "draw")
#: bootstrap resamples per interval
N_BOOTSTRAP = 2000
#: the interval's coverage
LEVEL = 0.95
VOTE_COLUMNS = ("category", "video", "frame_id", "key", "voter", "vote")


def _check_votes(votes: pd.DataFrame, where: str = "votes") -> pd.DataFrame:
    missing = [c for c in VOTE_COLUMNS if c not in votes.columns]
    if missing:
        raise ValueError(f"{where}: missing columns {missing} (expected {list(VOTE_COLUMNS)})")
    bad = sorted(set(votes["vote"]) - set(CHOICES))
    if bad:
        raise ValueError(f"{where}: votes {bad} are none of {list(CHOICES)}")
    twice = votes.duplicated(["key", "voter"])
    if twice.any():
        row = votes[twice].iloc[0]
        raise ValueError(f"{where}: voter {row['voter']!r} voted twice on task {row['key']!r}")
    return votes


def vote_counts(votes: pd.DataFrame, by: str) -> np.ndarray:
    """``(groups, 3)`` counts of the :data:`CHOICES` per value of column ``by`` (groups in sorted order)."""
    table = pd.crosstab(votes[by], pd.Categorical(votes["vote"], categories=CHOICES), dropna=False)
    return table.reindex(columns=list(CHOICES), fill_value=0).to_numpy(np.int64)


def shares(counts: np.ndarray) -> np.ndarray:
    """The shares of the :data:`CHOICES` from counts ``(..., 3)`` (the last axis summed)."""
    counts = np.asarray(counts, np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return counts / counts.sum(-1, keepdims=True)


def bootstrap_samples(video_counts: np.ndarray, rng: np.random.Generator, n: int = N_BOOTSTRAP) -> np.ndarray:
    """``(n, 3)`` shares of ``n`` resamples of the videos: each resample draws ``V`` of the ``V`` videos (rows of
    ``video_counts (V, 3)``, a video's vote counts) with replacement, with ``rng.integers(0, V, (n, V))``, and
    pools their votes."""
    video_counts = np.asarray(video_counts, np.int64)
    V = len(video_counts)
    if V == 0:
        raise ValueError("no video to resample")
    picks = rng.integers(0, V, size=(n, V))
    return shares(video_counts[picks].sum(axis=1))


def bootstrap_shares(
    video_counts: Sequence[np.ndarray], rng: np.random.Generator, n: int = N_BOOTSTRAP, level: float = LEVEL
) -> np.ndarray:
    """The percentile interval ``(2, 3)`` (low and high row, one column per choice) of the **mean over groups** of
    the choices' shares, each group's videos resampled on their own (:func:`bootstrap_samples`, groups in order,
    one ``rng``). One group: the interval of its shares. ``nan`` where a group has a single video."""
    counts = [np.asarray(c, np.int64) for c in video_counts]
    if not counts:
        raise ValueError("no group of videos to resample")
    if any(len(c) < 2 for c in counts):
        return np.full((2, len(CHOICES)), np.nan)
    samples = np.mean([bootstrap_samples(c, rng, n) for c in counts], axis=0)
    q = 100 * (1 - level) / 2
    return np.percentile(samples, [q, 100 - q], axis=0)


# ---------------------------------------------------------------------------------------------------------------
# Agreement


def cohen_kappa(a: Sequence[str], b: Sequence[str], categories: Sequence[str] = CHOICES) -> float:
    """Cohen's kappa of two voters' votes on the same tasks (``a[i]``, ``b[i]`` one task): ``(p_o - p_e) /
    (1 - p_e)``, ``p_o`` the share of tasks they agree on, ``p_e = sum_k pa_k pb_k`` with each voter's own shares
    of the categories. ``nan`` when ``p_e == 1``."""
    a, b = list(a), list(b)
    if len(a) != len(b) or not a:
        raise ValueError(f"Cohen's kappa needs two equal, non-empty lists of votes, got {len(a)} and {len(b)}")
    index = {c: i for i, c in enumerate(categories)}
    unknown = sorted({*a, *b} - set(index))
    if unknown:
        raise ValueError(f"votes {unknown} are none of {list(categories)}")
    ia, ib = np.array([index[x] for x in a]), np.array([index[x] for x in b])
    k = len(categories)
    p_o = float(np.mean(ia == ib))
    p_e = float(np.bincount(ia, minlength=k) @ np.bincount(ib, minlength=k)) / len(a) ** 2
    return math.nan if math.isclose(p_e, 1.0) else (p_o - p_e) / (1 - p_e)


def fleiss_kappa(counts: np.ndarray) -> float:
    """Fleiss' kappa of ``counts (N, k)``: task ``i``'s number of votes for category ``j``, at least two votes per
    task (their number may differ). ``P_i = sum_j n_ij (n_ij - 1) / (n_i (n_i - 1))`` (the share of the task's
    ordered pairs of votes that agree), ``P = mean_i P_i``, ``p_j = sum_i n_ij / sum_i n_i``, ``P_e = sum_j p_j^2``,
    kappa ``(P - P_e) / (1 - P_e)``; ``nan`` when ``P_e == 1``."""
    counts = np.asarray(counts, np.float64)
    if counts.ndim != 2 or not len(counts):
        raise ValueError(f"Fleiss' kappa needs an (N, k) table of counts, got shape {counts.shape}")
    n = counts.sum(1)
    if (n < 2).any():
        raise ValueError(f"Fleiss' kappa needs two or more votes per task; task {int(np.argmax(n < 2))} has fewer")
    P = float(np.mean((counts * (counts - 1)).sum(1) / (n * (n - 1))))
    p = counts.sum(0) / n.sum()
    P_e = float(p @ p)
    return math.nan if math.isclose(P_e, 1.0) else (P - P_e) / (1 - P_e)


def agreement(votes: pd.DataFrame) -> tuple[str, float, int]:
    """``(kind, kappa, tasks)`` of the votes (module docstring): ``kind`` ``"Cohen"``, ``"Fleiss"`` or ``""`` (no
    task has two votes: kappa ``nan``), over the ``tasks`` with two or more votes."""
    per_task = votes.groupby("key")["voter"].nunique()
    keys = per_task.index[per_task >= 2]
    if not len(keys):
        return "", math.nan, 0
    shared = votes[votes["key"].isin(keys)]
    voters = sorted(set(shared["voter"]), key=str)
    if len(voters) == 2:
        by = shared.pivot(index="key", columns="voter", values="vote")
        return "Cohen", cohen_kappa(by[voters[0]], by[voters[1]]), len(keys)
    return "Fleiss", fleiss_kappa(vote_counts(shared, "key")), len(keys)


# ---------------------------------------------------------------------------------------------------------------
# The table


def tally(votes: pd.DataFrame, methods: Sequence[str], seed: int) -> pd.DataFrame:
    """The table: one row per category (sorted) and a ``mean`` row, with the numbers of frames, videos, voters and
    votes; ``<method>_pct``, ``<method>_lo``, ``<method>_hi`` for method A, method B and ``draw`` (percent,
    :func:`bootstrap_shares` over the videos; the bootstrap's stream ``hoi.seeding.rng(seed, "human_eval",
    "bootstrap", category)``, the mean's ``(..., "mean")``); ``kappa``, ``kappa_kind``, ``kappa_tasks``
    (:func:`agreement`)."""
    votes = _check_votes(votes)
    if len(methods) != 2:
        raise ValueError(f"a pairwise tally compares two methods, got {list(methods)}")
    if votes.empty:
        raise ValueError("no votes to tally")
    names = [*methods, "draw"]
    rows, per_video = [], []
    for category in sorted(set(votes["category"])):
        v = votes[votes["category"] == category]
        counts = vote_counts(v, "video")
        per_video.append(counts)
        rows.append(
            _row(
                category,
                v,
                counts.sum(0),
                bootstrap_shares([counts], make_rng(seed, "human_eval", "bootstrap", category)),
            )
        )
    mean = _row("mean", votes, None, bootstrap_shares(per_video, make_rng(seed, "human_eval", "bootstrap", "mean")))
    mean.update({f"{c}_pct": float(np.mean([r[f"{c}_pct"] for r in rows])) for c in CHOICES})
    table = pd.DataFrame([*rows, mean])
    return table.rename(columns={f"{c}_{s}": f"{n}_{s}" for c, n in zip(CHOICES, names) for s in ("pct", "lo", "hi")})


def _row(category: str, v: pd.DataFrame, counts: np.ndarray | None, interval: np.ndarray) -> dict:
    kind, kappa, tasks = agreement(v)
    row = {
        "category": category,
        "frames": int(v["key"].nunique()),
        "videos": int(v.groupby(["category", "video"]).ngroups),
        "voters": int(v["voter"].nunique()),
        "votes": len(v),
    }
    point = shares(counts) if counts is not None else np.full(len(CHOICES), np.nan)
    for j, c in enumerate(CHOICES):
        row |= {f"{c}_pct": 100 * point[j], f"{c}_lo": 100 * interval[0, j], f"{c}_hi": 100 * interval[1, j]}
    return row | {"kappa": kappa, "kappa_kind": kind, "kappa_tasks": tasks}


#: the kappas' names in the table's text
KAPPA_NAMES = {"Cohen": "Cohen's", "Fleiss": "Fleiss'"}
#: what the table says of each kind of voter
VOTER_NOTES = {
    "simulated": (
        "**Simulated voter, not people** (`hoi.synth.voter`): it votes for the reconstruction with the lower object "
        "translation error against the synthetic world's truth, and calls a draw within {margin} cm. Its votes are "
        "not evidence of what people prefer: they restate the translation column of the main table frame by frame. "
        "Its {overlap} voters are copies of one rule, so they agree by construction."
    ),
    "labelstudio": "Votes of people in Label Studio, blind to the methods (`docs/human_eval.md`).",
}


def _cell(row: Mapping, name: str) -> str:
    lo, hi = row[f"{name}_lo"], row[f"{name}_hi"]
    interval = "" if math.isnan(lo) else f" [{lo:.1f}, {hi:.1f}]"
    return f"{row[f'{name}_pct']:.1f}{interval}"


def tally_markdown(
    table: pd.DataFrame, methods: Sequence[str], voter: str, margin_cm: float | None, overlap: int
) -> str:
    """The human evaluation's section of ``metrics/summary.md``: the :func:`tally` table and what it means."""
    a, b = methods
    kinds = sorted({KAPPA_NAMES[k] for k in table["kappa_kind"] if k})
    lines = [
        f"## Human evaluation: {a} vs {b} (blind pairwise votes)",
        "",
        VOTER_NOTES[voter].format(margin="" if margin_cm is None else f"{margin_cm:g}", overlap=overlap),
        "",
        "Per test frame a voter sees the two reconstructions side by side, each the frame with it drawn over it and "
        "it alone from other viewpoints, in an order drawn per frame, and picks the better one or a draw (the paper's "
        "supplementary protocol). Shares of votes in %, with 95% intervals bootstrapped over videos (none with one "
        f"video); `mean`: the mean of the categories' shares. Agreement: {' / '.join(kinds) or 'no'} kappa over the "
        "tasks with two or more votes (A / B / draw).",
        "",
        f"| category | frames | videos | voters | votes | {a} better % | {b} better % | draw % | kappa |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        kappa = "-" if not r["kappa_kind"] else ("n/a" if math.isnan(r["kappa"]) else f"{r['kappa']:.2f}")
        kappa += f" ({r['kappa_kind']}, {r['kappa_tasks']} tasks)" if r["kappa_kind"] else ""
        lines.append(
            f"| {r['category']} | {r['frames']} | {r['videos']} | {r['voters']} | {r['votes']} | {_cell(r, a)} "
            f"| {_cell(r, b)} | {_cell(r, 'draw')} | {kappa} |"
        )
    return "\n".join(lines) + "\n"


def write_tally(
    votes: pd.DataFrame,
    methods: Sequence[str],
    voter: str,
    seed: int,
    margin_cm: float | None,
    overlap: int,
    out_md,
    out_csv,
    out_votes,
) -> pd.DataFrame:
    """:func:`tally` the votes; write its Markdown section, its CSV and the votes (the shuffle undone), each
    atomically. Returns the table."""
    if voter not in VOTER_NOTES:
        raise ValueError(f"unknown voter {voter!r}; expected one of {sorted(VOTER_NOTES)}")
    table = tally(votes, methods, seed)
    with atomic_path(out_votes) as tmp:
        votes.loc[:, list(VOTE_COLUMNS)].to_csv(tmp, index=False)
    with atomic_path(out_csv) as tmp:
        table.assign(voter=voter).to_csv(tmp, index=False)
    with atomic_path(out_md) as tmp:
        tmp.write_text(tally_markdown(table, methods, voter, margin_cm, overlap), encoding="utf-8")
    return table
