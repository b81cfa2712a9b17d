# Metrics of every (method, category) fit against the synthetic world's truth, and the paper's tables over all of
# them (metrics/summary.{csv,md}); the ablation targets add the methods of config fit.ablations.


rule init_metrics:
    input:
        unpack(body_inputs),
        initial=R("fit/{category}.initial.parquet"),
        truth=lambda wc: truth_files(wc.category, videos(wc.category, "test"), "the metrics"),
    output:
        record=R("metrics/init/{category}.json"),
        tracking=record("init_metrics", "{category}"),
    log:
        R("logs/metrics/init/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        videos=lambda wc: videos(wc.category, "test"),
        body=BODY,
        seed=config["seed"],
        n_samples=config["metrics"]["n_samples"],
    script:
        "../scripts/init_metrics.py"


rule metrics:
    input:
        unpack(body_inputs),
        unpack(INPUTS.tuning_choice),
        fit=R("{subset}fit/{method}/{category}.parquet"),
        init=R("metrics/init/{category}.json"),
        truth=lambda wc: truth_files(wc.category, videos(wc.category, "test"), "the metrics"),
        frames=lambda wc: frames_files(wc.category, videos(wc.category, "test")),
    output:
        record=R("{subset}metrics/{method}/{category}.json"),
        frames=R("{subset}metrics/{method}/{category}.frames.csv"),
        figure=report(
            R("{subset}metrics/{method}/{category}.png"),
            caption="../report/qualitative.rst",
            category="Qualitative",
            subcategory="{method}",
            labels={"method": "{method}", "category": "{category}", "train videos": "{subset}"},
        ),
        tracking=record("metrics", "{subset}{method}/{category}"),
    log:
        R("logs/{subset}metrics/{method}/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=3000,
        runtime=20,
    params:
        settings=INPUTS.metric_settings,
        videos=lambda wc: videos(wc.category, "test"),
        body=BODY,
        seed=config["seed"],
        n_samples=config["metrics"]["n_samples"],
    script:
        "../scripts/metrics.py"


rule summary:
    input:
        records=metric_records(FIT["run"]),
        loop=[R("loop/summary.md")] if SETTINGS.object_annotation == "loop" and WORLD else [],
        human_eval=[R("metrics/human_eval.md")] if config["human_eval"]["enabled"] else [],
        tuning=[R("metrics/tuning.md")] if SETTINGS.tuned_methods(FIT["run"]) else [],
        # the unseen-interaction probe's table (world.unseen_archetype): the per-frame errors of its categories
        unseen_frames=[R(f"metrics/{m}/{c}.frames.csv") for m in FIT["run"] for c in CATEGORIES if PROBE_VIDEOS[c]],
    output:
        csv=report(
            R("metrics/summary.csv"), caption="../report/summary.rst", category="Tables", labels={"table": "main"}
        ),
        md=R("metrics/summary.md"),
    log:
        R("logs/summary/summary.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        reference=SETTINGS.summary_reference(),
    script:
        "../scripts/summary.py"


rule ablation_summary:
    input:
        records=lambda wc: metric_records(SETTINGS.methods(wc.ablation)),
    output:
        csv=report(
            R("metrics/ablation_{ablation}.csv"),
            caption="../report/ablation.rst",
            category="Tables",
            labels={"table": "{ablation}"},
        ),
        md=R("metrics/ablation_{ablation}.md"),
    log:
        R("logs/summary/ablation_{ablation}.log"),
    wildcard_constraints:
        # the prior diagnosis has its own table (prior_diagnosis_summary below)
        ablation="|".join(a for a in FIT["ablations"] if a != "prior_diagnosis") or "no-ablation",
    conda:
        "../envs/hoi.yaml"
    params:
        reference=SETTINGS.summary_reference(),
    script:
        "../scripts/summary.py"


# Targets of the built-in ablations (an ablation added to fit.ablations is built by naming its file,
# results/metrics/ablation_<name>.md).
rule ablation_losses:
    input:
        R("metrics/ablation_losses.md"),


rule ablation_virtual_cameras:
    input:
        R("metrics/ablation_virtual_cameras.md"),


rule ablation_supervision:
    input:
        R("metrics/ablation_supervision.md"),


rule ablation_prior_diagnosis:
    input:
        R("metrics/ablation_prior_diagnosis.md"),


# The prior diagnosis (synthetic world): the flows the ladder's methods use, measured on the test frames' truth
# (the true item's NLL, the prior's landscape along the test camera's ray) and on their own train frames' truth
# (the landscape), and the ladder's table.
rule prior_diagnosis:
    input:
        unpack(INPUTS.prior_diagnosis),
    output:
        json=R("metrics/prior_diagnosis/{category}.json"),
        png=report(
            R("metrics/prior_diagnosis/{category}.png"),
            caption="../report/prior_diagnosis.rst",
            category="Prior diagnosis",
            labels={"category": "{category}"},
        ),
        tracking=record("prior_diagnosis", "{category}"),
    log:
        R("logs/metrics/prior_diagnosis/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        flows=lambda wc: list(SETTINGS.diagnosis_flows(wc.category)),
        settings=lambda wc: SETTINGS.diagnosis_landscape(wc.category),
        videos=lambda wc: videos(wc.category, "test"),
        train_videos=lambda wc: train_videos(wc.category),
        seed=config["seed"],
    script:
        "../scripts/prior_diagnosis.py"


# The ladder's reference rungs, diagnostics that read the test frames' truth (hoi.fit.references): the perfect
# density (a Gaussian at the true layout, through the fit's L_prior path), the in-sample flow (the default flow's
# settings, trained on the test frames), and the default flow's landscape on its train frames and the test frames.
rule prior_references:
    input:
        unpack(INPUTS.prior_references),
    output:
        json=R("metrics/prior_diagnosis/{category}.references.json"),
        tracking=record("prior_references", "{category}"),
    log:
        R("logs/metrics/prior_diagnosis/{category}.references.log"),
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=60,
    params:
        flow_settings=lambda wc: SETTINGS.flow(wc.category).settings,
        fit_settings=lambda wc: {
            m: SETTINGS.fit(m, wc.category).settings for m in config["metrics"]["prior_diagnosis"]["fits"]
        },
        landscape=config["metrics"]["prior_diagnosis"],
        test_videos=lambda wc: videos(wc.category, "test"),
        train_videos=lambda wc: train_videos(wc.category),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/prior_references.py"


rule prior_diagnosis_summary:
    input:
        records=metric_records(FIT["ablations"].get("prior_diagnosis", [])),
        diagnoses=[R(f"metrics/prior_diagnosis/{c}.json") for c in CATEGORIES],
        references=[R(f"metrics/prior_diagnosis/{c}.references.json") for c in CATEGORIES],
    output:
        md=R("metrics/ablation_prior_diagnosis.md"),
    log:
        R("logs/summary/ablation_prior_diagnosis.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        ladder=FIT["ablations"].get("prior_diagnosis", []),
        labels={m: SETTINGS.rung_label(m) for m in FIT["ablations"].get("prior_diagnosis", [])},
    script:
        "../scripts/prior_diagnosis_summary.py"


# More 2D data, a better prior? The same test videos, the prior and the mean occlusion maps learned from the first
# N train videos (data_scale.train_videos) of a few categories (config/data_scale.yaml renders enough of them).
rule data_scale_summary:
    input:
        data_scale_records(),
    output:
        md=R("metrics/ablation_data_scale.md"),
        png=report(
            R("metrics/ablation_data_scale.png"),
            caption="../report/data_scale.rst",
            category="Tables",
            labels={"table": "data scale"},
        ),
    log:
        R("logs/summary/ablation_data_scale.log"),
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/data_scale_summary.py"


rule ablation_data_scale:
    input:
        R("metrics/ablation_data_scale.md"),


# The paper's BEHAVE table (config/behave.yaml: fit.ablations.behave lists its methods): the BEHAVE protocol's
# SMPL and object chamfer after Procrustes, with the paper's numbers quoted beside them.
if "behave" in FIT["ablations"]:

    rule behave_table:
        input:
            metric_records(FIT["ablations"]["behave"]),
        output:
            R("metrics/behave.md"),
        log:
            R("logs/summary/behave.log"),
        conda:
            "../envs/hoi.yaml"
        script:
            "../scripts/behave_table.py"
