# The conditional normalizing flow of each category, trained on its KNN clusters (paper: "Prior Learning with
# Normalizing Flow"), with a training curve and the virtual cameras it samples for a test image.
# flow/{category}.pt uses flow.defaults (+ per_category); flow/{variant}/{category}.pt the same with the overrides
# of flow.variants.<variant> on top (the ablations: coupling, supervision 2d-gt / 3d, ...).
import re

FLOW_VARIANTS = dict(config["flow"].get("variants") or {})


def flow_settings(category, variant=None):
    """The flow job's settings: defaults, the category's overrides, then the variant's."""
    settings = stage_settings("flow", category)
    if variant is None:
        return settings
    if variant not in FLOW_VARIANTS:
        raise ValueError(f"unknown flow variant {variant!r}; configured: {sorted(FLOW_VARIANTS)} (config flow.variants)")
    return hoi.config.deep_merge(settings, FLOW_VARIANTS[variant])


def _flow_job_inputs(wc, settings):
    """flow_inputs (common.smk) with the KNN table and ground truth that the supervision needs."""
    category = wc.category
    inputs = dict(flow_inputs(wc))
    supervision = settings["supervision"]
    if supervision in ("2d-gt", "3d") and SOURCE != "synthetic":
        raise ValueError(f"flow supervision {supervision!r} needs the synthetic world's ground truth "
                         f"(data.source is {SOURCE!r})")
    if supervision == "2d-gt":
        inputs["knn"] = R(f"knn/gt/{category}.parquet")
    if supervision == "3d":
        inputs["truth"] = R(f"world/{category}/gt.parquet")
    return inputs


def _flow_camera(category):
    """The synthetic world's camera ranges (the 3d supervision draws its virtual cameras like them)."""
    return dict(world_settings(category)["camera"]) if SOURCE == "synthetic" else None


def all_flow_variants():
    """Every configured variant of every category (synthetic world only, like all_flows)."""
    if SOURCE != "synthetic":
        return []
    return [R(f"flow/{v}/{c}.pt") for v in FLOW_VARIANTS for c in CATEGORIES]


rule flow:
    input:
        unpack(lambda wc: _flow_job_inputs(wc, flow_settings(wc.category))),
    output:
        model=R("flow/{category}.pt"),
        curve=R("flow/{category}.curve.png"),
        cameras=R("flow/{category}.cameras.png"),
    params:
        settings=lambda wc: flow_settings(wc.category),
        variant="default",
        camera=lambda wc: _flow_camera(wc.category),
        seed=config["seed"],
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        checkpoint=lambda wc: R(f"flow/{wc.category}.checkpoint.pt"),
        tracking=TRACKING,
    log:
        R("logs/flow/{category}.log"),
    threads: 1
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/flow.py"


rule flow_variant:
    input:
        unpack(lambda wc: _flow_job_inputs(wc, flow_settings(wc.category, wc.variant))),
    output:
        model=R("flow/{variant}/{category}.pt"),
        curve=R("flow/{variant}/{category}.curve.png"),
        cameras=R("flow/{variant}/{category}.cameras.png"),
    params:
        settings=lambda wc: flow_settings(wc.category, wc.variant),
        variant=lambda wc: wc.variant,
        camera=lambda wc: _flow_camera(wc.category),
        seed=config["seed"],
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        checkpoint=lambda wc: R(f"flow/{wc.variant}/{wc.category}.checkpoint.pt"),
        tracking=TRACKING,
    log:
        R("logs/flow/{variant}/{category}.log"),
    wildcard_constraints:
        # only the configured names (a pattern that matches nothing when there are none)
        variant="|".join(re.escape(v) for v in FLOW_VARIANTS) or "(?!)",
    threads: 1
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/flow.py"


rule flows:
    input:
        [R(f"flow/{c}.pt") for c in CATEGORIES],


rule flow_variants:
    input:
        all_flow_variants(),
