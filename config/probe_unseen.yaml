# make probe (docs/evidence.md, "Unseen interactions"): the unseen-interaction probe, layered on the default config
# (--configfile config/config.yaml config/probe_unseen.yaml). In each category with at least 3 archetypes one
# archetype (seeded) is held out of every train video, and extra test videos all show it; their frames are scored
# apart from the headline: metrics/summary.md's "Unseen interactions (probe)" table, ours against contact only
# (target: at most 2 cm worse in the mean). Cello and violin have 2 archetypes and no probe, so they are left out.
results: results-probe
categories: [barbell, baseball_bat, basketball, bicycle, skateboard, tennis_racket]
world:
  defaults:
    # at least 30 scored probe frames per category: a video has 3 frames, some left out by the interaction filter
    # (an object put aside, boxes apart). Measured on this world (seed 0): 16 videos give 40-46 scored frames;
    # tennis_racket's held-out serve loses a third of its frames to the filter (16 videos: 25), so 24 there (39).
    unseen_archetype: {videos: 16}
  per_category:
    tennis_racket: {unseen_archetype: {videos: 24}}
fit:
  run: [contact, prior, ours]   # the probe's question: does the prior degrade gracefully, ours no worse than contact
  tuning: {enabled: true}       # each method tuned on its own held-out train videos (the grids of config.yaml), as make seeds
