"""The human evaluation's tally: each category's export read back through its key (the shuffle undone) and counted
(hoi.metrics.human_eval); with people's votes not exported yet, the DAG stops here and says what to do."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import pandas as pd

from hoi.joblog import pipeline_job
from hoi.metrics.human_eval import write_tally
from hoi.review.pairwise import EvalPlan, read_votes
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
s = snakemake.params.settings
with pipeline_job(snakemake, "human_eval_tally", {"human_eval": s}, extra_tags={"voter": s["voter"]}) as job:
    i, o, categories = job.input, job.output, job.params.categories
    rounds = dict(zip(categories, i.rounds))
    missing = {c: r for c, r in rounds.items() if not hasattr(i, f"export_{c}")}
    if missing:  # people's votes: human_eval.exports/{category}.json
        raise EvalPlan.of_config(snakemake.config).waiting(missing)
    votes = pd.concat([read_votes(getattr(i, f"export_{c}"), k) for c, k in zip(categories, i.round_keys)])
    table = write_tally(votes, s["methods"], s["voter"], s["seed"], s["margin_cm"], s["overlap"], o.md, o.csv, o.votes)
    job.run.log_metrics(scalar_metrics(table.set_index("category").to_dict("index")))
    job.log.info("%d votes on %d tasks tallied: %s", len(votes), votes["key"].nunique(), o.md)
