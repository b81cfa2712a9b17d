# Local execution (make demo uses it): two cores, show why jobs run, keep going past a broken video.
cores: 2
printshellcmds: true
rerun-triggers: [mtime, params, input, software-env]
show-failed-logs: true
keep-going: true
rerun-incomplete: true   # a job killed mid-run (kill -9, power loss) reruns; its partial outputs are never used
