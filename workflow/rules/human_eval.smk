# The paper's human evaluation (target human_eval; docs/human_eval.md; hoi.metrics.human_eval_round writes a round,
# hoi.review.pairwise reads its votes): per test frame, one image per method (the frame with the reconstruction drawn
# over it, the reconstruction alone from other views, with cameras placed from the two fitted bodies: the round reads
# no truth), shown left and right in an order drawn per frame, as Label Studio tasks. Who votes is the voter
# interface: the synthetic world's simulated voter (hoi.synth.voter, which votes by the metrics' per-frame errors), or
# people in Label Studio (the tally waits for each category's export). The tally undoes the shuffle:
# metrics/human_eval.{md,csv}, and the summary's section with human_eval.enabled.
import hoi.review.pairwise

HUMAN_EVAL = hoi.review.pairwise.EvalPlan.of_config(config)


rule human_eval_round:
    input:
        unpack(body_inputs),
        fits=lambda wc: [R(f"fit/{m}/{wc.category}.parquet") for m in HUMAN_EVAL.methods],
        frames=lambda wc: HUMAN_EVAL.round_frames(wc.category, frames_files(wc.category, videos(wc.category, "test"))),
    output:
        round=directory(R("human_eval/{category}/round")),
        key=R("human_eval/{category}/key.json"),
    log:
        R("logs/human_eval/round/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        # the unseen-interaction probe's videos (world.unseen_archetype) are left out: the tally is a headline
        settings=lambda wc: {
            **HUMAN_EVAL.settings,
            **({"exclude_videos": PROBE_VIDEOS[wc.category]} if PROBE_VIDEOS.get(wc.category) else {}),
        },
        videos=lambda wc: videos(wc.category, "test"),
        body=BODY,
    script:
        "../scripts/human_eval_round.py"


if HUMAN_EVAL.voter == "simulated":

    rule human_eval_votes:
        input:
            round=R("human_eval/{category}/round"),
            key=R("human_eval/{category}/key.json"),
            frames=lambda wc: [R(p) for p in HUMAN_EVAL.metric_frames(wc.category, DATASET.has_truth(wc.category))],
        output:
            R("human_eval/{category}/export.json"),
        log:
            R("logs/human_eval/votes/{category}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            methods=HUMAN_EVAL.methods,
            margin_cm=HUMAN_EVAL.margin_cm,
            overlap=HUMAN_EVAL.settings["overlap"],
        script:
            "../scripts/human_eval_votes_simulated.py"


rule human_eval_tally:
    input:
        unpack(lambda wc: HUMAN_EVAL.exports(RESULTS)),
        round_keys=[R(f"human_eval/{c}/key.json") for c in HUMAN_EVAL.categories],
        rounds=[R(f"human_eval/{c}/round") for c in HUMAN_EVAL.categories],
    output:
        md=R("metrics/human_eval.md"),
        csv=report(
            R("metrics/human_eval.csv"),
            caption="../report/human_eval.rst",
            category="Tables",
            labels={"table": "human evaluation"},
        ),
        votes=R("metrics/human_eval.votes.csv"),
        tracking=record("human_eval_tally", "tally"),
    log:
        R("logs/human_eval/tally.log"),
    conda:
        "../envs/hoi.yaml"
    params:
        categories=HUMAN_EVAL.categories,
        settings=HUMAN_EVAL.tally_settings(),
    script:
        "../scripts/human_eval_tally.py"


rule human_eval:
    input:
        R("metrics/human_eval.md"),
        [R("metrics/summary.md")] if HUMAN_EVAL.enabled and all(DATASET.has_truth(c) for c in CATEGORIES) else [],
