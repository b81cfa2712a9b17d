# The embedded default: a synthetic WildHOI-like world that the pipeline renders itself (no downloads).
# Every value is checked against workflow/schemas/config.schema.yaml before any job runs.
results: results            # results root; every output lives under it
seed: 0                     # one seed; each job derives its own stream from (seed, stage, category, video)

categories: [barbell, baseball_bat, basketball, bicycle, cello, skateboard, tennis_racket, violin]

body:
  kind: anny                # anny (embedded, Apache-2.0) | smpl | smplx (licensed: set model_path)
  model_path: null
  cache_dir: null           # Anny's asset cache; null = $ANNY_CACHE_DIR or ~/.cache/hoi/anny

data:
  source: synthetic         # synthetic (render the world) | manifest (your own videos) | wildhoi (the release)
  manifest: null            # CSV with columns category,video,path,split when source = manifest
  wildhoi_root: null        # the WildHOI release directory when source = wildhoi
  object_annotation: clicks # clicks (the producer's clicks on every frame) | loop (the human-in-the-loop annotation, target loop; docs/loop.md)

world:                      # the synthetic world; per_category entries override these defaults
  # A world with the properties of videos in the wild. Each value says where it comes from: a published figure, or
  # "estimate" where no measurement is known to us (then the reason). config/world_static.yaml keeps the previous
  # world (one static camera per video, continuous 4-s clips, exact grips, sizes 1 +- 15%) for comparison.
  defaults:
    # Many videos, few frames each. Source: WildHOI has 84-372 train and 22-84 test videos per category (the paper's
    # dataset table), against a handful of interaction types: each pose is seen by other people, sizes and grips.
    # 32 + 8 (the paper's 4:1 split by video) keeps the DAG in minutes; config/world_few_videos.yaml is the previous
    # world of 8 + 2 videos of 12 frames each (the same number of frames).
    videos: {train: 32, test: 8}
    # A video's 3 frames are samples of one minute of it, 20 s apart. Source: WildHOI's train videos hold 112-499
    # frames each at the authors' 3 fps, i.e. 37-166 s (e.g. barbell 37,869 frames / 204 videos); how many of a
    # video's frames a run uses is its budget, not a property of the video.
    fps: 0.05
    duration_s: 60.0
    # Frames 5 s apart show unrelated phases of a 2-3 s swing, dribble or bow stroke (the archetypes' periods).
    action_phase: sampled
    # Every test archetype has train videos. Source: WildHOI has 84-372 train videos per category (the paper's
    # table) against a handful of interaction types each; with 8 train videos, drawn archetypes leave some out.
    archetypes: balanced
    # The unseen-interaction probe (make probe, config/probe_unseen.yaml; docs/evidence.md): videos N > 0 holds one
    # archetype of each category that has at least 3 (drawn per category from its own seeded stream) out of every
    # train video, and adds N test videos that all show it, ids after the ordinary ones (the ordinary split is
    # unchanged). Their frames are scored apart from the headline (metrics' unseen_interaction). Source: test
    # videos in the wild include interactions no train video shows. 0: off, the world as without it.
    unseen_archetype: {videos: 0}
    # Each video's object has its own part colours (one skateboard's deck is red, another's black; cellos run
    # from blond to dark brown). Source: any shop's catalogue of a category; a palette fixed per category would
    # let a pose model find the parts by colour. per_category keeps the earlier world's palette.
    object_colours: per_video
    away_fraction: 0.25     # share of videos whose first frames show the object put aside (estimate: the paper discards such frames by box IoU but does not give their rate)
    actor: {beta_std: 0.8}
    # scale is unused when object_size is set (per_category below)
    archetype_jitter: {pose_rad: 0.08, object_rot_rad: 0.08, object_transl_m: 0.03, scale: 0.15}
    # Where the palm closes on a handle: about a hand's breadth either way. Source: ANSUR II (Gordon et al. 2014),
    # hand breadth 8.9 cm (men) and 7.9 cm (women) on average; a 3 cm std per axis, per video and limb.
    grip_offset_m: 0.03
    camera:
      azimuth_deg: [0, 360]
      elevation_deg: [-5, 35]
      distance_scale: [1.0, 1.6]   # times the distance that frames person and object
      fov_deg: [35, 65]
      # Over a minute of video the person turns and the camera moves. Estimates (no published statistic known to
      # us): up to a quarter turn either way (a player shown from the front and the side; a performer filmed
      # from several seats), 10 deg of elevation, a zoom over half the framing margin, and 0.5 deg of handheld
      # shake per frame.
      path: {turn_deg: 90, elevation_deg: 10, zoom: 0.5, shake_deg: 0.5}
    detector:
      box_jitter: 0.03              # fraction of box size
      mask_boundary_px: 2
      keypoint_px: 2.5
      keypoint_occluded_px: 8.0
      keypoint_dropout: 0.05
      # Left/right confusions of a pose detector. Source: Ronchi and Perona, "Benchmarking and error diagnosis
      # in multi-instance pose estimation" (ICCV 2017): inversions are a few per cent of COCO keypoints for the
      # top methods; 3% per left/right pair and frame.
      keypoint_inversion: 0.03
      body_pose_rad: 0.12
      body_beta: 0.3
      body_rot_deg: 3.0
      body_depth_log_std: 0.15      # monocular depth error (wrong focal length) of the body estimate
      body_focal_px: 5000.0         # the focal length the body estimator assumes
      object_rot_deg: 12.0
      object_depth_log_std: 0.35    # the object estimate's large depth error
      object_pixel_px: 4.0
      click_px: 1.5                 # noise of the annotator's part-labelled clicks on the object
  # The object's size among the category's products, relative to the template (the typical adult size, where the
  # fit's scale starts: s = 1). Sizes from the standards and size charts named; the weights (how often each size
  # is filmed) are estimates: the adult size the most common, no published share known to us.
  per_category:
    barbell:        # IWF Technical and Competition Rules: men's bar 2.20 m (the template), women's 2.01 m; training bars 1.5-1.8 m
      object_size: {relative: [1.0, 0.914, 0.80, 0.68], weights: [4, 2, 1, 1]}
    baseball_bat:   # template 33 in; youth bats 26-31 in, adult 32-34 in (bat makers' size charts; MLB rule 3.03: at most 42 in)
      object_size: {relative: [0.79, 0.85, 0.91, 0.97, 1.0, 1.03], weights: [1, 1, 1, 2, 3, 2]}
    basketball:     # FIBA equipment rules: size 7 749-780 mm circumference, size 6 724-737 mm; size 5 about 700 mm (template 754 mm)
      object_size: {relative: [1.01, 0.97, 0.93], weights: [4, 2, 1]}
    bicycle:        # ISO 5775 wheel sizes relative to 700C (the template's): 26 in 0.93, 24 in 0.86, 20 in (BMX) 0.72
      object_size: {relative: [1.0, 0.93, 0.86, 0.72], weights: [4, 3, 1, 1]}
    cello:          # body length by size (string makers' charts): 4/4 75.5 cm (the template), 3/4 69, 1/2 65, 1/4 60
      object_size: {relative: [1.0, 0.914, 0.861, 0.795], weights: [4, 2, 1, 1]}
    skateboard:     # deck lengths: standard 31-33 in (template 31.5), cruiser 27-29, 22 in "penny", longboard 38-42
      object_size: {relative: [1.0, 1.05, 0.89, 0.70, 1.21, 1.33], weights: [4, 2, 2, 1, 1, 1]}
    tennis_racket:  # ITF Rules of Tennis, appendix II: at most 29 in; adult 27 in (the template), junior 19-26 in
      object_size: {relative: [0.70, 0.78, 0.85, 0.93, 0.96, 1.0, 1.02], weights: [1, 1, 1, 1, 1, 6, 1]}
    violin:         # body length by size: 4/4 356 mm (the template), 3/4 335, 1/2 310, 1/4 280, 1/8 255
      object_size: {relative: [1.0, 0.941, 0.871, 0.787, 0.716], weights: [5, 2, 1, 1, 1]}

frames:
  sample_fps: 3             # the paper's authors train on 3 fps
  jpeg_quality: 90

tracking:
  uri: null                 # null = $MLFLOW_TRACKING_URI or sqlite:///<results>/mlflow.db
  experiment: hoi

# What the object annotator clicks, read by whoever clicks (a person in Label Studio, the world's simulated annotator,
# the loop's pose model proposing clicks) and by the click solver (hoi.objpose.protocol; docs/loop.md).
clicks:
  # keypoints: the paper's protocol (supplementary "Object Keypoint Set"): each visible one of a few predefined
  # keypoints of each part, at its image position, labelled with its part only. outline: points anywhere on each
  # visible part's outline (what hoi clicked before: on the larger loop world, solved from no start, it left the
  # poses a median 35.3 deg off on skateboard, against 8.3 deg with keypoints; docs/measurements.md).
  protocol: keypoints
  per_part: 6               # keypoints a part (the paper picks them by hand and does not publish them; hoi takes the part's extremes)

annotate:                   # per-video annotation (paper: "Dataset"); per_category entries override
  defaults:
    iou_threshold: 0.0      # keep frames whose person and object boxes overlap (IoU > threshold)
    fov_deg: 55.0           # the annotation camera's assumed horizontal field of view
    body: {steps: 80, lr: 0.03, sigma_px: 30.0, pose_prior: 2.0, shape_prior: 0.5, smooth: 5.0}
    object: {iters: 100, smooth_weight: 1.0, min_clicks: 4, n_restarts: 3}   # n_restarts: rotations tried around the init
  per_category: {}

loop:                       # the human-in-the-loop object annotation (target loop; docs/loop.md)
  annotator: simulated      # simulated (the synthetic world's simulated person) | labelstudio (a person; set exports)
  exports: null             # with labelstudio: the folder of each round's JSON export, {category}/r{N}.json
  seed_fraction: 0.05       # round 0 clicks this share of the train frames, at random ("a few random frames", the paper)
  review_share: 0.1         # each round reviews up to this share of the train frames, least confident first
  max_rounds: 4
  stop_flagged_share: 0.1   # stop after a round whose reviewed frames were flagged less often
  # true: each round's model also trains on the poses reviewers accepted (the paper retrains on every verified
  # annotation). Measured worse on the larger loop world (accepted frames over 20 deg / 10 px: skateboard 40 -> 43%,
  # cello 27 -> 41%; docs/measurements.md): an accepted pose is up to the reviewer's 15 deg off, and lapses pass worse.
  train_on_accepted: false
  test_maps: model          # model (the test frames' maps are the model's) | labelled (rendered from clicked poses: the paper's test protocol, a reference rung)
  reviewer: {rotation_deg: 15.0, outline_px: 8.0, lapse_rate: 0.1}   # the simulated reviewer (estimate: what a person sees in an overlay; no published rate)

human_eval:                 # the paper's human evaluation (target human_eval; docs/human_eval.md): blind pairwise votes on the test frames
  enabled: false            # true: metrics/summary.md (and so the default target) includes the tally
  methods: [ours, phosa]    # method A and method B (fit.methods names)
  categories: []            # [] = every category of the run
  seed: null                # the left/right order, the images' names, max_frames and the bootstrap; null = the run's seed
  max_frames: null          # per category: null = every frame both methods fitted, N = N of them drawn at random
  overlap: 3                # voters per task (one Label Studio user each); estimate: the paper does not say how many
  views: [right, top]       # viewpoints beside the frame overlay: right, left, back (turns about the fitted bodies' up axis from the image camera), top
  size: 256                 # px of each view; the overlay is as wide as the views together
  voter: simulated          # simulated (the synthetic world's simulated voter, not people) | labelstudio (people; set exports)
  draw_margin_cm: 5.0       # the simulated voter's draw: translation errors within this (estimate: a shift a person hardly sees in a 256-px view of a 2-m scene, ~6 px)
  exports: null             # with labelstudio: the folder of each category's JSON export, {category}.json

knn:                        # top-k grouping of train frames by ray distance (paper supplementary, Algorithm 1)
  defaults:
    k: 16                   # the paper's k on in-the-wild data (8 on BEHAVE)
    mode: paper             # paper (cluster score + viewpoint diversity) | plain | gt (true archetype, synthetic only)
    n_iters: 30
    delta: 0.001            # stop when the update rate falls below this
    similarity_threshold: 0.2    # reject near-duplicate views: mean |unit points| difference < s (the authors' rule and value, ~29 deg)
    alpha: 0.5              # score = alpha d(p,q) + (1-alpha) mean_i d(q,i), as the authors' code
    max_distance: 0.15      # metres; farther neighbours are dropped
    flip: true              # horizontally flipped copies of every frame
    permutations: true      # symmetric keypoint relabellings (barbell ends, skateboard nose/tail)
    shrink_k: true          # a category with too few frames uses k = N - 1 (with a warning)
  per_category: {}

flow:                       # the conditional normalizing flow per category (paper: depth 8, width 512, 30 epochs)
  defaults:
    supervision: 2d-knn     # 2d-knn: neighbours from the KNN stage (the paper) | 2d-gt: knn/gt table | 3d: true 3D, virtual views
    condition: image        # image (a small CNN on the person-object crop) | keypoints | none | archetype (oracle)
    annotations: annotated  # annotated (the annotation stage) | oracle (the frames' true 2.5D items; synthetic only)
    coupling: affine        # affine (the paper) | additive (the authors' code)
    depth: 4                # the authors' code: 4 steps (the paper says 8)
    width: 256              # the authors: 512 x 256; on held-out train videos 256 x 128 at lr 5e-4 did as well at a third of the cost (docs/measurements.md)
    image_size: 32          # crop side; a small CNN (cnn_width, cond_dim) with feature dropout: the crops are few
    encoder: cnn            # cnn (the small CNN) | resnet18 | resnet34 | resnet50 (torchvision's layout; the authors: ResNet-50 at 256 px, a GPU budget)
    cnn_width: 8
    cond_dim: 128
    cond_dropout: 0.3
    batch_size: 16          # anchors per step, each with up to neighbours_per_anchor neighbours
    neighbours_per_anchor: 8
    epochs: 150             # trained to the end, as the authors (a fixed 30 epochs): 750-1500 steps here
    max_steps: 1500         # a cap on the steps, whichever comes first
    lr: 0.0005              # the authors' 1e-4 needs 3x the steps for the same held-out NLL
    weight_decay: 0.01      # AdamW
    noise: 0.04             # input noise on the 2.5D items (rays ~2 deg): the main regulariser on this small data
    val_noise: 0.001        # validation items' noise, fixed so runs with other training noise compare
    validation_videos: 4    # whole train videos held out (seeded): the validation curve and the validation fits use them, never a test video (an eighth of the 32: 12 frames)
    # No early stopping and the last weights, as the authors: on the held-out train videos' fits the flows trained
    # to the end beat those stopped at their best validation NLL (patience 12, best weights kept) in 7 of 8
    # categories for both prior only and ours (docs/measurements.md, "The flow as a density"). patience: N and select_best: true
    # bring the NLL-based selection back.
    patience: null
    select_best: false
    log_every: 25
    checkpoint_every: 100
    virtual_views: 16       # 3d supervision: virtual views per anchor
  encoder_weights: null     # a torchvision ResNet state dict (e.g. ImageNet weights you have): a ResNet encoder's start
  per_category: {}
  variants:                 # flow/{variant}/{category}.pt: these overrides on top of defaults (+ per_category)
    additive: {coupling: additive}
    sup-2d-gt: {supervision: 2d-gt}
    sup-3d: {supervision: 3d}
    # the prior diagnosis: the same flow without its image condition, conditioned on the true archetype (an
    # oracle of recognition), trained on the true 2.5D items of the same frames (an oracle of annotation), and
    # both oracles with 3D supervision (the best flow this many train videos can give)
    cond-none: {condition: none}
    cond-archetype: {condition: archetype}
    oracle-annotations: {annotations: oracle}
    sup-3d-archetype: {supervision: 3d, condition: archetype}
    # the prior's resolution: a quarter of the training input noise on the rays (0.01, about 0.6 deg)
    noise-001: {noise: 0.01}
    sup-3d-noise-001: {supervision: 3d, noise: 0.01}

fit:                        # post-optimisation of the test frames (paper: "Human-Object Reconstruction with 2D Prior")
  defaults:                 # the paper's WildHOI weights (lambda_J 0.01, lambda_coor 0.1, lambda_contact 1), but lambda_prior and m
    steps_object: 100       # phase 1: object pose and scale against its correspondence map
    steps_relative: 160     # phase 2: object and virtual cameras with the prior / contact, body fixed (authors' phase 0)
    steps_all: 40           # phase 3: everything (authors' phase 1; their 4000 + 1000 steps, scaled to a CPU budget)
    lr: 0.02
    lambda_j: 0.01          # px^2, confidence-weighted body joints
    lambda_coor: 0.1        # px^2, correspondence map, worst 2% trimmed, min over symmetric twins
    lambda_norm: 1.0        # pose/shape towards the estimate (pose_weight, shape_weight)
    lambda_scale: 0.1       # (s - 1)^2 on the object's relative scale (the authors' obj_scale weight)
    # nats per dimension, mean over the virtual cameras. The paper's WildHOI value is 0.1 (its BEHAVE value 1). Chosen
    # per method on held-out train videos (validation_fits, docs/measurements.md "The flow as a density"): 1.0 for ours (19.01 cm
    # against 20.65 at 0.1, better in 7 of 8 categories); prior only keeps 0.1 (no other value won 6 of 8).
    lambda_prior: 1.0
    prior_reduction: per_dim   # per_dim: -log p / D as the authors' code | full: -log p as the paper's equation
    lambda_contact: 1.0     # metres: (1/|C_h|) sum_i min_j a_i b_j d_ij + the same from the object (paper, authors' code)
    contact_form: paper     # paper | normalised (weights outside the min, weight-normalised)
    pose_weight: 0.05
    shape_weight: 0.05
    virtual_cameras: 16     # m: the authors' code (the paper says 8); measured on held-out train videos (docs/measurements.md)
    camera_lr_scale: 1.0    # the virtual cameras' lr relative to lr: they may travel as far in our 200 steps as the authors' do in 5000 at 1e-3
    body_global: free       # phase 3 optimises the body's global pose too; the authors keep it fixed (fixed), worse on held-out train videos (docs/measurements.md)
    eta: 0.05               # contact threshold on c_i * mean_i (the authors' code)
    max_contact_candidates: 256   # per side and frame, the largest weights (CPU budget; the authors use all)
    max_correspondences: 300   # correspondence pixels used per frame
  per_category: {}
  methods:                  # one code path; each method overrides the defaults (flow: a flow variant's name)
    isolation: {lambda_prior: 0.0, lambda_contact: 0.0}
    contact: {lambda_prior: 0.0}
    prior: {lambda_contact: 0.0, lambda_prior: 0.1}
    ours: {}
    # PHOSA's coarse / fine interaction and ordinal depth terms at the weights of the authors' PHOSA baseline
    # (optimize_with_phosa.py: inter 1, inter_part 1, depth 0.01); part pairs: src/hoi/fit/phosa_parts.yaml
    phosa: {interaction: phosa, lambda_prior: 0.0, lambda_contact: 0.0, lambda_coarse: 1.0, lambda_fine: 1.0,
            lambda_depth: 0.01}
    ours_m1: {virtual_cameras: 1}
    ours_m4: {virtual_cameras: 4}
    ours_m8: {virtual_cameras: 8}
    ours_m32: {virtual_cameras: 32}
    ours_sup_3d: {flow: sup-3d}
    ours_sup_2d_gt: {flow: sup-2d-gt}
    ours_cond_none: {flow: cond-none}
    ours_cond_archetype: {flow: cond-archetype}
    ours_oracle_annotations: {flow: oracle-annotations}
    ours_sup_3d_archetype: {flow: sup-3d-archetype}
    ours_noise_001: {flow: noise-001}
    ours_sup_3d_noise_001: {flow: sup-3d-noise-001}
    ours_prior_div10: {lambda_prior: 0.1}
    ours_prior_x10: {lambda_prior: 10.0}
    oracle_layout: {interaction: oracle, lambda_prior: 0.0, lambda_contact: 0.0, lambda_layout: 100.0}
    # the body's global pose kept at the estimate in phase 3 (body_global: fixed), as the authors' code does
    isolation_global_fixed: {lambda_prior: 0.0, lambda_contact: 0.0, body_global: fixed}
    contact_global_fixed: {lambda_prior: 0.0, body_global: fixed}
    prior_global_fixed: {lambda_contact: 0.0, lambda_prior: 0.1, body_global: fixed}
    ours_global_fixed: {body_global: fixed}
    phosa_global_fixed: {interaction: phosa, lambda_prior: 0.0, lambda_contact: 0.0, lambda_coarse: 1.0, lambda_fine: 1.0,
                         lambda_depth: 0.01, body_global: fixed}
  run: [isolation, phosa, ours]   # what the default target fits and evaluates (the main table)
  # snakemake --cores 2 validation_fits: these methods on the train videos the default flow held out
  # (metrics/validation_fits.md), where settings are chosen; no test video is read
  validation: [isolation, contact, prior, ours, phosa]
  # One tuning budget per method (snakemake --cores 2 tuning; docs/evidence.md): with enabled, each method below is
  # fitted on the held-out train videos once per setting (9 each), the lowest mean over categories is chosen
  # (ties: the lower index) and the method's test fits use it (tuning/<method>.json; the Tuning section of the
  # summary). Only the method's own interaction weights vary; the regularisation weights stay shared; isolation has
  # no weight of its own. Grids around the values above: ours 3 x 3 about its (1, 1) (lambda_prior 0.3-3 bracketed
  # its best on held-out videos, docs/measurements.md); prior only about its 0.1 (0.3 scored lower there); contact
  # only's lambda_contact, never searched, x0.1 to x10 of the paper's 1; PHOSA each of the authors' weights (coarse 1,
  # fine 1, depth 0.01) x0.3 and x3 alone, and all three together.
  tuning:
    enabled: false            # false: the configured weights (the default DAG); make seeds turns it on
    grids:
      ours: [{lambda_prior: 0.3, lambda_contact: 0.3}, {lambda_prior: 0.3, lambda_contact: 1.0},
             {lambda_prior: 0.3, lambda_contact: 3.0}, {lambda_prior: 1.0, lambda_contact: 0.3},
             {lambda_prior: 1.0, lambda_contact: 1.0}, {lambda_prior: 1.0, lambda_contact: 3.0},
             {lambda_prior: 3.0, lambda_contact: 0.3}, {lambda_prior: 3.0, lambda_contact: 1.0},
             {lambda_prior: 3.0, lambda_contact: 3.0}]
      prior: [{lambda_prior: 0.03}, {lambda_prior: 0.05}, {lambda_prior: 0.1}, {lambda_prior: 0.2}, {lambda_prior: 0.3},
              {lambda_prior: 0.5}, {lambda_prior: 1.0}, {lambda_prior: 2.0}, {lambda_prior: 3.0}]
      contact: [{lambda_contact: 0.1}, {lambda_contact: 0.2}, {lambda_contact: 0.3}, {lambda_contact: 0.5},
                {lambda_contact: 1.0}, {lambda_contact: 2.0}, {lambda_contact: 3.0}, {lambda_contact: 5.0},
                {lambda_contact: 10.0}]
      phosa: [{lambda_coarse: 1.0, lambda_fine: 1.0, lambda_depth: 0.01},     # the authors'
              {lambda_coarse: 0.3, lambda_fine: 1.0, lambda_depth: 0.01},
              {lambda_coarse: 3.0, lambda_fine: 1.0, lambda_depth: 0.01},
              {lambda_coarse: 1.0, lambda_fine: 0.3, lambda_depth: 0.01},
              {lambda_coarse: 1.0, lambda_fine: 3.0, lambda_depth: 0.01},
              {lambda_coarse: 1.0, lambda_fine: 1.0, lambda_depth: 0.003},
              {lambda_coarse: 1.0, lambda_fine: 1.0, lambda_depth: 0.03},
              {lambda_coarse: 0.3, lambda_fine: 0.3, lambda_depth: 0.003},
              {lambda_coarse: 3.0, lambda_fine: 3.0, lambda_depth: 0.03}]
  ablations:                # extra targets: snakemake --cores 2 ablation_<name> (adds these methods' fits)
    losses: [isolation, contact, prior, ours]
    virtual_cameras: [ours_m1, ours_m4, ours_m8, ours, ours_m32]
    supervision: [ours_sup_3d, ours_sup_2d_gt, ours]
    body_global: [isolation_global_fixed, contact_global_fixed, prior_global_fixed, ours_global_fixed, phosa_global_fixed]
    # where the prior's gain is lost (metrics/ablation_prior_diagnosis.md): the true layout as the target (the
    # upper bound), the oracle flows (true archetype, true items, 3D supervision), a sharper flow (a quarter of
    # the input noise), the image condition against none, the prior's weight, prior alone, isolation
    prior_diagnosis: [oracle_layout, ours_sup_3d_archetype, ours_sup_3d, ours_sup_3d_noise_001, ours_cond_archetype,
                      ours_oracle_annotations, ours, ours_noise_001, ours_cond_none, ours_prior_div10, ours_prior_x10,
                      prior, contact, isolation]

metrics:
  n_samples: 10000          # surface samples per mesh for the chamfer distances (the paper's 10,000)
  # the landscape along the test ray; the methods the reference rungs fit with each reference density
  prior_diagnosis: {offsets_cm: [-50, 50, 10], camera_steps: 30, lr: 0.02, fits: [prior, ours]}
