# The workflow's helpers: the validated config, the run's dataset and settings (decided by the library: hoi.data.sources,
# hoi.settings.run), and the paths under the results root that each job's needs turn into.
import os
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))  # the library, also when not pip-installed

import hoi.config
import hoi.data.sources
import hoi.objects
import hoi.scheduling
import hoi.settings.knn
import hoi.tracking
import hoi.warmstart
from hoi.settings.run import RunSettings

hoi.scheduling.one_pending_wakeup()  # Snakemake's rate limiter otherwise wakes its loop once per finished job per s

# Validate before any job runs: a bad config fails here with the schema's message.
_validated = hoi.config.validate_config(config, Path(workflow.basedir) / "workflow/schemas/config.schema.yaml")
config.clear()
config.update(_validated)

RESULTS = Path(config["results"])
CATEGORIES = list(config["categories"])
SETTINGS = RunSettings(config)  # every job's settings and needs (checks the methods' names)
FIT = config["fit"]
TRACKING = hoi.tracking.WorkflowTracking.of_run(RESULTS, config["tracking"])  # where the jobs' records go
# the jobs' warm interpreter (local execution): torch, Anny and hoi imported, the body built, once per run
WARM = hoi.warmstart.WarmStart.of_workflow(
    Path(workflow.basedir) / "workflow/scripts", config["body"], RESULTS / "logs/warm_start.log"
)


wildcard_constraints:
    category="|".join(CATEGORIES),
    video=r"[A-Za-z0-9_\-\.]+",
    split="train|test",
    round=r"[0-9]+",
    stage=r"r[0-9]+|test",
    # the train subset of the data-scale ablation: "" (all train videos) or scale/n<N>/ (the first N of a seeded
    # order of the train videos); it prefixes the paths of the stages that learn from train videos and of the fits
    subset=r"(|scale/n[0-9]+/)",


def R(path):
    """A path under the results root."""
    return str(RESULTS / path)


#: the body model in params: only what changes results (its kind); a licensed model file is an input
#: (body_inputs) and Anny's asset cache a place, read from the config by the jobs
BODY = {"kind": config["body"]["kind"]}
if BODY["kind"] != "anny" and not config["body"]["model_path"]:
    raise ValueError(
        f"config: body.kind {BODY['kind']!r} needs body.model_path, your licensed {BODY['kind'].upper()} model file"
    )


def body_inputs(wildcards=None):
    """The licensed SMPL / SMPL-X model file (or folder) as an input of the jobs that build the body, when given."""
    return {"body_model": config["body"]["model_path"]} if config["body"]["model_path"] else {}


# ---- the dataset, chosen once by data.source (hoi.data.sources: the producer's checks, the videos of each category
# and their splits, where the producer writes): a manifest (hoi.tables.manifest); every other rule is source-blind.
SOURCE = hoi.data.sources.check_source(config)
DATASET = hoi.data.sources.run_dataset(config, RESULTS)
VIDEO_FOLDER = hoi.data.sources.VIDEO_FOLDERS.get(SOURCE)
WORLD, IMPORTED_ANNOTATIONS = SOURCE == "synthetic", SOURCE == "wildhoi"
if SOURCE == "behave":
    # import_behave writes each object's template (behave/objects/{category}.npz), which every job finds through
    # $HOI_OBJECT_TEMPLATES (jobs inherit the environment; a job that reads a template also reads a table
    # import_behave wrote, so a new template reruns it)
    os.environ[hoi.objects.TEMPLATES_ENV] = str(Path(R("behave/objects")).resolve())
videos, truth_files, producer_detections = DATASET.videos, DATASET.truth, DATASET.detections


# ---- the object annotation the stages read (data.object_annotation): the producer's clicks, or the loop's tables
class LoopPlan:
    """The loop's rounds and settings (hoi.settings.run.RunSettings.loop; rules in workflow/rules/loop.smk)."""

    rounds = int(config["loop"]["max_rounds"])

    @staticmethod
    def settings(category):
        return SETTINGS.loop(category) | DATASET.cameras(category)  # with the manifest's per-video cameras


LOOP = LoopPlan()


def detections_files(category, vids):
    """The detections tables the stages read for ``vids``: the producer's, or with data.object_annotation: loop the
    loop's annotations of each video's split (loop/{category}/{split}.detections.parquet)."""
    if SETTINGS.object_annotation != "loop":
        return producer_detections(category, vids)
    split = dict(zip(videos(category), DATASET.splits(category)))
    return [R(f"loop/{category}/{split[v]}.detections.parquet") for v in vids]


def loop_tasks_path(category, stage):
    """The tasks the annotator answers at ``stage`` (r<N> or test): round 0's random clicks, a round's review of the
    one before's predictions, the test frames' clicks (test_maps: labelled)."""
    if stage == "test":
        return R(f"loop/{category}/test.tasks.parquet")
    r = int(stage[1:])
    return R(f"loop/{category}/start.tasks.parquet") if r == 0 else R(f"loop/{category}/r{r - 1}/review.tasks.parquet")


def loop_answer_inputs(wc):
    """The annotator's inputs: the tasks, and the simulated person's world tables, or the Label Studio export."""
    inputs = {"tasks": loop_tasks_path(wc.category, wc.stage)}
    if config["loop"]["annotator"] == "simulated":
        vids = videos(wc.category)
        inputs |= {
            "detections": producer_detections(wc.category, vids),
            "truth": truth_files(wc.category, vids, "the simulated reviewer"),
        }
    elif os.path.exists(loop_export_path(wc.category, wc.stage)):  # a person's answers: the round's export
        inputs["export"] = loop_export_path(wc.category, wc.stage)
    return inputs


def loop_export_path(category, stage):
    """Where a person puts a round's Label Studio export: loop.exports/{category}/{stage}.json."""
    if not config["loop"]["exports"]:
        raise ValueError("config: loop.annotator labelstudio needs loop.exports, the folder of each round's export")
    return str(Path(config["loop"]["exports"]) / category / f"{stage}.json")


def loop_round_paths(category, r):
    """A round's tables: the training job's labels and model, the prediction job's predictions, state and tasks."""
    files = {
        "labels": "labels.parquet",
        "model": "model.pt",
        "predictions": "predictions.train.parquet",
        "predictions_test": "predictions.test.parquet",
        "state": "state.json",
        "tasks": "review.tasks.parquet",
    }
    return {k: R(f"loop/{category}/r{r}/{f}") for k, f in files.items()}


def loop_train_inputs(wc):
    """A round's training job: the train split's loop inputs and frames, the round's answers and the round before's
    labels, train predictions and state. Nothing of a test video."""
    c, r = wc.category, int(wc.round)
    inputs = {
        "train": R(f"loop/{c}/inputs/train.parquet"),
        "frames": frames_files(c, videos(c, "train")),
        "answers": R(f"loop/{c}/r{r}/answers.parquet"),
    }
    if r > 0:
        before = loop_round_paths(c, r - 1)
        inputs |= {f"previous_{k}": before[k] for k in ("labels", "model", "predictions", "state")}
    return inputs


def loop_predict_inputs(wc):
    """A round's prediction job: its model and labels, both splits' loop inputs and frames, its answers and the round
    before's train predictions, test predictions, review tasks and state."""
    c, r = wc.category, int(wc.round)
    here = loop_round_paths(c, r)
    inputs = {
        "model": here["model"],
        "labels": here["labels"],
        "train": R(f"loop/{c}/inputs/train.parquet"),
        "test": R(f"loop/{c}/inputs/test.parquet"),
        "frames": frames_files(c, videos(c)),
        "answers": R(f"loop/{c}/r{r}/answers.parquet"),
    }
    if r > 0:
        before = loop_round_paths(c, r - 1)
        inputs |= {f"previous_{k}": before[k] for k in ("predictions", "predictions_test", "tasks", "state")}
    return inputs


def loop_annotation_inputs(wc):
    """The merge's inputs: the producer's detections of the split, the last round's labels and predictions, and
    with test_maps: labelled the test frames' clicks."""
    c, last = wc.category, LOOP.rounds - 1
    vids = videos(c, wc.split)
    inputs = {
        "detections": producer_detections(c, vids),
        "labels": R(f"loop/{c}/r{last}/labels.parquet"),
        "predictions": R(f"loop/{c}/r{last}/predictions.{wc.split}.parquet"),
        "inputs": R(f"loop/{c}/inputs/{wc.split}.parquet"),
        "frames": frames_files(c, vids),
    }
    if config["loop"]["test_maps"] == "labelled" and wc.split == "test":
        inputs["test_answers"] = R(f"loop/{c}/test/answers.parquet")
    return inputs


def loop_metric_inputs(wc):
    """The loop's scoring (synthetic world): every round's tables, the merged detections and the truth."""
    c = wc.category
    rounds = range(LOOP.rounds)
    return {
        "states": [R(f"loop/{c}/r{r}/state.json") for r in rounds],
        "tasks": [loop_tasks_path(c, f"r{r}") for r in rounds],
        "answers": [R(f"loop/{c}/r{r}/answers.parquet") for r in rounds],
        "train": R(f"loop/{c}/train.detections.parquet"),
        "test": R(f"loop/{c}/test.detections.parquet"),
        "truth": truth_files(c, videos(c), "the loop's metrics"),
    }


def video_input(wildcards):
    """The frames job's input: the producer's folder of the category's videos, or the video's own file."""
    if VIDEO_FOLDER:
        return {"videos": R(VIDEO_FOLDER.format(c=wildcards.category))}
    return {"video": DATASET.path(wildcards.category, wildcards.video)}


def frames_files(category, vids):
    return [R(f"frames/{category}/{v}.parquet") for v in vids] if DATASET.has_videos(category) else []


def annotations_dir(category, split):
    """A split's annotation tables, annotations/{category}/{split}/{video}.parquet (one job writes both splits)."""
    return R(f"annotations/{category}/{split}")


def train_videos(category, subset=""):
    """The train videos a model-building job reads: all, or the data-scale ablation's N (``subset`` scale/n<N>/)."""
    train = videos(category, "train")
    if not subset:
        return train
    n = int(re.fullmatch(r"scale.n(\d+).", subset).group(1))
    return hoi.data.sources.train_subset(train, n, config["seed"], category)


# ---- each job's inputs: what its settings need (SETTINGS.<stage>(...).needs()) as paths


def annotate_inputs(wc):
    """Every video's frames, detections and, where the dataset has them, truth (in the order of params.videos)."""
    vids = videos(wc.category)
    inputs = {"frames": frames_files(wc.category, vids), "detections": detections_files(wc.category, vids)}
    truth = {"truth": truth_files(wc.category, vids, "")} if DATASET.has_truth(wc.category, vids) else {}
    return body_inputs() | inputs | truth


def knn_inputs(wc):
    """The train videos' annotations and frames (the gallery), and their truth where the grouping needs it or the
    dataset has it (purity)."""
    variant, train = getattr(wc, "knn_variant", None), train_videos(wc.category, getattr(wc, "subset", ""))
    inputs = {"annotations": annotations_dir(wc.category, "train"), "frames": frames_files(wc.category, train)}
    if SETTINGS.knn(wc.category, variant).needs()["truth"] or DATASET.has_truth(wc.category, train):
        inputs["truth"] = truth_files(wc.category, train, f"the knn grouping {variant or ''}".strip())
    return inputs


def flow_inputs(wc, variant=None):
    """The KNN grouping its supervision trains on, the train videos' annotations and frames (the crops) and, where
    it needs them, their truth. No test video: the flow validates on held-out train videos."""
    c, subset = wc.category, getattr(wc, "subset", "")
    needs, train = SETTINGS.flow(c, variant).needs(), train_videos(c, subset)
    inputs = {
        "knn": R(f"knn/{needs['knn']}/{c}.parquet") if needs["knn"] else R(f"{subset}knn/{c}.parquet"),
        "train": annotations_dir(c, "train"),
        "frames": frames_files(c, train),
    }
    if needs["truth"]:
        inputs["truth"] = truth_files(c, train, f"flow {' and '.join(needs['truth'])}")
    if config["flow"].get("encoder_weights"):  # a ResNet encoder's pretrained start: an input, never a param
        inputs["encoder_weights"] = config["flow"]["encoder_weights"]
    return inputs


def flow_path(variant, category, subset=""):
    """flow/{category}.pt, a variant's flow/{variant}/{category}.pt, or a data-scale {subset}flow/{category}.pt."""
    if variant is not None and subset:
        raise ValueError(
            f"config: data_scale.methods use the flow variant {variant!r}; the ablation trains the default flow only"
        )
    return R(f"{subset}flow/{category}.pt") if variant is None else R(f"flow/{variant}/{category}.pt")


def fit_inputs(wc):
    """The test videos' annotations and detections, and the flow, frames, mean occlusion maps or truth it needs."""
    c, test, job = wc.category, videos(wc.category, "test"), SETTINGS.fit(wc.method, wc.category)
    inputs = {**body_inputs(), "annotations": annotations_dir(c, "test"), "detections": detections_files(c, test)}
    paths = {
        "flow": lambda: flow_path(job.flow.variant, c, wc.subset),
        "frames": lambda: frames_files(c, test),
        "mean": lambda: R(f"{wc.subset}occlusion/{c}.mean.npz"),
        "truth": lambda: truth_files(c, test, f"fit method {wc.method!r} (an oracle)"),
    }
    needs = job.needs()
    return inputs | {k: path() for k, path in paths.items() if needs[k]}


def metric_settings(wc):
    """The settings the tables select a record's rows by (with the data-scale subset's number of train videos)."""
    train = len(train_videos(wc.category, wc.subset)) if wc.subset else None
    return SETTINGS.fit(wc.method, wc.category).table_settings(train)


def validation_fit_inputs(wc):
    """A method's fit of the default flow's held-out train videos: the train split's tables (the job reads the
    held-out videos' only), the default flow (its metadata names them), and the method's flow, frames and mean
    maps. No test video."""
    c, train, job = wc.category, train_videos(wc.category), SETTINGS.fit(wc.method, wc.category)
    needs = job.needs()
    inputs = {
        **body_inputs(),
        "annotations": annotations_dir(c, "train"),
        "detections": detections_files(c, train),
        "truth": truth_files(c, train, "the validation fits (the held-out train videos' scores)"),
        "reference_flow": flow_path(None, c),
    }
    paths = {
        "flow": lambda: flow_path(job.flow.variant, c),
        "frames": lambda: frames_files(c, train),
        "mean": lambda: R(f"occlusion/{c}.mean.npz"),
    }
    return inputs | {k: path() for k, path in paths.items() if needs[k]}


def prior_diagnosis_inputs(wc):
    c, test, train = wc.category, videos(wc.category, "test"), train_videos(wc.category)
    inputs = {
        "flows": [flow_path(v, c) for v in SETTINGS.diagnosis_flows(c).values()],
        "annotations": annotations_dir(c, "test"),
        "frames": frames_files(c, test),
        "detections": detections_files(c, test),
        "truth": truth_files(c, test, "the prior diagnosis"),
    }
    if DATASET.has_truth(c, train):  # each flow's landscape on its own train frames (the synthetic world)
        inputs |= {
            "train_annotations": annotations_dir(c, "train"),
            "train_frames": frames_files(c, train),
            "train_detections": detections_files(c, train),
            "train_truth": truth_files(c, train, ""),
        }
    return inputs


def prior_references_inputs(wc):
    c = wc.category
    test, train = videos(c, "test"), train_videos(c)
    split_inputs = {
        f"{split}_{kind}": files
        for split, vids in (("test", test), ("train", train))
        for kind, files in (
            ("annotations", annotations_dir(c, split)),
            ("frames", frames_files(c, vids)),
            ("detections", detections_files(c, vids)),
        )
    }
    return {
        **body_inputs(),
        **split_inputs,
        "flow": R(f"flow/{c}.pt"),
        "mean": R(f"occlusion/{c}.mean.npz"),
        "test_truth": truth_files(c, test, "the prior diagnosis's reference rungs"),
        # the train frames' true-layout landscape, where the dataset has their truth (the synthetic world)
        **({"train_truth": truth_files(c, train, "")} if DATASET.has_truth(c, train) else {}),
    }


# ---- tracking: each job writes its MLflow record, a declared output; the workflow imports them when it ends
record = TRACKING.record


onstart:
    WARM.start(workflow.local_exec, wait_s=30)  # jobs start once it is ready (a few seconds), or cold
    TRACKING.start()


onsuccess:
    WARM.stop()
    TRACKING.finish(RESULTS)


onerror:
    WARM.stop()
    TRACKING.finish()
