# Helpers shared by the rules: config validation, paths under the results root, video lists, params.
import os
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))  # the library, also when not pip-installed

import hoi.config
import hoi.data.sources
import hoi.settings.fit
import hoi.settings.knn
import hoi.objects
import hoi.tracking
from hoi.settings.flow import supervision_needs, variant_settings
from hoi.data.wildhoi import wildhoi_frames_folder
from hoi.tables import Manifest, VideoEntry, read_manifest

# Validate before any job runs: a bad config fails here with the schema's message.
_validated = hoi.config.validate_config(config, Path(workflow.basedir) / "workflow/schemas/config.schema.yaml")
config.clear()
config.update(_validated)

RESULTS = Path(config["results"])
CATEGORIES = list(config["categories"])
#: where the workflow imports the jobs' MLflow records (onsuccess / onerror); never a job's param, so changing it
#: ($MLFLOW_TRACKING_URI, tracking.uri) or moving the checkout reruns nothing
TRACKING_URI = hoi.tracking.resolve_tracking_uri(RESULTS, config["tracking"]["uri"])
TRACKING = {
    "uri": TRACKING_URI,
    "experiment": config["tracking"]["experiment"],
    "artifacts": str((RESULTS / "mlartifacts").resolve()),
}


wildcard_constraints:
    category="|".join(CATEGORIES),
    video=r"[A-Za-z0-9_\-\.]+",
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


def world_settings(category):
    return hoi.config.world_settings(config, category)


def stage_settings(stage, category):
    """A stage's settings for one category (defaults with the category's overrides): the job's params."""
    return hoi.config.stage_settings(config, stage, category)


# ---- the dataset: its producer, chosen once here by data.source (hoi.data.sources checks it and says which videos
# each category has and how they split); every other rule and helper is source-blind. A dataset is a manifest
# (hoi.tables.manifest): per video its category, split, video file, detections table and, optionally, truth table.
# A user's manifest is read as given; the other producers write theirs under the results root, here: the video
# file, the detections and truth tables ({s}: per split; without it, the test videos' only) and the folder a frames
# job reads (the producer writes a category's videos in one job; None: the video's own file or folder).
SOURCE = hoi.data.sources.check_source(config)
PRODUCED = {
    "synthetic": ("world/{c}/videos/{v}.mp4", "world/{c}/{s}.detections.parquet", "world/{c}/{s}.truth.parquet"),
    "behave": ("behave/{c}/frames/{v}.frames.csv", "behave/{c}/{s}.detections.parquet", "behave/{c}/{s}.truth.parquet"),
    "wildhoi": (None, "wildhoi/{c}/{s}.detections.parquet", "wildhoi/{c}/test.truth.parquet"),  # frames: the release's
}
VIDEO_FOLDER = {"synthetic": "world/{c}/videos", "behave": "behave/{c}/frames"}.get(SOURCE)
WORLD, IMPORTED_ANNOTATIONS = SOURCE == "synthetic", SOURCE == "wildhoi"


def _produced_entry(category, video, split):
    video_file, detections, truth = PRODUCED[SOURCE]
    if video_file is None:  # a WildHOI track's folder of frame images, where the release has them
        images = wildhoi_frames_folder(config["data"]["wildhoi_root"], category, video)
        path = images if Path(images).is_dir() else ""
    else:
        path = R(video_file.format(c=category, v=video))
    own_truth = "{s}" in truth or split == "test"
    return VideoEntry(
        category,
        video,
        path,
        split,
        R(detections.format(c=category, s=split)),
        R(truth.format(c=category, s=split)) if own_truth else None,
    )


if SOURCE == "manifest":
    DATASET = read_manifest(config["data"]["manifest"], CATEGORIES)
else:
    DATASET = Manifest()
    for _c in CATEGORIES:
        _videos = hoi.data.sources.source_videos(config, _c).items()
        DATASET.entries[_c] = {v: _produced_entry(_c, v, s) for v, s in _videos}
if SOURCE == "behave":
    # import_behave writes each object's template file (behave/objects/{category}.npz), which every job's
    # hoi.objects.load_template finds through $HOI_OBJECT_TEMPLATES (jobs inherit the environment; every job that
    # reads a template also reads a table import_behave wrote, so a new template reruns them)
    os.environ[hoi.objects.TEMPLATES_ENV] = str(Path(R("behave/objects")).resolve())


def video_input(wildcards):
    """The frames job's input: the producer's folder of the category's videos, or the video's own file."""
    if VIDEO_FOLDER:
        return {"videos": R(VIDEO_FOLDER.format(c=wildcards.category))}
    return {"video": DATASET.path(wildcards.category, wildcards.video)}


def videos(category, split=None):
    """Video ids of a category (optionally one split), in manifest order."""
    return [v for v, s in DATASET[category].items() if split is None or s == split]


def video_split(category, video):
    return DATASET[category][video]


def _entries(category, vids):
    return [DATASET.entry(category, v) for v in vids]


def has_videos(category):
    """Whether the dataset has video files (frames, crops and figures can be made)."""
    return all(e.path for e in DATASET.entries.get(category, {}).values())


def has_detections(category, vids=None):
    vids = videos(category) if vids is None else vids
    return bool(vids) and all(e.detections for e in _entries(category, vids))


def has_truth(category, vids=None):
    vids = videos(category, "test") if vids is None else vids
    return bool(vids) and all(e.truth for e in _entries(category, vids))


def frames_files(category, vids):
    return [R(f"frames/{category}/{v}.parquet") for v in vids] if has_videos(category) else []


def annotations_dir(category, split):
    """The folder of a split's annotation tables, annotations/{category}/{split}/{video}.parquet (one job writes
    a category's folders; a job reads one of them, never both)."""
    return R(f"annotations/{category}/{split}")


def annotate_inputs(wc):
    """Inputs of a category's annotate job: every video's frames, detections and, where the dataset has them,
    truth tables (in the order of params.videos; shared tables repeat)."""
    vids = videos(wc.category)
    inputs = {
        **body_inputs(),
        "frames": frames_files(wc.category, vids),
        "detections": detections_files(wc.category, vids),
    }
    if has_truth(wc.category, vids):
        inputs["truth"] = truth_files(wc.category, vids, "")
    return inputs


def detections_files(category, vids):
    """The detections tables of the videos (one per video, repeated where videos share a file)."""
    return [e.detections for e in _entries(category, vids)]


def truth_files(category, vids, why):
    """The truth tables of the videos; ValueError naming ``why`` when the dataset has none for some of them."""
    entries = _entries(category, vids)
    missing = [e.video for e in entries if not e.truth]
    if missing:
        raise ValueError(f"config: {why} needs truth tables, and {category} videos {missing[:5]} have none")
    return [e.truth for e in entries]


def all_frames():
    """Frames of every video (none when the dataset has no video files, e.g. the WildHOI release)."""
    return [f for c in CATEGORIES for f in frames_files(c, videos(c))]


def annotated(category):
    return has_detections(category) or IMPORTED_ANNOTATIONS


def all_annotations():
    """Every category's annotation folders (from its detections, or imported from a release)."""
    return [annotations_dir(c, s) for c in CATEGORIES if annotated(c) for s in ("train", "test")]


def all_occlusion():
    """The per-video occlusion maps' folders and the per-category means (wherever there are annotations)."""
    return [
        f
        for c in CATEGORIES
        if annotated(c)
        for f in [R(f"occlusion/{c}/train"), R(f"occlusion/{c}/test"), R(f"occlusion/{c}.mean.npz")]
    ]


def train_videos(category, subset=""):
    """The train videos a model-building job reads: all of them, or for ``subset = scale/n<N>/`` the data-scale
    ablation's N (hoi.data.sources.train_subset)."""
    train = videos(category, "train")
    if not subset:
        return train
    n = int(re.fullmatch(r"scale.n(\d+).", subset).group(1))
    return hoi.data.sources.train_subset(train, n, config["seed"], category)


def knn_inputs(wc):
    """Inputs of a KNN job: the train videos' annotations and frames (the gallery), and their truth where its
    settings need it (hoi.settings.knn.knn_needs: the gt and oracle groupings) or the dataset has it (purity)."""
    train = train_videos(wc.category, getattr(wc, "subset", ""))
    inputs = {"annotations": annotations_dir(wc.category, "train"), "frames": frames_files(wc.category, train)}
    needs = hoi.settings.knn.knn_needs(
        hoi.settings.knn.knn_settings(config, wc.category, getattr(wc, "knn_variant", None))
    )
    if needs["truth"] or has_truth(wc.category, train):
        inputs["truth"] = truth_files(wc.category, train, f"the knn grouping {getattr(wc, 'knn_variant', '')}".strip())
    return inputs


def flow_inputs(wc):
    """Inputs of a flow job: the KNN table, the train videos' annotations and frames (for the crops). No test
    video: the flow validates on held-out train videos (flow.validation_videos)."""
    c, subset = wc.category, getattr(wc, "subset", "")
    train = train_videos(c, subset)
    return {
        "knn": R(f"{subset}knn/{c}.parquet"),
        "train": annotations_dir(c, "train"),
        "frames": frames_files(c, train),
    }


def flow_job_inputs(wc, variant=None):
    """flow_inputs with what the flow job's supervision adds or replaces (another KNN grouping, the train videos'
    truth: hoi.settings.flow.supervision_needs)."""
    needs = supervision_needs(variant_settings(config, wc.category, variant))
    inputs = flow_inputs(wc)
    if needs["knn"]:
        inputs["knn"] = R(f"knn/{needs['knn']}/{wc.category}.parquet")
    if needs["truth"]:
        train = train_videos(wc.category, getattr(wc, "subset", ""))
        inputs["truth"] = truth_files(wc.category, train, f"flow {' and '.join(needs['truth'])}")
    if config["flow"].get("encoder_weights"):  # a ResNet encoder's pretrained start: an input, never a param
        inputs["encoder_weights"] = config["flow"]["encoder_weights"]
    return inputs


def can_fit(category):
    """The fits need annotations and detections of the test videos (the flow's image condition also frames)."""
    return has_detections(category, videos(category, "test"))


def all_flows():
    return [R(f"flow/{c}.pt") for c in CATEGORIES if can_fit(c)]


def all_knn():
    return [R(f"knn/{c}.parquet") for c in CATEGORIES if annotated(c)]


def contact_sheets():
    """The synthetic world's contact sheets and its manifest (the input of data.source: manifest)."""
    return [R(f"world/{c}/contact_sheet.png") for c in CATEGORIES] + [R("world/manifest.csv")] if WORLD else []


def fitted_tables(category):
    """What the user gets for a category: the metrics where the dataset has the test videos' truth, else the fits."""
    if has_truth(category):
        return [R(f"metrics/{m}/{category}.json") for m in config["fit"]["run"]]
    return [R(f"fit/{m}/{category}.parquet") for m in config["fit"]["run"]] if can_fit(category) else []


def category_outputs(wildcards):
    stages = all_frames() + contact_sheets() + all_annotations() + all_occlusion() + all_knn() + all_flows()
    return [f for f in stages if _of_category(f, wildcards.category)] + fitted_tables(wildcards.category)


def _of_category(path, category):
    """Whether a results path belongs to a category (``stage/<category>/...`` or ``stage/<category>.ext``)."""
    parts = Path(path).relative_to(RESULTS).parts
    return len(parts) > 1 and (parts[1] == category or parts[1].split(".")[0] == category)


# ---- fitting and metrics (fit.smk, metrics.smk)
FIT = config["fit"]
_unknown = [m for m in FIT["run"] + [m for ms in FIT["ablations"].values() for m in ms] if m not in FIT["methods"]]
if "init" in FIT["methods"]:
    raise ValueError("config: fit.methods may not name a method 'init' (metrics/init/ holds the initial estimate)")
if _unknown:
    raise ValueError(f"config: fit.run / fit.ablations name methods not in fit.methods: {sorted(set(_unknown))}")


def fit_settings(method, category):
    """A method's settings for one category: fit.defaults, the category's overrides, then the method's entry."""
    return hoi.config.deep_merge(stage_settings("fit", category), FIT["methods"][method])


def _fit_settings_without_flow(wc):
    s = fit_settings(wc.method, wc.category)
    s.pop("flow")
    return s


def method_flow(method, category, subset=""):
    """The flow a method's prior uses: flow/{category}.pt, or a variant's flow/{variant}/{category}.pt (with a
    data-scale ``subset``: {subset}flow/{category}.pt; variants are not trained on subsets)."""
    variant = fit_settings(method, category)["flow"]
    if variant is not None and subset:
        raise ValueError(
            f"config: data_scale.methods: {method!r} uses the flow variant {variant!r}; the data-scale "
            "ablation trains the default flow only"
        )
    return R(f"{subset}flow/{category}.pt") if variant is None else R(f"flow/{variant}/{category}.pt")


def method_flow_settings(method, category):
    """The settings of the flow a method uses (flow.defaults, or a variant's; validated by the library)."""
    return variant_settings(config, category, fit_settings(method, category)["flow"])


def method_flow_supervision(method, category):
    """The supervision of the flow a method uses (for the tables)."""
    return method_flow_settings(method, category)["supervision"]


def fit_inputs(wc):
    """A fit job's inputs: the test videos' annotations and detections, and what its settings need
    (hoi.settings.fit.fit_needs) as paths."""
    c, test = wc.category, videos(wc.category, "test")
    needs = hoi.settings.fit.fit_needs(fit_settings(wc.method, c), method_flow_settings(wc.method, c))
    inputs = {**body_inputs(), "annotations": annotations_dir(c, "test"), "detections": detections_files(c, test)}
    paths = {
        "flow": lambda: method_flow(wc.method, c, wc.subset),
        "frames": lambda: frames_files(c, test),
        "mean": lambda: R(f"{wc.subset}occlusion/{c}.mean.npz"),
        "truth": lambda: truth_files(c, test, f"fit method {wc.method!r} (an oracle)"),
    }
    return inputs | {k: path() for k, path in paths.items() if needs[k]}


def fits(methods):
    return [R(f"fit/{m}/{c}.parquet") for m in methods for c in CATEGORIES]


def metric_settings(wc):
    """The settings the tables select a record's rows by (hoi.settings.fit.table_settings)."""
    train = len(train_videos(wc.category, wc.subset)) if wc.subset else None
    s = fit_settings(wc.method, wc.category)
    return hoi.settings.fit.table_settings(s, method_flow_supervision(wc.method, wc.category), train)


DATA_SCALE = config["data_scale"]


def data_scale_records():
    """The data-scale ablation's metric records: every (train-video count, method, category)."""
    return [
        R(f"scale/n{n}/metrics/{m}/{c}.json")
        for n in DATA_SCALE["train_videos"]
        for m in DATA_SCALE["methods"]
        for c in DATA_SCALE["categories"]
    ]


def metric_records(methods):
    return [R(f"metrics/{m}/{c}.json") for m in methods for c in CATEGORIES]


def all_metrics():
    """The summary tables, where every category has the test videos' truth; else the fits (fitted_tables)."""
    if all(has_truth(c) for c in CATEGORIES):
        return [R("metrics/summary.md")] + ([R("metrics/behave.md")] if "behave" in FIT["ablations"] else [])
    return [f for c in CATEGORIES for f in fitted_tables(c)]


def prior_diagnosis_flows(category):
    """``{label: flow path}`` of the flows the prior-diagnosis ladder's methods use (``default`` = flow/{c}.pt)."""
    out = {}
    for m in FIT["ablations"].get("prior_diagnosis", []):
        s = fit_settings(m, category)
        if hoi.settings.fit.uses_prior(s):
            out[s["flow"] or "default"] = method_flow(m, category)
    return out


def prior_diagnosis_inputs(wc):
    c = wc.category
    test = videos(c, "test")
    return {
        "flows": list(prior_diagnosis_flows(c).values()),
        "annotations": annotations_dir(c, "test"),
        "frames": frames_files(c, test),
        "detections": detections_files(c, test),
        "truth": truth_files(c, test, "the prior diagnosis"),
    }


def prior_references_inputs(wc):
    c = wc.category
    test, train = videos(c, "test"), train_videos(c)
    train_truth = [e.truth for e in _entries(c, train)]
    return {
        **body_inputs(),
        "flow": R(f"flow/{c}.pt"),
        "mean": R(f"occlusion/{c}.mean.npz"),
        "test_annotations": annotations_dir(c, "test"),
        "test_frames": frames_files(c, test),
        "test_detections": detections_files(c, test),
        "test_truth": truth_files(c, test, "the prior diagnosis's reference rungs"),
        "train_annotations": annotations_dir(c, "train"),
        "train_frames": frames_files(c, train),
        "train_detections": detections_files(c, train),
        # the train frames' true-layout landscape, where the dataset has their truth (the synthetic world)
        **({"train_truth": train_truth} if all(train_truth) else {}),
    }


def prior_diagnosis_settings(category):
    """The landscape's settings: the metrics.prior_diagnosis section, with the fit's m and prior reduction."""
    s = stage_settings("fit", category)
    return {
        **config["metrics"]["prior_diagnosis"],
        "virtual_cameras": s["virtual_cameras"],
        "reduction": s["prior_reduction"],
    }


def rung_label(method):
    """What a method changes against the default fit (for the prior diagnosis table)."""
    s = hoi.config.deep_merge(FIT["defaults"], FIT["methods"][method])
    variant = (config["flow"].get("variants") or {}).get(s.get("flow")) if s.get("flow") else None
    return hoi.settings.fit.rung_label(FIT["defaults"], s, variant)


def record(rule_name, pattern):
    """The JSON file a job records its MLflow run to (a declared output; imported into MLflow when the workflow
    ends, so no job depends on where runs are tracked): tracking/records/<rule>/<pattern>.json."""
    return R(f"tracking/records/{rule_name}/{pattern}.json")


def import_tracking_records():
    n = hoi.tracking.import_records(TRACKING["uri"], TRACKING["artifacts"], R("tracking/records"))
    if n:
        print(f"MLflow: imported {n} job runs into {TRACKING['uri']}")


onstart:
    hoi.tracking.init_tracking(TRACKING["uri"], TRACKING["experiment"], TRACKING["artifacts"])


onsuccess:
    import_tracking_records()
    hint = hoi.tracking.browse_hint(TRACKING["uri"], TRACKING["experiment"], TRACKING["artifacts"])
    print(f"Results under {RESULTS.resolve()}; {hint}")


onerror:
    import_tracking_records()
