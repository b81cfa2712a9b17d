"""The human evaluation's tally: each category's export read back through its key (the shuffle undone) and counted
(hoi.metrics.human_eval); with people's votes not exported yet, the DAG stops here and says what to do."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import pandas as pd

from hoi.joblog import pipeline_job
from hoi.metrics.human_eval import write_tally
from hoi.review.pairwise import EvalPlan, read_votes

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, o, s, categories = job.input, job.output, job.params.settings, job.params.categories
    rounds = dict(zip(categories, i.rounds))
    missing = {c: r for c, r in rounds.items() if not hasattr(i, f"export_{c}")}
    if missing:  # people's votes: human_eval.exports/{category}.json
        raise EvalPlan.of_config(snakemake.config).waiting(missing)
    votes = pd.concat([read_votes(getattr(i, f"export_{c}"), k) for c, k in zip(categories, i.round_keys)])
    write_tally(votes, s["methods"], s["voter"], s["seed"], s["margin_cm"], s["overlap"], o.md, o.csv, o.votes)
    job.log.info("%d votes on %d tasks tallied: %s", len(votes), votes["key"].nunique(), o.md)
