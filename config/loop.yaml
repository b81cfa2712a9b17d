# The larger world where the human-in-the-loop object annotation matters: 2 categories of 64 train and 16 test
# videos of 12 frames each (768 train frames a category; every other property as the default world's), with the
# rest of the DAG reading the loop's annotations:
#   snakemake --cores 2 loop_summary --configfile config/loop.yaml
results: results-loop
categories: [skateboard, cello]
world:
  defaults:
    videos: {train: 64, test: 16}
    fps: 0.2
flow:
  defaults:
    validation_videos: 8
