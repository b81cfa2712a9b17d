# The human-in-the-loop object annotation (target loop; hoi.loop): round 0 clicks a few train frames, each round
# trains the pose model and predicts every frame, people review the least confident train frames and click the
# wrong ones, until few are flagged. Paths: loop/{category}/inputs/{split}.parquet (what a detector gives),
# loop/{category}/r{round}/ (tasks, answers, labels, model, predictions, state), and the loop's annotations as
# detections tables, loop/{category}/{split}.detections.parquet, which the rest of the DAG reads with
# data.object_annotation: loop. Who answers is the annotator interface: the simulated person of the synthetic world
# (hoi.synth.annotator, the only rule of the loop that reads truth), or a person in Label Studio.


rule loop_inputs:
    input:
        detections=lambda wc: producer_detections(wc.category, videos(wc.category, wc.split)),
        frames=lambda wc: frames_files(wc.category, videos(wc.category, wc.split)),
    output:
        R("loop/{category}/inputs/{split}.parquet"),
    log:
        R("logs/loop_inputs/{category}/{split}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        videos=lambda wc: videos(wc.category, wc.split),
    script:
        "../scripts/loop_inputs.py"


rule loop_start:
    input:
        R("loop/{category}/inputs/train.parquet"),
    output:
        R("loop/{category}/start.tasks.parquet"),
    log:
        R("logs/loop_start/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        settings=lambda wc: INPUTS.loop_round_settings(wc.category),
    script:
        "../scripts/loop_start.py"


rule loop_test_tasks:
    input:
        R("loop/{category}/inputs/test.parquet"),
    output:
        R("loop/{category}/test.tasks.parquet"),
    log:
        R("logs/loop_test_tasks/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        settings=lambda wc: INPUTS.loop_settings(wc.category),
    script:
        "../scripts/loop_test_tasks.py"


if config["loop"]["annotator"] == "simulated":

    rule loop_answers:
        input:
            unpack(INPUTS.loop_answers),
        output:
            R("loop/{category}/{stage}/answers.parquet"),
        log:
            R("logs/loop_answers/{category}/{stage}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            videos=lambda wc: videos(wc.category),
            reviewer=config["loop"]["reviewer"],
            seed=config["seed"],
        script:
            "../scripts/loop_answers_simulated.py"

else:

    rule loop_labelstudio_round:
        input:
            tasks=lambda wc: INPUTS.loop_tasks(wc.category, wc.stage),
            frames=lambda wc: frames_files(wc.category, videos(wc.category)),
        output:
            directory(R("loop/{category}/{stage}/labelstudio")),
        log:
            R("logs/loop_labelstudio_round/{category}/{stage}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            videos=lambda wc: videos(wc.category),
            clicks=lambda wc: INPUTS.loop_settings(wc.category)["clicks"],
        script:
            "../scripts/loop_labelstudio_round.py"

    rule loop_answers:
        input:
            unpack(INPUTS.loop_answers),
            round=R("loop/{category}/{stage}/labelstudio"),
        output:
            R("loop/{category}/{stage}/answers.parquet"),
        log:
            R("logs/loop_answers/{category}/{stage}.log"),
        conda:
            "../envs/hoi.yaml"
        script:
            "../scripts/loop_answers_labelstudio.py"


rule loop_train:
    input:
        unpack(INPUTS.loop_train),
    output:
        labels=R("loop/{category}/r{round}/labels.parquet"),
        model=R("loop/{category}/r{round}/model.pt"),
        tracking=record("loop_train", "{category}/r{round}"),
    log:
        R("logs/loop_train/{category}/r{round}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        settings=lambda wc: INPUTS.loop_round_settings(wc.category),
        videos=lambda wc: videos(wc.category, "train"),
    script:
        "../scripts/loop_train.py"


rule loop_predict:
    input:
        unpack(INPUTS.loop_predict),
    output:
        train=R("loop/{category}/r{round}/predictions.train.parquet"),
        test=R("loop/{category}/r{round}/predictions.test.parquet"),
        tasks=R("loop/{category}/r{round}/review.tasks.parquet"),
        state=R("loop/{category}/r{round}/state.json"),
        tracking=record("loop_predict", "{category}/r{round}"),
    log:
        R("logs/loop_predict/{category}/r{round}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        settings=lambda wc: INPUTS.loop_round_settings(wc.category),
        videos=lambda wc: videos(wc.category),
    script:
        "../scripts/loop_predict.py"


rule loop_annotations:
    input:
        unpack(INPUTS.loop_annotations),
    output:
        R("loop/{category}/{split}.detections.parquet"),
    log:
        R("logs/loop_annotations/{category}/{split}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        videos=lambda wc: videos(wc.category, wc.split),
        settings=lambda wc: INPUTS.loop_settings(wc.category),
    script:
        "../scripts/loop_annotations.py"


rule loop_metrics:
    input:
        unpack(INPUTS.loop_metrics),
    output:
        R("loop/{category}/metrics.json"),
        tracking=record("loop_metrics", "{category}"),
    log:
        R("logs/loop_metrics/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        reviewer=config["loop"]["reviewer"],
        videos=lambda wc: videos(wc.category),
        fov_deg=lambda wc: SETTINGS.stage("annotate", wc.category)["fov_deg"],
    script:
        "../scripts/loop_metrics.py"


rule loop_summary:
    input:
        [R(f"loop/{c}/metrics.json") for c in CATEGORIES],
    output:
        R("loop/summary.md"),
    log:
        R("logs/loop_summary.log"),
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/loop_summary.py"


rule loop:
    input:
        R("loop/summary.md")
        if WORLD
        else [R(f"loop/{c}/{s}.detections.parquet") for c in CATEGORIES for s in ("train", "test")],
