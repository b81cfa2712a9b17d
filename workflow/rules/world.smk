# The synthetic WildHOI-like world (the embedded default): videos, ground truth, simulated detectors, split.


rule world:
    input:
        unpack(body_inputs),
    output:
        videos=directory(R("world/{category}/videos")),
        gt=R("world/{category}/gt.parquet"),
        detections=R("world/{category}/detections.parquet"),
        split=R("world/{category}/split.json"),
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
        settings=lambda wc: world_settings(wc.category),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/world.py"


rule contact_sheet:
    input:
        videos=R("world/{category}/videos"),
        gt=R("world/{category}/gt.parquet"),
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


rule worlds:
    input:
        [R(f"world/{c}/gt.parquet") for c in CATEGORIES] if _MANIFEST is None else [],
