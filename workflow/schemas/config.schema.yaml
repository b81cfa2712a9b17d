$schema: "https://json-schema.org/draft/2020-12/schema"
title: hoi pipeline configuration
type: object
additionalProperties: false
required: [results, seed, categories]
$defs:
  category:
    description: "an object category: the 8 WildHOI categories (packaged specs) or BEHAVE's 20 objects (templates
      from the dataset's meshes, data.source: behave)"
    enum: [barbell, baseball_bat, basketball, bicycle, cello, skateboard, tennis_racket, violin,
           backpack, boxlarge, boxlong, boxmedium, boxsmall, boxtiny, chairblack, chairwood, keyboard, monitor,
           plasticcontainer, stool, suitcase, tablesmall, tablesquare, toolbox, trashbin, yogaball, yogamat]
  range:
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  world_settings:
    type: object
    additionalProperties: false
    properties:
      videos:
        type: object
        additionalProperties: false
        properties:
          train: {type: integer, minimum: 1, default: 32}
          test: {type: integer, minimum: 1, default: 8}
        default: {}
      fps: {type: number, exclusiveMinimum: 0, maximum: 60, default: 0.05}
      duration_s: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 60.0}
      width: {type: integer, minimum: 32, maximum: 2048, default: 256}
      height: {type: integer, minimum: 32, maximum: 2048, default: 256}
      away_fraction: {type: number, minimum: 0, maximum: 1, default: 0.25}
      archetypes: {enum: [drawn, balanced], default: balanced, description: "drawn: each video draws its archetype by weight; balanced: the train videos cycle through them and the test videos draw among those"}
      object_colours: {enum: [per_video, per_category], default: per_video, description: "per_video: each video draws its own part colours (products differ); per_category: one palette per category, tinted per video"}
      unseen_archetype:
        description: "the unseen-interaction probe (docs/evidence.md): with videos N > 0, each category of at least 3 archetypes holds one (seeded) out of every train video and gets N more test videos showing it, scored apart from the headline; 0: off"
        type: object
        additionalProperties: false
        properties:
          videos: {type: integer, minimum: 0, default: 0}
        default: {}
      action_phase: {enum: [continuous, sampled], default: sampled, description: "sampled: each frame shows a random phase of the action (frames seconds apart in a long video)"}
      object_size:
        description: "the object's size among the category's products, relative to its template (the typical size the fit starts from); null: 1 +- archetype_jitter.scale"
        type: ["object", "null"]
        additionalProperties: false
        required: [relative]
        properties:
          relative: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
          weights: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
        default: null
      grip_offset_m: {type: number, minimum: 0, default: 0.03, description: "std (m, per axis, object frame) of each reach target's offset from the exact handle point, per video"}
      actor:
        type: object
        additionalProperties: false
        properties:
          beta_std: {type: number, minimum: 0, default: 0.8}
        default: {}
      archetype_jitter:
        type: object
        additionalProperties: false
        properties:
          pose_rad: {type: number, minimum: 0, default: 0.08}
          object_rot_rad: {type: number, minimum: 0, default: 0.08}
          object_transl_m: {type: number, minimum: 0, default: 0.03}
          scale: {type: number, minimum: 0, maximum: 0.5, default: 0.15}
        default: {}
      camera:
        type: object
        additionalProperties: false
        properties:
          azimuth_deg: {$ref: "#/$defs/range", default: [0, 360]}
          elevation_deg: {$ref: "#/$defs/range", default: [-5, 35]}
          distance_scale: {$ref: "#/$defs/range", default: [1.0, 1.6]}
          fov_deg: {$ref: "#/$defs/range", default: [35, 65]}
          path:
            description: "the viewpoint's change over a video, from its first to its last frame (all 0: a static camera)"
            type: object
            additionalProperties: false
            properties:
              turn_deg: {type: number, minimum: 0, maximum: 360, default: 90, description: "the person's turn relative to the camera: uniform in +-turn_deg"}
              elevation_deg: {type: number, minimum: 0, maximum: 45, default: 10}
              zoom: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "the focal length's change, a fraction of the framing margin (distance_scale - 1)"}
              shake_deg: {type: number, minimum: 0, maximum: 10, default: 0.5, description: "std of a handheld camera's per-frame rotation jitter"}
            default: {}
        default: {}
      detector:
        type: object
        additionalProperties: false
        properties:
          box_jitter: {type: number, minimum: 0, default: 0.03}
          mask_boundary_px: {type: integer, minimum: 0, default: 2}
          keypoint_px: {type: number, minimum: 0, default: 2.5}
          keypoint_occluded_px: {type: number, minimum: 0, default: 8.0}
          keypoint_dropout: {type: number, minimum: 0, maximum: 1, default: 0.05}
          keypoint_inversion: {type: number, minimum: 0, maximum: 1, default: 0.03, description: "per frame, the probability of a left/right swap of the body's keypoints"}
          body_pose_rad: {type: number, minimum: 0, default: 0.12}
          body_beta: {type: number, minimum: 0, default: 0.3}
          body_rot_deg: {type: number, minimum: 0, default: 3.0}
          body_depth_log_std: {type: number, minimum: 0, default: 0.15}
          body_focal_px: {type: number, exclusiveMinimum: 0, default: 5000.0}
          object_rot_deg: {type: number, minimum: 0, default: 12.0}
          object_depth_log_std: {type: number, minimum: 0, default: 0.35}
          object_pixel_px: {type: number, minimum: 0, default: 4.0}
          click_px: {type: number, minimum: 0, default: 1.5}
        default: {}
  annotate_settings:
    type: object
    additionalProperties: false
    properties:
      iou_threshold: {type: number, minimum: 0, maximum: 1, default: 0.0}
      fov_deg: {type: number, exclusiveMinimum: 5, exclusiveMaximum: 170, default: 55.0}
      body:
        type: object
        additionalProperties: false
        properties:
          steps: {type: integer, minimum: 0, default: 80}
          lr: {type: number, exclusiveMinimum: 0, default: 0.03}
          sigma_px: {type: number, exclusiveMinimum: 0, default: 30.0}
          pose_prior: {type: number, minimum: 0, default: 2.0}
          shape_prior: {type: number, minimum: 0, default: 0.5}
          smooth: {type: number, minimum: 0, default: 5.0}
        default: {}
      object:
        type: object
        additionalProperties: false
        properties:
          iters: {type: integer, minimum: 0, default: 100}
          smooth_weight: {type: number, minimum: 0, default: 1.0}
          min_clicks: {type: integer, minimum: 3, default: 4}
          n_restarts: {type: integer, minimum: 0, default: 3, description: "rotations tried around the init"}
        default: {}
  knn_settings:
    type: object
    additionalProperties: false
    properties:
      k: {type: integer, minimum: 1, default: 16}
      mode: {enum: [paper, plain, gt], default: paper}
      n_iters: {type: integer, minimum: 1, default: 30}
      delta: {type: number, minimum: 0, default: 0.001}
      similarity_threshold: {type: number, minimum: 0, default: 0.2, description: "paper mode, the authors' rule:
          reject a candidate whose viewpoint difference to a member (mean |a/|a| - b/|b||, rays and camera centre
          each unit-normalised) is below this; 0.2 as the authors (~29 degrees of azimuth); 0 disables"}
      alpha: {type: number, minimum: 0, maximum: 1, default: 0.5}
      max_distance: {type: ["number", "null"], exclusiveMinimum: 0, default: 0.15}
      flip: {type: boolean, default: true}
      permutations: {type: boolean, default: true}
      shrink_k: {type: boolean, default: true}
  flow_settings:
    type: object
    additionalProperties: false
    properties:
      supervision: {enum: ["2d-knn", "2d-gt", "3d"], default: "2d-knn"}
      condition: {enum: [image, keypoints, archetype, none], default: image, description: "archetype: the true archetype (synthetic world; a prior-diagnosis oracle)"}
      annotations: {enum: [annotated, oracle], default: annotated, description: "oracle: train on the frames' true 2.5D items (synthetic world; a prior-diagnosis oracle)"}
      coupling: {enum: [affine, additive], default: affine}
      depth: {type: integer, minimum: 1, default: 4}
      width: {type: integer, minimum: 8, default: 256}
      image_size: {type: integer, minimum: 16, maximum: 256, default: 32}
      batch_size: {type: integer, minimum: 1, default: 16}
      epochs: {type: integer, minimum: 1, default: 150}
      max_steps: {type: ["integer", "null"], minimum: 1, default: 1500}
      lr: {type: number, exclusiveMinimum: 0, default: 0.0005}
      neighbours_per_anchor: {type: ["integer", "null"], minimum: 0, default: 8}
      anchor_weight: {type: number, minimum: 0, description: "weight of the anchor's own item in the flow's loss (1 when unset); 0 trains on the neighbours only, for condition: keypoints, whose condition is the anchor item"}
      log_every: {type: integer, minimum: 1, default: 25}
      checkpoint_every: {type: integer, minimum: 1, default: 100}
      cnn_width: {type: integer, minimum: 1, default: 8}
      encoder: {enum: [cnn, resnet18, resnet34, resnet50], default: cnn, description: "the image encoder: the small CNN, or a ResNet of torchvision's layout (a GPU budget; pretrained start: flow.encoder_weights)"}
      cond_dim: {type: integer, minimum: 1, default: 128}
      cond_dropout: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.3}
      weight_decay: {type: number, minimum: 0, default: 0.01}
      noise: {type: number, minimum: 0, default: 0.04}
      camera_noise: {type: ["number", "null"], minimum: 0, default: null}
      val_noise: {type: ["number", "null"], minimum: 0, default: 0.001}
      select_best: {type: boolean, default: false}
      patience: {type: ["integer", "null"], minimum: 1, default: null}
      virtual_views: {type: integer, minimum: 1, default: 16}
      validation_videos: {type: integer, minimum: 0, default: 4, description: "whole train videos held out to validate on (early stopping, kept weights); never a test video"}
      augment:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean}
          shift: {type: number, minimum: 0}
          scale: {type: number, minimum: 0}
          rotation: {type: number, minimum: 0}
          rotation_prob: {type: number, minimum: 0, maximum: 1}
          colour: {type: number, minimum: 0}
  fit_settings:
    type: object
    additionalProperties: false
    properties:
      steps_object: {type: integer, minimum: 0, default: 100, description: "phase 1: the object pose and scale against the image only"}
      steps_relative: {type: integer, minimum: 0, default: 160, description: "phase 2: the object and the virtual cameras with every object term, the body fixed (the authors' first phase)"}
      steps_all: {type: integer, minimum: 0, default: 40, description: "phase 3: everything (the authors' second phase)"}
      lr: {type: number, exclusiveMinimum: 0, default: 0.02}
      lambda_j: {type: number, minimum: 0, default: 0.01}
      lambda_coor: {type: number, minimum: 0, default: 0.1}
      lambda_norm: {type: number, minimum: 0, default: 1.0}
      lambda_scale: {type: number, minimum: 0, default: 0.1, description: "(s - 1)^2 on the object's relative scale (the authors' obj_scale weight)"}
      lambda_prior: {type: number, minimum: 0, default: 1.0}
      lambda_contact: {type: number, minimum: 0, default: 1.0}
      pose_weight: {type: number, minimum: 0, default: 0.05}
      shape_weight: {type: number, minimum: 0, default: 0.05}
      virtual_cameras: {type: integer, minimum: 1, default: 16}
      camera_lr_scale: {type: number, exclusiveMinimum: 0, default: 1.0, description: "the virtual cameras' learning rate relative to lr (the authors: 1e-3 against 0.05, for 5000 steps)"}
      eta: {type: number, minimum: 0, default: 0.05}
      body_global: {enum: [fixed, free], default: free, description: "the body's global pose in phase 3: free (optimised) or fixed at the estimate (the authors' code)"}
      max_contact_candidates: {type: integer, minimum: 1, default: 256, description: "per side and frame, those of largest weight (a CPU budget)"}
      prior_reduction: {enum: [per_dim, full], default: per_dim, description: "per_dim: -log p / D (the authors' code); full: -log p (the paper's equation)"}
      contact_form: {enum: [paper, normalised], default: paper, description: "paper: min_j a_i b_j d_ij, plain means (paper and authors' code); normalised: weight-normalised chamfer"}
      trim: {type: number, minimum: 0, maximum: 0.5, default: 0.02}
      interaction: {enum: [wildhoi, phosa, oracle], default: wildhoi, description: "oracle: the true 3D layout as a fixed target (synthetic world; the prior diagnosis)"}
      lambda_coarse: {type: number, minimum: 0, default: 0.0}
      lambda_fine: {type: number, minimum: 0, default: 0.0}
      lambda_depth: {type: number, minimum: 0, default: 0.0}
      lambda_layout: {type: number, minimum: 0, default: 0.0, description: "oracle interaction: weight of the mean squared distance (m^2) to the true layout"}
      fine_threshold: {type: number, exclusiveMinimum: 0, default: 0.3}
      depth_stride: {type: integer, minimum: 1, default: 4}
      max_correspondences: {type: integer, minimum: 4, default: 300}
      log_every: {type: integer, minimum: 1, default: 20}
      flow: {type: ["string", "null"], default: null, description: "a flow variant name (flow/{variant}/{category}.pt); null = flow/{category}.pt"}
  tuning_setting:
    description: "one setting of a method's tuning grid: some of its own interaction weights, each > 0 (the
      regularisation weights stay shared)"
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      lambda_prior: {type: number, exclusiveMinimum: 0}
      lambda_contact: {type: number, exclusiveMinimum: 0}
      lambda_coarse: {type: number, exclusiveMinimum: 0}
      lambda_fine: {type: number, exclusiveMinimum: 0}
      lambda_depth: {type: number, exclusiveMinimum: 0}
properties:
  results: {type: string, description: "results root"}
  seed: {type: integer, minimum: 0}
  categories:
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/category"}
  body:
    type: object
    additionalProperties: false
    properties:
      kind: {enum: [anny, smpl, smplh, smplx], default: anny}
      model_path: {type: ["string", "null"], default: null}
      cache_dir: {type: ["string", "null"], default: null}
    default: {}
  data:
    type: object
    additionalProperties: false
    properties:
      source: {enum: [synthetic, manifest, wildhoi, behave], default: synthetic}
      manifest: {type: ["string", "null"], default: null}
      wildhoi_root: {type: ["string", "null"], default: null}
      behave_root: {type: ["string", "null"], default: null, description: "the BEHAVE dataset folder (split.json,
        sequences/, calibs/, objects/) when source = behave"}
      object_annotation: {enum: [clicks, loop], default: clicks, description: "clicks: the producer's object clicks on
        every frame (and its object estimate and maps); loop: the human-in-the-loop annotation's poses and maps
        (loop/{category}/{split}.detections.parquet)"}
    default: {}
  world:
    type: object
    additionalProperties: false
    properties:
      defaults: {$ref: "#/$defs/world_settings", default: {}}
      per_category:
        type: object
        propertyNames:
          $ref: "#/$defs/category"
        additionalProperties: {$ref: "#/$defs/world_settings"}
        default: {}
    default: {}
  clicks:
    type: object
    description: "what the object annotator clicks (hoi.objpose.protocol): read by the world's simulated annotator, the loop's proposals and the click solver"
    additionalProperties: false
    default: {}
    properties:
      protocol: {enum: [keypoints, outline], default: keypoints, description: "keypoints: the paper's predefined keypoints of each part, where visible, labelled by part; outline: points on each visible part's outline"}
      per_part: {type: integer, minimum: 1, default: 6, description: "keypoints a part (keypoints) or clicks a visible part (outline)"}
  annotate:
    type: object
    additionalProperties: false
    properties:
      defaults: {$ref: "#/$defs/annotate_settings", default: {}}
      per_category:
        type: object
        propertyNames:
          $ref: "#/$defs/category"
        additionalProperties: {$ref: "#/$defs/annotate_settings"}
        default: {}
    default: {}
  knn:
    type: object
    additionalProperties: false
    properties:
      defaults: {$ref: "#/$defs/knn_settings", default: {}}
      per_category:
        type: object
        propertyNames:
          $ref: "#/$defs/category"
        additionalProperties: {$ref: "#/$defs/knn_settings"}
        default: {}
    default: {}
  flow:
    type: object
    additionalProperties: false
    properties:
      defaults: {$ref: "#/$defs/flow_settings", default: {}}
      encoder_weights: {type: ["string", "null"], default: null, description: "a torchvision ResNet state dict file: the pretrained start of a ResNet image encoder (flow settings encoder); an input of the flow jobs"}
      per_category:
        type: object
        propertyNames:
          $ref: "#/$defs/category"
        additionalProperties: {$ref: "#/$defs/flow_settings"}
        default: {}
      variants:
        description: "flow/{variant}/{category}.pt: overrides of the flow settings on top of defaults and per_category"
        type: object
        propertyNames:
          pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
          not: {enum: [default, gt, barbell, baseball_bat, basketball, bicycle, cello, skateboard, tennis_racket, violin]}
        additionalProperties: {$ref: "#/$defs/flow_settings"}
        default: {}
    default: {}
  fit:
    type: object
    additionalProperties: false
    properties:
      defaults: {$ref: "#/$defs/fit_settings", default: {}}
      per_category:
        type: object
        propertyNames:
          $ref: "#/$defs/category"
        additionalProperties: {$ref: "#/$defs/fit_settings"}
        default: {}
      methods:
        type: object
        propertyNames: {pattern: "^[A-Za-z0-9_\\-]+$"}
        additionalProperties: {$ref: "#/$defs/fit_settings"}
        default: {}
      run:
        type: array
        items: {type: string}
        uniqueItems: true
        default: [isolation, phosa, ours]
      validation:
        description: "the methods the validation_fits target fits on the default flow's held-out train videos"
        type: array
        items: {type: string}
        uniqueItems: true
        default: [isolation, contact, prior, ours, phosa]
      tuning:
        description: "one tuning budget per method (target tuning, docs/evidence.md): each grid's settings fitted on
          the held-out train videos, the lowest mean over categories chosen for the method's test fits"
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: false, description: "tuned methods fit the test frames with their choice (tuning/{method}.json)"}
          grids:
            description: "per method of fit.methods, its settings in order (every method the same number: one budget)"
            type: object
            propertyNames: {pattern: "^[A-Za-z0-9_\\-]+$"}
            additionalProperties: {type: array, minItems: 1, items: {$ref: "#/$defs/tuning_setting"}}
            default: {}
        default: {}
      ablations:
        type: object
        additionalProperties: {type: array, items: {type: string}, uniqueItems: true}
        default: {}
    default: {}
  data_scale:
    type: object
    additionalProperties: false
    description: "the ablation_data_scale target: the prior learned from N train videos of a few categories"
    properties:
      categories:
        type: array
        items: {$ref: "#/$defs/category"}
        uniqueItems: true
        default: [bicycle, cello, skateboard]
      train_videos: {type: array, items: {type: integer, minimum: 3}, uniqueItems: true, minItems: 1, default: [8, 16, 32, 64]}
      methods: {type: array, items: {type: string}, uniqueItems: true, minItems: 1, default: [ours, prior]}
    default: {}
  loop:
    type: object
    additionalProperties: false
    description: "the human-in-the-loop object annotation (target loop): a few frames clicked, a pose model, review"
    properties:
      annotator: {enum: [simulated, labelstudio], default: simulated, description: "who answers a round: the
        simulated person of the synthetic world, or a person in Label Studio (the DAG stops at each round's tasks)"}
      seed_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.05, description: "round 0 clicks this share of the train frames, drawn at random"}
      review_share: {type: number, minimum: 0, maximum: 1, default: 0.1, description: "each round reviews up to this share of the train frames, least confident first"}
      max_rounds: {type: integer, minimum: 1, maximum: 20, default: 4}
      stop_flagged_share: {type: number, minimum: 0, maximum: 1, default: 0.1, description: "stop after a round whose reviewed frames were flagged wrong less often"}
      train_on_accepted: {type: boolean, default: false, description: "train each round's pose model on the poses reviewers accepted too, not only on the clicked frames (the paper retrains on every verified annotation)"}
      test_maps: {enum: [model, labelled], default: model, description: "model: the test frames' maps are the model's; labelled: rendered from each test frame's pose solved from clicks on it (the paper's protocol, a reference rung)"}
      exports: {type: ["string", "null"], default: null, description: "with annotator labelstudio: the folder holding each round's JSON export, {category}/r{round}.json"}
      reviewer:
        type: object
        additionalProperties: false
        description: "the simulated reviewer (synthetic world): what a person sees in the overlay"
        properties:
          rotation_deg: {type: number, exclusiveMinimum: 0, default: 15.0}
          outline_px: {type: number, exclusiveMinimum: 0, default: 8.0}
          lapse_rate: {type: number, minimum: 0, maximum: 1, default: 0.1, description: "share of wrong frames the reviewer passes as correct"}
        default: {}
      solver:
        type: object
        additionalProperties: false
        properties:
          iters: {type: integer, minimum: 1, default: 100}
          n_restarts: {type: integer, minimum: 0, default: 3}
          min_clicks: {type: integer, minimum: 3, default: 4}
        default: {}
      train:
        type: object
        additionalProperties: false
        properties:
          crop_size: {type: integer, minimum: 16, default: 64}
          width: {type: integer, minimum: 4, default: 16}
          steps: {type: integer, minimum: 0, default: 2400, description: "the pose model's training steps a round; 2400 against 1200 on the larger loop world: click share 28.9 -> 27.0% (skateboard), 25.8 -> 22.5% (cello), accepted frames over 20 deg / 10 px 40 -> 33%, 27 -> 18% (docs/measurements.md)"}
          batch: {type: integer, minimum: 1, default: 16}
          lr: {type: number, exclusiveMinimum: 0, default: 0.001}
        default: {}
      predict:
        type: object
        additionalProperties: false
        properties:
          ransac_px: {type: number, exclusiveMinimum: 0, default: 3.0}
          min_points: {type: integer, minimum: 6, default: 12}
        default: {}
    default: {}
  human_eval:
    type: object
    additionalProperties: false
    description: "the paper's human evaluation (target human_eval, docs/human_eval.md): blind pairwise votes between two
      methods' reconstructions of the test frames, as Label Studio tasks, and their tally"
    properties:
      enabled: {type: boolean, default: false, description: "metrics/summary.md includes the tally (metrics/human_eval.md)"}
      methods: {type: array, items: {type: string}, minItems: 2, maxItems: 2, uniqueItems: true, default: [ours, phosa], description: "method A and method B, names of fit.methods"}
      categories: {type: array, items: {$ref: "#/$defs/category"}, uniqueItems: true, default: [], description: "the categories evaluated; [] = every category of the run"}
      seed: {type: ["integer", "null"], minimum: 0, default: null, description: "draws each frame's left/right order, the images' and tasks' names, max_frames and the bootstrap; null = the run's seed"}
      max_frames: {type: ["integer", "null"], minimum: 1, default: null, description: "per category: null = every test frame both methods fitted; N = N of them, drawn at random"}
      overlap: {type: integer, minimum: 1, maximum: 50, default: 3, description: "voters per task, one Label Studio user each"}
      views: {type: array, items: {enum: [right, left, back, top]}, minItems: 2, uniqueItems: true, default: [right, top], description: "the viewpoints beside the frame overlay (hoi.viz.views)"}
      size: {type: integer, minimum: 64, maximum: 1024, default: 256, description: "px of each view"}
      voter: {enum: [simulated, labelstudio], default: simulated, description: "who votes: the synthetic world's simulated voter (not people), or people in Label Studio (the tally waits for each category's export)"}
      draw_margin_cm: {type: number, minimum: 0, default: 5.0, description: "the simulated voter calls a draw when the two object translation errors are within this"}
      exports: {type: ["string", "null"], default: null, description: "with voter labelstudio: the folder of each category's JSON export, {category}.json"}
    default: {}
  metrics:
    type: object
    additionalProperties: false
    properties:
      n_samples: {type: integer, minimum: 100, default: 10000}
      prior_diagnosis:
        type: object
        additionalProperties: false
        description: "the direct measures of the ablation_prior_diagnosis target (synthetic world)"
        properties:
          offsets_cm: {type: array, items: {type: number}, minItems: 3, maxItems: 3, default: [-50, 50, 10], description: "low, high, step along the test camera's ray"}
          camera_steps: {type: integer, minimum: 0, default: 30, description: "Adam steps on the virtual cameras at each offset (the optimised landscape)"}
          lr: {type: number, exclusiveMinimum: 0, default: 0.02}
          fits: {type: array, minItems: 1, uniqueItems: true, items: {enum: [prior, ours]}, default: [prior, ours], description: "the methods the reference rungs fit with each reference density, each at its own fit.methods settings (prior: no contact)"}
        default: {}
    default: {}
  frames:
    type: object
    additionalProperties: false
    properties:
      sample_fps: {type: number, exclusiveMinimum: 0, default: 3}
      jpeg_quality: {type: integer, minimum: 10, maximum: 100, default: 90}
    default: {}
  tracking:
    type: object
    additionalProperties: false
    properties:
      uri: {type: ["string", "null"], default: null}
      experiment: {type: string, default: hoi}
    default: {}
