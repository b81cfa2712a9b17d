"""The human evaluation's rounds as Label Studio sees them (the paper's supplementary "Human Evaluation on
WildHOI-test"): blind pairwise votes between two methods' reconstructions of the same test frames, the round's
formats, and its export read back with the shuffle undone. :mod:`hoi.metrics.human_eval_round` writes a round;
:mod:`hoi.metrics.human_eval` counts the votes.

**A round** (``human_eval/{category}/round/``), one task per frame both methods fitted:

- ``tasks.json``, the Label Studio import: a task's data is ``{key, left, right}``, a random key and the URLs of
  the two images (one per method: the frame with the reconstruction drawn over it and the reconstruction alone
  from other views, with cameras placed from the two fitted bodies, :mod:`hoi.viz.views`); nothing a voter sees
  names a method or a frame: the images' file names and the keys are random hex, the images JPEGs with no
  metadata, both methods drawn in the same colours, the tasks in a random order;
- ``tasks.xml``, :func:`pairwise_label_config`: the two images side by side, the choice left / right / draw;
- ``project.json``, the project's settings (:data:`PROJECT`; ``maximum_annotations``: the voters per task), which
  ``python -m hoi.review push`` applies;
- ``images/``.

**The key** (``human_eval/{category}/key.json``, beside the round's folder and never served to voters: Label
Studio serves only the files of the round's ``images/`` storage) maps each task to its video, frame and (left
method, right method), with the seed the order was drawn from and the methods (:func:`read_key`).

**The votes** (:func:`read_votes`): a Label Studio JSON export of the round (or the simulated voter's,
:mod:`hoi.synth.voter`), one vote per task and voter (a voter's latest annotation that was not skipped,
:func:`hoi.review.tasks.annotations_of`), mapped back through the key to ``A`` (method A better), ``B`` or
``draw``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import pandas as pd

from hoi.review.tasks import annotations_of, choice_of, load_export, task_key

__all__ = [
    "DRAW",
    "LEFT",
    "RIGHT",
    "SIDES",
    "VOTE",
    "EvalPlan",
    "pairwise_label_config",
    "read_key",
    "read_votes",
]

#: the labelling config's names: the two images (task data fields) and the choice
LEFT, RIGHT, DRAW = "left", "right", "draw"
VOTE = "vote"
SIDES = (LEFT, RIGHT, DRAW)
#: Label Studio's project settings of a round, beside ``maximum_annotations`` (the voters per task)
PROJECT = {"sampling": "Uniform sampling", "overlap_cohort_percentage": 100, "show_overlap_first": True}
KEY_VERSION = 1


def pairwise_label_config() -> str:
    """The labelling config (XML) of a pairwise vote: the two images (``$left``, ``$right``) side by side and one
    required single choice named ``vote``: ``left``, ``right`` or ``draw``."""
    hint = {
        LEFT: "the left reconstruction is better",
        RIGHT: "the right reconstruction is better",
        DRAW: "they look alike, or both fail",
    }
    choices = "".join(f"<Choice value={quoteattr(v)} hint={quoteattr(hint[v])}/>" for v in SIDES)
    image = '<View style="flex: 1;"><Header value="{t}" size="5"/><Image name="{n}" value="${n}" zoom="true"/></View>'
    return (
        "<View>\n"
        '  <Header value="Which reconstruction of the person and the object is better? Each image: the frame with '
        "the reconstruction drawn over it, then the reconstruction alone from other viewpoints. Choose draw when "
        'they look alike or both fail."/>\n'
        '  <View style="display: flex; gap: 8px;">\n'
        f"    {image.format(t='Left', n=LEFT)}\n"
        f"    {image.format(t='Right', n=RIGHT)}\n"
        "  </View>\n"
        f'  <Choices name="{VOTE}" toName="{LEFT}" choice="single" required="true" showInline="true"\n'
        '           requiredMessage="Choose left, right or draw">'
        f"{choices}</Choices>\n"
        "</View>\n"
    )


# ---------------------------------------------------------------------------------------------------------------
# The plan: what the config asks for (workflow/rules/human_eval.smk)


@dataclass(frozen=True)
class EvalPlan:
    """The config's ``human_eval`` section, checked against the run's config.

    Attributes:
        enabled: the summary includes the tally.
        methods: method A and method B (``fit.methods`` names).
        categories: the categories evaluated (the run's, by default).
        voter: ``simulated`` or ``labelstudio``.
        exports_folder: with ``labelstudio``, the folder of each category's export ``{category}.json``.
        margin_cm: the simulated voter's draw margin.
        settings: the round's settings (its job's params): ``methods, seed, views, size, max_frames, overlap``.
    """

    enabled: bool
    methods: tuple[str, str]
    categories: tuple[str, ...]
    voter: str
    exports_folder: str | None
    margin_cm: float
    settings: dict

    @classmethod
    def of_config(cls, config: Mapping[str, Any]) -> EvalPlan:
        """The plan of a validated config (ValueError naming the setting for methods that are not fit methods,
        categories that are not the run's)."""
        he = config["human_eval"]
        methods = tuple(he["methods"])
        unknown = [m for m in methods if m not in config["fit"]["methods"]]
        if unknown:
            raise ValueError(f"config: human_eval.methods {unknown} are not in fit.methods")
        if len(set(methods)) != 2 or "draw" in methods:
            raise ValueError(f"config: human_eval.methods must be two different methods, got {list(methods)}")
        categories = tuple(he["categories"] or config["categories"])
        outside = [c for c in categories if c not in config["categories"]]
        if outside:
            raise ValueError(f"config: human_eval.categories {outside} are not categories of the run")
        seed = config["seed"] if he["seed"] is None else he["seed"]
        keys = ("views", "size", "max_frames", "overlap")
        settings = {"methods": list(methods), "seed": int(seed), **{k: he[k] for k in keys}}
        return cls(
            he["enabled"], methods, categories, he["voter"], he["exports"], float(he["draw_margin_cm"]), settings
        )

    def tally_settings(self) -> dict:
        """The tally's settings (its job's params): ``methods, voter, seed, overlap`` and the simulated voter's
        ``margin_cm`` (``None`` for people), which the table states."""
        margin = self.margin_cm if self.voter == "simulated" else None
        keys = {"seed": self.settings["seed"], "overlap": self.settings["overlap"]}
        return {"methods": list(self.methods), "voter": self.voter, **keys, "margin_cm": margin}

    def export_path(self, category: str) -> str:
        """Where a person puts a category's Label Studio export: ``human_eval.exports/{category}.json``."""
        if not self.exports_folder:
            raise ValueError("config: human_eval.voter labelstudio needs human_eval.exports, the folder of the exports")
        return str(Path(self.exports_folder) / f"{category}.json")

    def waiting(self, rounds: Mapping[str, str]) -> FileNotFoundError:
        """The error of a tally whose people's votes are not all exported yet: what to do for each category of
        ``rounds`` (``{category: its round's folder}``)."""
        todo = "; ".join(f"{c}: {r} -> {self.export_path(c)}" for c, r in rounds.items())
        return FileNotFoundError(
            "the human evaluation waits for people: push each round to Label Studio (python -m hoi.review push "
            "<round> --title ...; it prints the project id), let the voters vote, and export the project as JSON "
            f"(python -m hoi.review pull <project id> --out <export>), then run the workflow again ({todo}; "
            "docs/human_eval.md)"
        )

    def exports(self, results: str | os.PathLike) -> dict[str, str]:
        """The tally's exports, ``{export_<category>: path}``: the simulated voter's
        (``<results>/human_eval/{category}/export.json``), or those a person has put at :meth:`export_path` (the
        tally names the ones still missing)."""
        if self.voter == "simulated":
            return {f"export_{c}": str(Path(results) / f"human_eval/{c}/export.json") for c in self.categories}
        paths = {f"export_{c}": self.export_path(c) for c in self.categories}
        return {k: p for k, p in paths.items() if os.path.exists(p)}

    def round_frames(self, category: str, frames: Sequence[str]) -> list[str]:
        """The frames tables a round draws the reconstructions over (the test videos'); ValueError when the dataset
        has none (no video files)."""
        if not frames:
            raise ValueError(
                f"human_eval: {category} has no video frames to draw the reconstructions over (the dataset has no "
                "video files); a round needs the test videos' frames"
            )
        return list(frames)

    def metric_frames(self, category: str, has_truth: bool) -> list[str]:
        """The simulated voter's per-frame errors, ``metrics/{method}/{category}.frames.csv`` of both methods (under
        the results root); ValueError when the test videos have no truth, so no metrics to vote by."""
        if not has_truth:
            raise ValueError(
                f"human_eval.voter simulated: {category} has no truth for its test videos, so no metrics to vote by "
                "(the simulated voter runs on the synthetic world); set human_eval.voter: labelstudio"
            )
        return [f"metrics/{m}/{category}.frames.csv" for m in self.methods]


# ---------------------------------------------------------------------------------------------------------------
# The key and the votes


def read_key(path: str | os.PathLike) -> dict:
    """A round's key (:func:`hoi.metrics.human_eval_round.write_eval_round`); ValueError naming the file when it
    is not one."""
    try:
        key = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a readable human-evaluation key ({e})") from None
    missing = [k for k in ("version", "category", "methods", "seed", "tasks") if k not in key]
    if missing or key.get("version") != KEY_VERSION:
        raise ValueError(f"{path}: not a human-evaluation key of version {KEY_VERSION} (missing {missing})")
    for t in key["tasks"]:
        if {t.get(LEFT), t.get(RIGHT)} != set(key["methods"]):
            raise ValueError(f"{path}: task {t.get('key')!r} does not show the methods {key['methods']}")
    return key


def _voter(annotation: Mapping, where: str):
    who = annotation.get("completed_by")
    if isinstance(who, Mapping):  # an export with completed_by expanded
        who = who.get("email") or who.get("id")
    if who is None or who == "":
        raise ValueError(f"{where}: annotation {annotation.get('id')!r} has no completed_by, so no voter")
    return who


def read_votes(export: str | os.PathLike | Sequence[Mapping], key_path: str | os.PathLike) -> pd.DataFrame:
    """The votes of a round's Label Studio export, the shuffle undone (module docstring).

    Returns:
        One row per (task, voter) who voted: ``category, video, frame_id, key, voter, side, vote`` (``side`` as
        voted: left / right / draw; ``vote``: ``A``, ``B`` or ``draw``), in the key's task order.

    Raises:
        ValueError, naming the export: a task of another round (a key the round lacks, or images other than the
        key's), a task of the round with no annotation yet (the round is not finished), a vote that is none of
        left / right / draw, an annotation without a vote or a voter.
    """
    key = read_key(key_path)
    a, b = key["methods"]
    by_key = {t["key"]: t for t in key["tasks"]}
    tasks, source = load_export(export)
    votes, seen, annotated = [], set(), set()
    for i, task in enumerate(tasks):
        try:
            k = task_key(task)
        except ValueError as e:
            raise ValueError(f"{source}: task {i}: {e}") from None
        where = f"{source}: task {task.get('id')!r} (key {k!r})"
        if k not in by_key:
            raise ValueError(f"{where}: not a task of the round in {key_path}")
        if k in seen:
            raise ValueError(f"{where}: the task appears twice")
        seen.add(k)
        entry = by_key[k]
        data = task.get("data") or {}
        for side in (LEFT, RIGHT):
            if not str(data.get(side, "")).endswith("/" + entry["images"][side]):
                raise ValueError(
                    f"{where}: its {side} image {data.get(side)!r} is not the key's {entry['images'][side]}"
                )
        by_voter: dict[Any, list] = {}
        for ann in task.get("annotations") or ():
            annotated.add(k)
            by_voter.setdefault(_voter(ann, where), []).append(ann)
        for voter, anns in by_voter.items():
            ann = annotations_of({"annotations": anns})
            if ann.get("was_cancelled") or ann.get("skipped"):
                continue  # skipped: no vote
            try:
                side = choice_of(ann.get("result") or [], VOTE)
            except ValueError as e:
                raise ValueError(f"{where}, annotation {ann.get('id')!r}: {e}") from None
            if side not in SIDES:
                raise ValueError(f"{where}, annotation {ann.get('id')!r}: the vote {side!r} is none of {list(SIDES)}")
            vote = DRAW if side == DRAW else ("A" if entry[side] == a else "B")
            votes.append((key["category"], entry["video"], int(entry["frame_id"]), k, voter, side, vote))
    unvoted = [k for k in by_key if k not in annotated]
    if unvoted:
        raise ValueError(
            f"{source}: the round is not finished: {len(unvoted)} of its {len(by_key)} tasks have no annotation "
            f"yet ({unvoted[:5]})"
        )
    order = {k: n for n, k in enumerate(by_key)}
    table = pd.DataFrame(votes, columns=["category", "video", "frame_id", "key", "voter", "side", "vote"])
    return table.sort_values("key", key=lambda s: s.map(order), kind="stable").reset_index(drop=True)
