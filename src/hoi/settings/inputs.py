"""Each job's inputs as paths under the results root: what its settings need (:class:`hoi.settings.run.RunSettings`,
``.needs()``) and what the run's dataset holds (:class:`hoi.tables.Manifest`), turned into the files the workflow's
rules declare. The workflow (``workflow/rules/common.smk``) builds one :class:`JobInputs` and passes its methods to
the rules as input functions; every method that takes ``wc`` is one (Snakemake's wildcards).

The layout is the one ``docs/architecture.md`` describes: ``frames/{category}/{video}.parquet``,
``annotations/{category}/{split}/``, ``{subset}knn|flow|occlusion|fit/...`` (``subset``: the data-scale ablation's
``scale/n<N>/``, else empty) and the loop's ``loop/{category}/r{round}/`` (docs/loop.md). No test video is an input
of a job that learns (the KNN, the flows, the mean occlusion, the loop's training): the dry-run DAG tests check it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hoi.settings.run import RunSettings
from hoi.tables.manifest import Manifest, train_subset

#: a loop round's tables (docs/loop.md): the training job's labels and model, the prediction job's predictions,
#: state and review tasks
#: the loop's settings that only its test-frame rules read (the test tasks and the test annotations)
TEST_ONLY_LOOP_SETTINGS = ("test_maps",)
LOOP_ROUND_FILES = {
    "labels": "labels.parquet",
    "model": "model.pt",
    "predictions": "predictions.train.parquet",
    "predictions_test": "predictions.test.parquet",
    "state": "state.json",
    "tasks": "review.tasks.parquet",
}


@dataclass(frozen=True)
class JobInputs:
    """The run's input paths: the results root, the validated config, its settings and its dataset."""

    results: Path
    config: Mapping[str, Any]
    settings: RunSettings
    dataset: Manifest
    video_folder: str | None = None  # the producer's folder of a category's videos ({c}), or None: one file each

    def R(self, path: str) -> str:  # noqa: N802 - the rules' name for it
        """A path under the results root."""
        return str(self.results / path)

    # ---- the shared pieces

    def body(self, wc=None) -> dict[str, str]:
        """The licensed SMPL / SMPL-X model file (or folder) as an input of the jobs that build the body, if given."""
        path = self.config["body"]["model_path"]
        return {"body_model": path} if path else {}

    def frames(self, category: str, vids) -> list[str]:
        """The frames tables of ``vids`` (none where the dataset has no videos: imported annotations)."""
        if not self.dataset.has_videos(category):
            return []
        return [self.R(f"frames/{category}/{v}.parquet") for v in vids]

    def annotations(self, category: str, split: str) -> str:
        """A split's annotation tables, annotations/{category}/{split}/{video}.parquet (one job writes both)."""
        return self.R(f"annotations/{category}/{split}")

    def train_videos(self, category: str, subset: str = "") -> list[str]:
        """The train videos a model-building job reads: all, or the data-scale ablation's N (``scale/n<N>/``)."""
        train = self.dataset.videos(category, "train")
        if not subset:
            return train
        n = int(re.fullmatch(r"scale.n(\d+).", subset).group(1))
        return train_subset(train, n, self.config["seed"], category)

    def detections(self, category: str, vids) -> list[str]:
        """The detections tables the stages read for ``vids``: the producer's, or with data.object_annotation: loop
        the loop's annotations of each video's split (loop/{category}/{split}.detections.parquet)."""
        if self.settings.object_annotation != "loop":
            return self.dataset.detections(category, vids)
        split = dict(zip(self.dataset.videos(category), self.dataset.splits(category)))
        return [self.R(f"loop/{category}/{split[v]}.detections.parquet") for v in vids]

    def flow_path(self, variant: str | None, category: str, subset: str = "") -> str:
        """flow/{category}.pt, a variant's flow/{variant}/{category}.pt, or a data-scale {subset}flow/{category}.pt."""
        if variant is not None and subset:
            raise ValueError(
                f"config: data_scale.methods use the flow variant {variant!r}; "
                "the ablation trains the default flow only"
            )
        return self.R(f"{subset}flow/{category}.pt") if variant is None else self.R(f"flow/{variant}/{category}.pt")

    def _truth(self, category: str, vids, why: str) -> list[str]:
        return self.dataset.truth(category, vids, why)

    # ---- the stages' jobs

    def video(self, wc) -> dict[str, str]:
        """The frames job's input: the producer's folder of the category's videos, or the video's own file."""
        if self.video_folder:
            return {"videos": self.R(self.video_folder.format(c=wc.category))}
        return {"video": self.dataset.path(wc.category, wc.video)}

    def annotate(self, wc) -> dict[str, Any]:
        """Every video's frames, detections and, where the dataset has them, truth (in the order of params.videos)."""
        c = wc.category
        vids = self.dataset.videos(c)
        inputs = {"frames": self.frames(c, vids), "detections": self.detections(c, vids)}
        truth = {"truth": self._truth(c, vids, "")} if self.dataset.has_truth(c, vids) else {}
        return self.body() | inputs | truth

    def knn(self, wc) -> dict[str, Any]:
        """The train videos' annotations and frames (the gallery), and their truth where the grouping needs it or
        the dataset has it (purity)."""
        variant, c = getattr(wc, "knn_variant", None), wc.category
        train = self.train_videos(c, getattr(wc, "subset", ""))
        inputs = {"annotations": self.annotations(c, "train"), "frames": self.frames(c, train)}
        if self.settings.knn(c, variant).needs()["truth"] or self.dataset.has_truth(c, train):
            inputs["truth"] = self._truth(c, train, f"the knn grouping {variant or ''}".strip())
        return inputs

    def flow(self, wc, variant: str | None = None) -> dict[str, Any]:
        """The KNN grouping its supervision trains on, the train videos' annotations and frames (the crops) and,
        where it needs them, their truth. No test video: the flow validates on held-out train videos."""
        c, subset = wc.category, getattr(wc, "subset", "")
        needs, train = self.settings.flow(c, variant).needs(), self.train_videos(c, subset)
        inputs = {
            "knn": self.R(f"knn/{needs['knn']}/{c}.parquet") if needs["knn"] else self.R(f"{subset}knn/{c}.parquet"),
            "train": self.annotations(c, "train"),
            "frames": self.frames(c, train),
        }
        if needs["truth"]:
            inputs["truth"] = self._truth(c, train, f"flow {' and '.join(needs['truth'])}")
        if self.config["flow"].get("encoder_weights"):  # a ResNet encoder's pretrained start: an input, never a param
            inputs["encoder_weights"] = self.config["flow"]["encoder_weights"]
        return inputs

    def flow_variant(self, wc) -> dict[str, Any]:
        """A flow variant's inputs (:meth:`flow` with ``wc.variant``)."""
        return self.flow(wc, wc.variant)

    def _method_files(self, wc, split: str, vids, subset: str, why: str, job=None) -> dict[str, Any]:
        """The flow, frames, mean occlusion maps and truth a method's fit of ``vids`` needs (``job``: the fit's
        :class:`~hoi.settings.run.FitJob`, the method's own by default)."""
        c, job = wc.category, job or self.settings.fit(wc.method, wc.category)
        paths = {
            "flow": lambda: self.flow_path(job.flow.variant, c, subset),
            "frames": lambda: self.frames(c, vids),
            "mean": lambda: self.R(f"{subset}occlusion/{c}.mean.npz"),
            "truth": lambda: self._truth(c, vids, why),
        }
        needs = job.needs()
        return {k: path() for k, path in paths.items() if needs.get(k)}

    def fit(self, wc) -> dict[str, Any]:
        """The test videos' annotations and detections, and the flow, frames, mean maps or truth the method needs."""
        c, test = wc.category, self.dataset.videos(wc.category, "test")
        inputs = {**self.body(), "annotations": self.annotations(c, "test"), "detections": self.detections(c, test)}
        why = f"fit method {wc.method!r} (an oracle)"
        return inputs | self._method_files(wc, "test", test, wc.subset, why) | self.tuning_choice(wc)

    def tuning_choice(self, wc) -> dict[str, str]:
        """With ``fit.tuning.enabled``, a tuned method's choice ``tuning/{method}.json``, which its fits and their
        metrics read (:func:`hoi.settings.tuning.tuned_settings`); nothing for a method without a grid."""
        return {"tuning": self.R(f"tuning/{wc.method}.json")} if wc.method in self.settings.tuned_methods() else {}

    def tuning_fit(self, wc) -> dict[str, Any]:
        """A tuning fit's inputs: :meth:`validation_fit`'s, with the needs of the method's settings under setting
        ``wc.setting`` of its grid. No test video."""
        return self._held_out_fit(wc, self.settings.tuning_fit(wc.method, int(wc.setting), wc.category))

    def tuning_records(self, wc) -> list[str]:
        """A method's choice reads every tuning fit's record: each setting of its grid on each category."""
        n = len(self.settings.tuning_grid(wc.method))
        cats = self.config["categories"]
        return [self.R(f"tuning/fit/{wc.method}/s{i}/{c}.json") for i in range(n) for c in cats]

    def validation_fit(self, wc) -> dict[str, Any]:
        """A method's fit of the default flow's held-out train videos: the train split's tables (the job reads the
        held-out videos' only), the default flow (its metadata names them), and the method's flow, frames and mean
        maps. No test video."""
        return self._held_out_fit(wc, self.settings.fit(wc.method, wc.category))

    def _held_out_fit(self, wc, job) -> dict[str, Any]:
        """:meth:`validation_fit`'s inputs, with the flow, frames and mean maps that ``job``'s settings need."""
        c, train = wc.category, self.train_videos(wc.category)
        inputs = {
            **self.body(),
            "annotations": self.annotations(c, "train"),
            "detections": self.detections(c, train),
            "truth": self._truth(c, train, "the validation fits (the held-out train videos' scores)"),
            "reference_flow": self.flow_path(None, c),
        }
        files = self._method_files(wc, "train", train, "", "", job)
        files.pop("truth", None)  # the held-out videos' truth is already an input
        return inputs | files

    def metric_settings(self, wc) -> dict[str, Any]:
        """The settings the tables select a record's rows by (with the data-scale subset's number of train videos)."""
        train = len(self.train_videos(wc.category, wc.subset)) if wc.subset else None
        return self.settings.fit(wc.method, wc.category).table_settings(train)

    def _split_files(self, category: str, split: str, vids, prefix: str = "") -> dict[str, Any]:
        return {
            f"{prefix}annotations": self.annotations(category, split),
            f"{prefix}frames": self.frames(category, vids),
            f"{prefix}detections": self.detections(category, vids),
        }

    def prior_diagnosis(self, wc) -> dict[str, Any]:
        """The flows the ladder's methods use and the test frames (their truth); with the train frames' truth (the
        synthetic world), each flow's landscape on its own train frames."""
        c = wc.category
        test, train = self.dataset.videos(c, "test"), self.train_videos(c)
        inputs = {
            "flows": [self.flow_path(v, c) for v in self.settings.diagnosis_flows(c).values()],
            **self._split_files(c, "test", test),
            "truth": self._truth(c, test, "the prior diagnosis"),
        }
        if self.dataset.has_truth(c, train):
            inputs |= {**self._split_files(c, "train", train, "train_"), "train_truth": self._truth(c, train, "")}
        return inputs

    def prior_references(self, wc) -> dict[str, Any]:
        """The reference rungs' inputs: both splits' tables, the default flow and mean maps, the test truth and,
        where the dataset has it, the train truth (the true-layout landscape)."""
        c = wc.category
        test, train = self.dataset.videos(c, "test"), self.train_videos(c)
        return {
            **self.body(),
            **self._split_files(c, "test", test, "test_"),
            **self._split_files(c, "train", train, "train_"),
            "flow": self.R(f"flow/{c}.pt"),
            "mean": self.R(f"occlusion/{c}.mean.npz"),
            "test_truth": self._truth(c, test, "the prior diagnosis's reference rungs"),
            **({"train_truth": self._truth(c, train, "")} if self.dataset.has_truth(c, train) else {}),
        }

    # ---- the human-in-the-loop object annotation (workflow/rules/loop.smk, docs/loop.md)

    @property
    def loop_rounds(self) -> int:
        return int(self.config["loop"]["max_rounds"])

    def loop_settings(self, category: str) -> dict[str, Any]:
        """The loop's settings of a category, with the manifest's per-video cameras."""
        return self.settings.loop(category) | self.dataset.cameras(category)

    def loop_round_settings(self, category: str) -> dict[str, Any]:
        """:meth:`loop_settings` less what only the test frames read (``test_maps``): the params of the train
        rounds' rules (start, train, predict), so that switching the test maps reruns no train round."""
        return {k: v for k, v in self.loop_settings(category).items() if k not in TEST_ONLY_LOOP_SETTINGS}

    def loop_round(self, category: str, r: int) -> dict[str, str]:
        """A round's tables (:data:`LOOP_ROUND_FILES`)."""
        return {k: self.R(f"loop/{category}/r{r}/{f}") for k, f in LOOP_ROUND_FILES.items()}

    def loop_tasks(self, category: str, stage: str) -> str:
        """The tasks the annotator answers at ``stage`` (r<N> or test): round 0's random clicks, a round's review of
        the one before's predictions, the test frames' clicks (test_maps: labelled)."""
        if stage == "test":
            return self.R(f"loop/{category}/test.tasks.parquet")
        r = int(stage[1:])
        if r == 0:
            return self.R(f"loop/{category}/start.tasks.parquet")
        return self.R(f"loop/{category}/r{r - 1}/review.tasks.parquet")

    def loop_export(self, category: str, stage: str) -> str:
        """Where a person puts a round's Label Studio export: loop.exports/{category}/{stage}.json."""
        if not self.config["loop"]["exports"]:
            raise ValueError("config: loop.annotator labelstudio needs loop.exports, the folder of each round's export")
        return str(Path(self.config["loop"]["exports"]) / category / f"{stage}.json")

    def loop_answers(self, wc) -> dict[str, Any]:
        """The annotator's inputs: the tasks, and the simulated person's world tables, or the Label Studio export
        (where a person has put it)."""
        c = wc.category
        inputs: dict[str, Any] = {"tasks": self.loop_tasks(c, wc.stage)}
        if self.config["loop"]["annotator"] == "simulated":
            vids = self.dataset.videos(c)
            inputs |= {
                "detections": self.dataset.detections(c, vids),
                "truth": self._truth(c, vids, "the simulated reviewer"),
            }
        elif Path(self.loop_export(c, wc.stage)).exists():
            inputs["export"] = self.loop_export(c, wc.stage)
        return inputs

    def loop_train(self, wc) -> dict[str, Any]:
        """A round's training job: the train split's loop inputs and frames, the round's answers and the round
        before's labels, model, train predictions and state. Nothing of a test video."""
        c, r = wc.category, int(wc.round)
        inputs = {
            "train": self.R(f"loop/{c}/inputs/train.parquet"),
            "frames": self.frames(c, self.dataset.videos(c, "train")),
            "answers": self.R(f"loop/{c}/r{r}/answers.parquet"),
        }
        if r > 0:
            before = self.loop_round(c, r - 1)
            inputs |= {f"previous_{k}": before[k] for k in ("labels", "model", "predictions", "state")}
        return inputs

    def loop_predict(self, wc) -> dict[str, Any]:
        """A round's prediction job: its model and labels, both splits' loop inputs and frames, its answers and the
        round before's train predictions, test predictions, review tasks and state."""
        c, r = wc.category, int(wc.round)
        here = self.loop_round(c, r)
        inputs = {
            "model": here["model"],
            "labels": here["labels"],
            "train": self.R(f"loop/{c}/inputs/train.parquet"),
            "test": self.R(f"loop/{c}/inputs/test.parquet"),
            "frames": self.frames(c, self.dataset.videos(c)),
            "answers": self.R(f"loop/{c}/r{r}/answers.parquet"),
        }
        if r > 0:
            before = self.loop_round(c, r - 1)
            inputs |= {f"previous_{k}": before[k] for k in ("predictions", "predictions_test", "tasks", "state")}
        return inputs

    def loop_annotations(self, wc) -> dict[str, Any]:
        """The merge's inputs: the producer's detections of the split, the last round's labels and predictions, and
        with test_maps: labelled the test frames' clicks."""
        c, last = wc.category, self.loop_rounds - 1
        vids = self.dataset.videos(c, wc.split)
        inputs = {
            "detections": self.dataset.detections(c, vids),
            "labels": self.R(f"loop/{c}/r{last}/labels.parquet"),
            "predictions": self.R(f"loop/{c}/r{last}/predictions.{wc.split}.parquet"),
            "inputs": self.R(f"loop/{c}/inputs/{wc.split}.parquet"),
            "frames": self.frames(c, vids),
        }
        if self.config["loop"]["test_maps"] == "labelled" and wc.split == "test":
            inputs["test_answers"] = self.R(f"loop/{c}/test/answers.parquet")
        return inputs

    def loop_metrics(self, wc) -> dict[str, Any]:
        """The loop's scoring (synthetic world): every round's tables, the merged detections and the truth."""
        c, rounds = wc.category, range(self.loop_rounds)
        return {
            "states": [self.R(f"loop/{c}/r{r}/state.json") for r in rounds],
            "tasks": [self.loop_tasks(c, f"r{r}") for r in rounds],
            "answers": [self.R(f"loop/{c}/r{r}/answers.parquet") for r in rounds],
            "train": self.R(f"loop/{c}/train.detections.parquet"),
            "test": self.R(f"loop/{c}/test.detections.parquet"),
            "truth": self._truth(c, self.dataset.videos(c), "the loop's metrics"),
        }
