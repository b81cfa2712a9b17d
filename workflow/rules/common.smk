# Helpers shared by the rules: config validation, paths under the results root, video lists, params.
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))  # the library, also when not pip-installed

import hoi.config
import hoi.seeding
import hoi.tracking
from hoi.synth.split import synthetic_videos, read_manifest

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


def body_inputs(wildcards=None):
    """The licensed SMPL / SMPL-X model file (or folder) as an input of the jobs that build the body, when given."""
    return {"body_model": config["body"]["model_path"]} if config["body"]["model_path"] else {}


def world_settings(category):
    return hoi.config.world_settings(config, category)


def stage_settings(stage, category):
    """A stage's settings for one category (defaults with the category's overrides): the job's params."""
    return hoi.config.stage_settings(config, stage, category)


SOURCE = config["data"]["source"]
_MANIFEST, _WILDHOI = None, {}
if SOURCE == "manifest":
    if not config["data"]["manifest"]:
        raise ValueError("config: data.source is 'manifest' but data.manifest is not set")
    _MANIFEST = read_manifest(config["data"]["manifest"], CATEGORIES)
elif SOURCE == "wildhoi":
    from hoi.data.wildhoi import wildhoi_videos

    if not config["data"]["wildhoi_root"]:
        raise ValueError("config: data.source is 'wildhoi' but data.wildhoi_root is not set")
    _WILDHOI = {c: wildhoi_videos(config["data"]["wildhoi_root"], c) for c in CATEGORIES}


def _video_splits(category):
    if SOURCE == "synthetic":
        return synthetic_videos(world_settings(category)["videos"], config["seed"], category)
    if SOURCE == "manifest":
        return _MANIFEST[category]
    return _WILDHOI[category]


def videos(category, split=None):
    """Video ids of a category (optionally one split): synthetic settings, manifest, or the WildHOI release."""
    return [v for v, s in _video_splits(category).items() if split is None or s == split]


def video_split(category, video):
    return _video_splits(category)[video]


def video_source(wildcards):
    """Input of the frames job: the world job's video folder (synthetic) or the user's video file."""
    if _MANIFEST is None:
        return R(f"world/{wildcards.category}/videos")
    return _MANIFEST.path(wildcards.category, wildcards.video)


def video_path(wildcards):
    if _MANIFEST is None:
        return R(f"world/{wildcards.category}/videos/{wildcards.video}.mp4")
    return _MANIFEST.path(wildcards.category, wildcards.video)


def all_frames():
    """Frames of every video (none for the WildHOI release, which ships annotations, not videos)."""
    return [R(f"frames/{c}/{v}.parquet") for c in CATEGORIES for v in videos(c)] if SOURCE != "wildhoi" else []


def all_annotations():
    """Annotations need detections: the synthetic world's, or the WildHOI release's (not yet for a manifest)."""
    return [R(f"annotations/{c}/{v}.parquet") for c in CATEGORIES for v in videos(c)] if SOURCE != "manifest" else []


def all_occlusion():
    """Per-video occlusion maps and the per-category means (wherever there are annotations)."""
    if SOURCE == "manifest":
        return []
    return [R(f"occlusion/{c}/{v}.parquet") for c in CATEGORIES for v in videos(c)] + [
        R(f"occlusion/{c}.mean.npz") for c in CATEGORIES
    ]


def train_videos(category, subset=""):
    """The train videos a model-building job reads: all of them, or for ``subset = scale/n<N>/`` the first ``N`` of
    a seeded order (nested: a larger subset holds every smaller one)."""
    train = videos(category, "train")
    if not subset:
        return train
    n = int(re.fullmatch(r"scale.n(\d+).", subset).group(1))
    if n > len(train):
        raise ValueError(
            f"data scale: {category} has {len(train)} train videos, fewer than the {n} asked for "
            "(render more: world.per_category.<category>.videos.train, as config/data_scale.yaml does)"
        )
    order = hoi.seeding.rng(config["seed"], "data-scale", category).permutation(len(train))
    return sorted(train[int(i)] for i in order[:n])


def knn_inputs(wc):
    """Inputs of a KNN job: the train videos' annotations and frames, and the world's truth when synthetic."""
    train = train_videos(wc.category, getattr(wc, "subset", ""))
    inputs = {
        "annotations": [R(f"annotations/{wc.category}/{v}.parquet") for v in train],
        "frames": [R(f"frames/{wc.category}/{v}.parquet") for v in train] if SOURCE != "wildhoi" else [],
    }
    if SOURCE == "synthetic":
        inputs["truth"] = R(f"world/{wc.category}/gt.parquet")
    return inputs


def flow_inputs(wc):
    """Inputs of a flow job: the KNN table, the train videos' annotations and frames (for the crops). No test
    video: the flow validates on held-out train videos (flow.validation_videos)."""
    c, subset = wc.category, getattr(wc, "subset", "")
    train = train_videos(c, subset)
    return {
        "knn": R(f"{subset}knn/{c}.parquet"),
        "train": [R(f"annotations/{c}/{v}.parquet") for v in train],
        "frames": [R(f"frames/{c}/{v}.parquet") for v in train] if SOURCE != "wildhoi" else [],
    }


def flow_job_inputs(wc, variant=None):
    """flow_inputs with what the flow job's supervision adds or replaces (the gt KNN table, the world's truth)."""
    from hoi.flow.supervision import supervision_inputs, variant_settings

    settings = variant_settings(config, wc.category, variant)
    return {**flow_inputs(wc), **{k: R(p) for k, p in supervision_inputs(settings, wc.category, SOURCE).items()}}


def all_flows():
    return [R(f"flow/{c}.pt") for c in CATEGORIES] if SOURCE == "synthetic" else []


def all_knn():
    return [R(f"knn/{c}.parquet") for c in CATEGORIES] if SOURCE != "manifest" else []


def contact_sheets():
    return [R(f"world/{c}/contact_sheet.png") for c in CATEGORIES] if SOURCE == "synthetic" else []


def category_outputs(wildcards):
    stages = all_frames() + contact_sheets() + all_annotations() + all_occlusion() + all_knn() + all_flows()
    fitted = (
        [R(f"metrics/{m}/{wildcards.category}.json") for m in config["fit"]["run"]] if SOURCE == "synthetic" else []
    )
    return [f for f in stages if _of_category(f, wildcards.category)] + fitted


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
    """The settings of the flow a method uses (flow.defaults, or a variant's)."""
    variant = fit_settings(method, category)["flow"]
    flow = stage_settings("flow", category)
    if variant is not None:
        flow = hoi.config.deep_merge(flow, config["flow"].get("variants", {}).get(variant, {}))
    return flow


def method_flow_supervision(method, category):
    """The supervision of the flow a method uses (for the tables)."""
    return method_flow_settings(method, category)["supervision"]


def fit_inputs(wc):
    s = fit_settings(wc.method, wc.category)
    c, subset = wc.category, wc.subset
    inputs = {
        "annotations": [R(f"annotations/{c}/{v}.parquet") for v in videos(c, "test")],
        "detections": R(f"world/{c}/detections.parquet"),
    }
    prior = s["lambda_prior"] > 0 and s["interaction"] == "wildhoi"
    if prior:
        inputs["flow"] = method_flow(wc.method, c, subset)
        inputs["frames"] = [R(f"frames/{c}/{v}.parquet") for v in videos(c, "test")]
    if s["lambda_contact"] > 0 and s["interaction"] == "wildhoi":
        inputs["mean"] = R(f"{subset}occlusion/{c}.mean.npz")
    # the prior diagnosis's oracles: the true layout as the target, a flow conditioned on the true archetype
    if s["interaction"] == "oracle" or (prior and method_flow_settings(wc.method, c)["condition"] == "archetype"):
        inputs["truth"] = R(f"world/{c}/gt.parquet")
    return inputs


def fits(methods):
    return [R(f"fit/{m}/{c}.parquet") for m in methods for c in CATEGORIES]


def metric_settings(wc):
    """The settings the tables select rows by (see hoi.metrics.summary); with a data-scale subset, also the number
    of train videos the prior and the mean occlusion map were learned from."""
    s = fit_settings(wc.method, wc.category)
    out = {
        "lambda_prior": s["lambda_prior"],
        "lambda_contact": s["lambda_contact"],
        "interaction": s["interaction"],
        "virtual_cameras": s["virtual_cameras"],
        "flow_supervision": method_flow_supervision(wc.method, wc.category),
    }
    if wc.subset:
        out["train_videos"] = len(train_videos(wc.category, wc.subset))
    return out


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
    """The summary tables need the truth: the synthetic world (a real release would need its test annotations)."""
    return [R("metrics/summary.md")] if SOURCE == "synthetic" else []


def prior_diagnosis_flows(category):
    """``{label: flow path}`` of the flows the prior-diagnosis ladder's methods use (``default`` = flow/{c}.pt)."""
    out = {}
    for m in FIT["ablations"].get("prior_diagnosis", []):
        s = fit_settings(m, category)
        if s["interaction"] == "wildhoi" and s["lambda_prior"] > 0:
            out[s["flow"] or "default"] = method_flow(m, category)
    return out


def prior_diagnosis_inputs(wc):
    c = wc.category
    test = videos(c, "test")
    return {
        "flows": list(prior_diagnosis_flows(c).values()),
        "annotations": [R(f"annotations/{c}/{v}.parquet") for v in test],
        "frames": [R(f"frames/{c}/{v}.parquet") for v in test],
        "detections": R(f"world/{c}/detections.parquet"),
        "truth": R(f"world/{c}/gt.parquet"),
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
    base, s = FIT["defaults"], hoi.config.deep_merge(FIT["defaults"], FIT["methods"][method])
    if s["interaction"] == "oracle":
        return "true 3D layout as a fixed target (upper bound)"
    variant = (config["flow"].get("variants") or {}).get(s.get("flow")) if s.get("flow") else None
    parts = [f"flow {s['flow']} (" + ", ".join(f"{k} {v}" for k, v in variant.items()) + ")"] if variant else []
    if s["lambda_prior"] == 0:
        parts.append("no prior")
    elif s["lambda_prior"] != base["lambda_prior"]:
        parts.append(f"lambda_prior x{s['lambda_prior'] / base['lambda_prior']:g}")
    if s["lambda_contact"] == 0:
        parts.append("no contact")
    return ", ".join(parts) or "ours (default)"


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
    print(f"Results under {RESULTS.resolve()}; browse runs with: mlflow ui --backend-store-uri {TRACKING['uri']}")


onerror:
    import_tracking_records()
