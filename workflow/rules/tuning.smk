# One tuning budget per method (config fit.tuning; hoi.settings.tuning, hoi.fit.tuning). With fit.tuning.enabled,
# every method of fit.tuning.grids is fitted on the default flow's held-out train videos once per setting of its
# grid (validation_fit's library call, the setting merged into the method's settings), the setting with the lowest
# mean over categories is chosen, and the method's test fits and their metrics read the choice (tuning/{method}.json,
# an input: JobInputs.tuning_choice). No tuning job reads a test video.


rule tuning_fit:
    input:
        unpack(INPUTS.tuning_fit),
    output:
        table=R("tuning/fit/{method}/s{setting}/{category}.parquet"),
        json=R("tuning/fit/{method}/s{setting}/{category}.json"),
        tracking=record("tuning_fit", "{method}/s{setting}/{category}"),
    log:
        R("logs/tuning/fit/{method}/s{setting}/{category}.log"),
    wildcard_constraints:
        setting=r"[0-9]+",
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        settings=lambda wc: SETTINGS.tuning_fit(wc.method, int(wc.setting), wc.category).params,
        videos=lambda wc: train_videos(wc.category),
        body=BODY,
        seed=config["seed"],
    script:
        "../scripts/validation_fit.py"


rule tuning_choice:
    input:
        INPUTS.tuning_records,
    output:
        json=R("tuning/{method}.json"),
        md=R("tuning/{method}.md"),
        tracking=record("tuning_choice", "{method}"),
    log:
        R("logs/tuning/{method}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        grid=lambda wc: SETTINGS.tuning_grid(wc.method),
    script:
        "../scripts/tuning_choice.py"


# the Tuning section of metrics/summary.md: the choices of the main table's tuned methods
rule tuning_summary:
    input:
        [R(f"tuning/{m}.json") for m in SETTINGS.tuned_methods(FIT["run"])],
    output:
        R("metrics/tuning.md"),
    log:
        R("logs/summary/tuning.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        methods=FIT["run"],
    script:
        "../scripts/tuning_summary.py"


rule tuning:
    input:
        [R(f"tuning/{m}.{ext}") for m in SETTINGS.tuned_methods() for ext in ("json", "md")],
