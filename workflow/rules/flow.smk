# The conditional normalizing flow of each category, trained on its KNN clusters (paper: "Prior Learning with
# Normalizing Flow"), with a training curve and the virtual cameras it samples for a test image.


rule flow:
    input:
        unpack(flow_inputs),
    output:
        model=R("flow/{category}.pt"),
        curve=R("flow/{category}.curve.png"),
        cameras=R("flow/{category}.cameras.png"),
    params:
        settings=lambda wc: stage_settings("flow", wc.category),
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


rule flows:
    input:
        [R(f"flow/{c}.pt") for c in CATEGORIES],
