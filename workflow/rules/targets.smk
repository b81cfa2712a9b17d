# What the aggregate targets collect (the default target, the category targets and each stage's target), as paths
# under the results root: every output of a stage that the run's dataset can make (built with common.smk's helpers).


def all_frames():
    """Frames of every video (none when the dataset has no video files, e.g. the WildHOI release)."""
    return [f for c in CATEGORIES for f in frames_files(c, videos(c))]


def annotated(category):
    return DATASET.has_detections(category) or IMPORTED_ANNOTATIONS


def can_fit(category):
    """The fits need annotations and detections of the test videos (the flow's image condition also frames)."""
    return DATASET.has_detections(category, videos(category, "test"))


def all_annotations():
    return [annotations_dir(c, s) for c in CATEGORIES if annotated(c) for s in ("train", "test")]


def all_occlusion():
    """The per-video occlusion maps' folders and the per-category means (wherever there are annotations)."""
    kinds = ("occlusion/{c}/train", "occlusion/{c}/test", "occlusion/{c}.mean.npz")
    return [R(k.format(c=c)) for c in CATEGORIES if annotated(c) for k in kinds]


def all_knn():
    return [R(f"knn/{c}.parquet") for c in CATEGORIES if annotated(c)]


def all_flows():
    return [R(f"flow/{c}.pt") for c in CATEGORIES if can_fit(c)]


def contact_sheets():
    """The synthetic world's contact sheets and its manifest (the input of data.source: manifest)."""
    return [R(f"world/{c}/contact_sheet.png") for c in CATEGORIES] + [R("world/manifest.csv")] if WORLD else []


def fits(methods):
    return [R(f"fit/{m}/{c}.parquet") for m in methods for c in CATEGORIES]


def metric_records(methods):
    return [R(f"metrics/{m}/{c}.json") for m in methods for c in CATEGORIES]


def fitted_tables(category):
    """What the user gets for a category: the metrics where the dataset has the test videos' truth, else the fits."""
    if DATASET.has_truth(category):
        return [R(f"metrics/{m}/{category}.json") for m in FIT["run"]]
    return [R(f"fit/{m}/{category}.parquet") for m in FIT["run"]] if can_fit(category) else []


def all_metrics():
    """The summary tables, where every category has the test videos' truth; else the fits (fitted_tables)."""
    if all(DATASET.has_truth(c) for c in CATEGORIES):
        return [R("metrics/summary.md")] + ([R("metrics/behave.md")] if "behave" in FIT["ablations"] else [])
    return [f for c in CATEGORIES for f in fitted_tables(c)]


def category_outputs(wildcards):
    stages = all_frames() + contact_sheets() + all_annotations() + all_occlusion() + all_knn() + all_flows()
    return [f for f in stages if _of_category(f, wildcards.category)] + fitted_tables(wildcards.category)


def _of_category(path, category):
    """Whether a results path belongs to a category (``stage/<category>/...`` or ``stage/<category>.ext``)."""
    parts = Path(path).relative_to(RESULTS).parts
    return len(parts) > 1 and (parts[1] == category or parts[1].split(".")[0] == category)


def data_scale_records():
    """The data-scale ablation's metric records: every (train-video count, method, category)."""
    ds = config["data_scale"]
    return [
        R(f"scale/n{n}/metrics/{m}/{c}.json")
        for n in ds["train_videos"]
        for m in ds["methods"]
        for c in ds["categories"]
    ]
