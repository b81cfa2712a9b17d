# A tiny world for tests: two categories, a handful of short, small videos.
results: results-test
seed: 1
categories: [basketball, skateboard]
body: {kind: anny, model_path: null, cache_dir: null}
data: {source: synthetic, manifest: null}
world:
  defaults:
    videos: {train: 4, test: 1}
    fps: 4
    duration_s: 3.0
    width: 192
    height: 192
  per_category: {}
frames: {sample_fps: 2, jpeg_quality: 85}
tracking: {uri: null, experiment: hoi-test}
knn: {defaults: {k: 4, similarity_threshold: 0.05}, per_category: {}}
flow: {defaults: {depth: 2, width: 32, image_size: 32, batch_size: 4, neighbours_per_anchor: 2, max_steps: 10,
                  log_every: 5, checkpoint_every: 5, validation_videos: 1}, per_category: {}}
fit: {defaults: {steps_object: 20, steps_relative: 15, steps_all: 5, max_correspondences: 60, virtual_cameras: 2}, per_category: {}}
metrics: {n_samples: 2000}
loop: {seed_fraction: 0.25, review_share: 0.25, max_rounds: 2, train: {steps: 30, batch: 4, width: 8, crop_size: 32}}
human_eval: {overlap: 2, size: 96}
