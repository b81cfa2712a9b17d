# The workflow's helpers: the validated config, the run's dataset and settings, and each job's inputs, all decided by
# the library (hoi.data.sources, hoi.settings.run, hoi.settings.inputs).
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))  # the library, also when not pip-installed

import hoi.config
import hoi.data.sources
import hoi.objects
import hoi.scheduling
import hoi.settings.inputs
import hoi.settings.knn
import hoi.synth.split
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
# the unseen-interaction probe's test videos of each category (world.unseen_archetype; none off the world): scored
# apart from the headline (hoi.metrics.stage), so the headline's own readers leave them out
PROBE_VIDEOS = {
    c: hoi.synth.split.probe_videos(hoi.config.world_settings(config, c), c) if WORLD else [] for c in CATEGORIES
}


# ---- each job's inputs as paths (hoi.settings.inputs: what its settings need, what the dataset holds)
INPUTS = hoi.settings.inputs.JobInputs(RESULTS, config, SETTINGS, DATASET, VIDEO_FOLDER)
frames_files, annotations_dir, train_videos = INPUTS.frames, INPUTS.annotations, INPUTS.train_videos
detections_files, flow_path, body_inputs = INPUTS.detections, INPUTS.flow_path, INPUTS.body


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
