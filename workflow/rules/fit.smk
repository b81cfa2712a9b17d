# Post-optimisation of the test frames, one job per (method, category): isolation, contact, prior, ours, PHOSA and
# the ablations are entries of config fit.methods (one code path, different weights).


wildcard_constraints:
    method="|".join(FIT["methods"]),


# The initial estimate every method starts from (the detectors' body and object estimates of the test frames), as a
# fit table of init_ columns: the metrics score it once (rule init_metrics).
rule initial_estimate:
    input:
        annotations=lambda wc: annotations_dir(wc.category, "test"),
        detections=lambda wc: detections_files(wc.category, videos(wc.category, "test")),
    output:
        table=R("fit/{category}.initial.parquet"),
        tracking=record("initial_estimate", "{category}"),
    log:
        R("logs/fit/initial/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        videos=lambda wc: videos(wc.category, "test"),
        seed=config["seed"],
    script:
        "../scripts/initial_estimate.py"


rule fit:
    input:
        unpack(INPUTS.fit),
    output:
        table=R("{subset}fit/{method}/{category}.parquet"),
        tracking=record("fit", "{subset}{method}/{category}"),
    log:
        R("logs/{subset}fit/{method}/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
        gpu=0,  # a profile may request one (set-resources: fit: gpu: 1); the fit itself runs on the CPU today
    params:
        settings=lambda wc: SETTINGS.fit(wc.method, wc.category).params,
        videos=lambda wc: videos(wc.category, "test"),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/fit.py"


rule fits:
    input:
        fits(FIT["run"]),


# Fits of the train videos the default flow held out (hoi.fit.validation): where fit and flow settings are chosen,
# never on a test video. One job per (method, category) of fit.validation; the table metrics/validation_fits.md.
rule validation_fit:
    input:
        unpack(INPUTS.validation_fit),
    output:
        table=R("validation/fit/{method}/{category}.parquet"),
        json=R("validation/fit/{method}/{category}.json"),
        tracking=record("validation_fit", "{method}/{category}"),
    log:
        R("logs/validation/fit/{method}/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        settings=lambda wc: SETTINGS.fit(wc.method, wc.category).params,
        videos=lambda wc: train_videos(wc.category),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/validation_fit.py"


rule validation_fits_summary:
    input:
        [R(f"validation/fit/{m}/{c}.json") for m in FIT["validation"] for c in CATEGORIES],
    output:
        R("metrics/validation_fits.md"),
    log:
        R("logs/summary/validation_fits.log"),
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/validation_summary.py"


rule validation_fits:
    input:
        R("metrics/validation_fits.md"),
