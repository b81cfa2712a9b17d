# Frames: decode each video at the configured sampling rate into frames/{category}/{video}.parquet.


rule extract_frames:
    input:
        unpack(INPUTS.video),
    output:
        R("frames/{category}/{video}.parquet"),
        tracking=record("frames", "{category}/{video}"),
    log:
        R("logs/frames/{category}/{video}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        settings=config["frames"],
    script:
        "../scripts/frames.py"


rule frames:
    input:
        all_frames(),
