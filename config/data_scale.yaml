# The data-scale ablation (snakemake --cores 2 --configfile config/data_scale.yaml ablation_data_scale): three
# categories rendered with 64 train videos and 2 test videos each, the prior and the mean
# occlusion maps learned from 8, 16, 32 and 64 of them, the same test videos for all.
results: results-data-scale
categories: [bicycle, cello, skateboard]
world:
  defaults:
    videos: {train: 64, test: 2}
    fps: 0.2          # 12 frames per video, as when the ablation was measured
flow:
  defaults:
    validation_videos: 1
    max_steps: 4000   # every subset may train to its held-out NLL's early stop (900 cut the larger sets short)
    # this ablation's flows stop on their held-out NLL (the previous default), so that each subset trains as long as
    # its data supports; the data-scale table of docs/measurements.md was measured so
    patience: 12
    select_best: true
data_scale:
  categories: [bicycle, cello, skateboard]
  train_videos: [8, 16, 32, 64]
  methods: [ours, prior]
fit:
  defaults:
    lambda_prior: 0.1   # the data-scale table of docs/measurements.md was measured at the paper's WildHOI weight
  methods:
    # the prior-weight rungs of the diagnosis stay x0.1 and x10 of this world's weight
    ours_prior_div10: {lambda_prior: 0.01}
    ours_prior_x10: {lambda_prior: 1.0}
  run: [isolation]
