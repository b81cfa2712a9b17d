# The static world (the default world before the in-the-wild one): each video a continuous 4-s clip from one
# static camera, the person never turning, the hands exactly on the handle, the object's size 1 +- 15% of the
# template, no left/right confusions, drawn archetypes, 8 train and 2 test videos (one held out to validate the flow). Kept so that both worlds can be run and compared:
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
