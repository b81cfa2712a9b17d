"""A round's votes by the synthetic world's simulated voter (a simulation, not people: hoi.synth.voter), as a Label
Studio export."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.synth.voter import simulated_export

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, p = job.input, job.params
    counts = simulated_export(i.round, i.key, dict(zip(p.methods, i.frames)), p.margin_cm, p.overlap, job.output[0])
    job.log.info("simulated voter (not people), %s: %s", job.wildcards.category, counts)
