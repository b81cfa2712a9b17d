# The in-the-wild world with few videos (the default world before the one of 32 + 8 videos of 3 frames each): 8 train
# and 2 test videos of 12 frames each, one train video held out to validate the flow; every other property as the
# default world's. The same number of frames as the default, over a quarter of the videos:
#   snakemake --cores 2 all ablation_losses --configfile config/world_few_videos.yaml --config results=results-few-videos
world:
  defaults:
    videos: {train: 8, test: 2}
    fps: 0.2
flow:
  defaults:
    validation_videos: 1
