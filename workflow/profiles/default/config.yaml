# Local execution (make demo uses it): two cores, show why jobs run, keep going past a broken video.
cores: 2
printshellcmds: true
rerun-triggers: [mtime, params, input, software-env]
show-failed-logs: true
keep-going: true
rerun-incomplete: true   # a job killed mid-run (kill -9, power loss) reruns; its partial outputs are never used
# Greedy job selection: it ranks the ready jobs by the reward the ILP maximises (priority, then input size), but
# solves no ILP over every ready job at each step (the default world's 320 frames jobs are ready at once:
# 95 s against 110 s for them on one core, 7 s against 14 s for 400 echo jobs)
scheduler: greedy
