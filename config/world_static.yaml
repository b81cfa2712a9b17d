# The static world (the default world before the in-the-wild one): each video a continuous 4-s clip from one
# static camera, the person never turning, the hands exactly on the handle, the object's size 1 +- 15% of the
# template, no left/right confusions, one part palette per category, drawn archetypes, 8 train and 2 test videos (one held out to validate the flow). Kept so that both worlds can be run and compared:
#   snakemake --cores 2 --configfile config/world_static.yaml --config results=results-static
world:
  defaults:
    videos: {train: 8, test: 2}
    fps: 6
    duration_s: 4.0
    action_phase: continuous
    archetypes: drawn
    grip_offset_m: 0.0
    camera: {path: {turn_deg: 0, elevation_deg: 0, zoom: 0, shake_deg: 0}}
    detector: {keypoint_inversion: 0.0}
    object_colours: per_category
  per_category:
    barbell: {object_size: null}
    baseball_bat: {object_size: null}
    basketball: {object_size: null}
    bicycle: {object_size: null}
    cello: {object_size: null}
    skateboard: {object_size: null}
    tennis_racket: {object_size: null}
    violin: {object_size: null}
flow:
  defaults:
    validation_videos: 1
    # Early stopping on the validation NLL and the best weights, as before: on this world's held-out train videos
    # (validation_fits, one video per category) the flows trained to the end (the default world's choice) fit worse:
    # ours 18.27 cm against 18.04, prior only 20.05 against 17.77, better in only 3 and 4 of 8 categories (docs/measurements.md).
    patience: 12
    select_best: true
fit:
  defaults:
    # The paper's WildHOI weight. On this world's held-out train videos (validation_fits) no other value won at
    # least 6 of 8 categories for ours: 0.3 17.81 cm (5 of 8), 1.0 18.69 (5), 3.0 20.09 (4), against 18.04 (docs/measurements.md).
    lambda_prior: 0.1
  methods:
    # the prior-weight rungs of the diagnosis stay x0.1 and x10 of this world's weight
    ours_prior_div10: {lambda_prior: 0.01}
    ours_prior_x10: {lambda_prior: 1.0}
