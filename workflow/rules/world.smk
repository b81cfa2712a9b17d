# The synthetic WildHOI-like world (the embedded default): videos, ground truth, simulated detectors, split.
import hoi.synth.split


rule world:
    input:
        unpack(body_inputs),
    output:
        videos=directory(R("world/{category}/videos")),
        truth_train=R("world/{category}/train.truth.parquet"),
        truth_test=R("world/{category}/test.truth.parquet"),
        detections_train=R("world/{category}/train.detections.parquet"),
        detections_test=R("world/{category}/test.detections.parquet"),
        manifest=R("world/{category}/manifest.csv"),
        tracking=record("world", "{category}"),
    log:
        R("logs/world/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    params:
        # without world.unseen_archetype where it changes nothing of the category (a world rendered before the
        # setting existed is not rendered again)
        settings=lambda wc: hoi.synth.split.world_job_settings(
            hoi.config.world_settings(config, wc.category), wc.category
        ),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/world.py"


rule contact_sheet:
    input:
        videos=R("world/{category}/videos"),
        truth=[R("world/{category}/train.truth.parquet"), R("world/{category}/test.truth.parquet")],
    output:
        report(
            R("world/{category}/contact_sheet.png"),
            caption="../report/contact_sheet.rst",
            category="World",
            labels={"category": "{category}"},
        ),
    log:
        R("logs/contact_sheet/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        columns=6,
        rows=4,
    script:
        "../scripts/contact_sheet.py"


# The world's manifest of every category (hoi.tables.manifest): data.source: manifest on it reproduces the run.
rule world_manifest:
    input:
        [R(f"world/{c}/manifest.csv") for c in CATEGORIES],
    output:
        R("world/manifest.csv"),
    log:
        R("logs/world/manifest.log"),
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/world_manifest.py"


rule worlds:
    input:
        R("world/manifest.csv") if WORLD else [],
