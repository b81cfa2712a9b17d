# The conditional normalizing flow of each category, trained on its KNN clusters (paper: "Prior Learning with
# Normalizing Flow"), with a training curve and the virtual cameras it samples for a held-out train frame. Only train videos are
# inputs: validation (early stopping, the kept weights) uses whole train videos held out (flow.validation_videos).
# flow/{category}.pt uses flow.defaults (+ per_category); flow/{variant}/{category}.pt the same with the overrides
# of flow.variants.<variant> on top (the ablations: coupling, supervision 2d-gt / 3d, ...). The job's inputs follow
# its supervision (hoi.settings.flow): 2d-gt reads knn/gt/{category}.parquet, 3d the world's gt.parquet.
import re

FLOW_VARIANTS = list(config["flow"].get("variants") or {})


rule flow:
    input:
        unpack(INPUTS.flow),
    output:
        model=R("{subset}flow/{category}.pt"),
        curve=report(
            R("{subset}flow/{category}.curve.png"),
            caption="../report/flow_curve.rst",
            category="Flows",
            labels={"category": "{category}", "figure": "training curve", "train videos": "{subset}"},
        ),
        cameras=report(
            R("{subset}flow/{category}.cameras.png"),
            caption="../report/flow_cameras.rst",
            category="Flows",
            labels={"category": "{category}", "figure": "sampled cameras", "train videos": "{subset}"},
        ),
        tracking=record("flow", "{subset}{category}"),
    log:
        R("logs/{subset}flow/{category}.log"),
    priority: 10  # the fits with the prior wait for it
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
        gpu=0,  # a GPU profile sets flow: gpu: 1 (set-resources); training uses a visible CUDA device
    params:
        settings=lambda wc: SETTINGS.flow(wc.category).settings,
        variant="default",
        seed=config["seed"],
        videos=lambda wc: train_videos(wc.category, getattr(wc, "subset", "")),
    script:
        "../scripts/flow.py"


rule flow_variant:
    input:
        unpack(INPUTS.flow_variant),
    output:
        model=R("flow/{variant}/{category}.pt"),
        curve=R("flow/{variant}/{category}.curve.png"),
        cameras=R("flow/{variant}/{category}.cameras.png"),
        tracking=record("flow_variant", "{variant}/{category}"),
    log:
        R("logs/flow/{variant}/{category}.log"),
    wildcard_constraints:
        # only the configured names (a pattern that matches nothing when there are none)
        variant="|".join(re.escape(v) for v in FLOW_VARIANTS) or "(?!)",
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
        gpu=0,
    params:
        settings=lambda wc: SETTINGS.flow(wc.category, wc.variant).settings,
        variant=lambda wc: wc.variant,
        seed=config["seed"],
        videos=lambda wc: train_videos(wc.category, getattr(wc, "subset", "")),
    script:
        "../scripts/flow.py"


rule flows:
    input:
        [R(f"flow/{c}.pt") for c in CATEGORIES],


# Every configured variant of every category.
rule flow_variants:
    input:
        [R(f"flow/{v}/{c}.pt") for v in FLOW_VARIANTS for c in CATEGORIES],
