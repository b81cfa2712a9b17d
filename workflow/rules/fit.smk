# Post-optimisation of the test frames, one job per (method, category): isolation, contact, prior, ours, PHOSA and
# the ablations are entries of config fit.methods (one code path, different weights).


wildcard_constraints:
    method="|".join(FIT["methods"]),


rule fit:
    input:
        unpack(fit_inputs),
    output:
        R("{subset}fit/{method}/{category}.parquet"),
    params:
        settings=_fit_settings_without_flow,
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        body=config["body"],
        seed=config["seed"],
        tracking=job_tracking("fit"),
    log:
        R("logs/{subset}fit/{method}/{category}.log"),
    threads: 1
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/fit.py"


rule fits:
    input:
        fits(FIT["run"]),
