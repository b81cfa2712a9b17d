# The paper's BEHAVE experiment (Huo et al., ACM MM 2024, "Experiment on Indoor Dataset"), on top of
# config/config.yaml:
#   snakemake --cores 2 --configfile config/behave.yaml \
#     --config data='{source: behave, behave_root: /data/behave}' body='{kind: smplh, model_path: /models/SMPLH_MALE.pkl}'
# writes results-behave/metrics/behave.md. Each setting below cites where it comes from.
results: results-behave

# BEHAVE's 20 objects (the toolkit's data/const.py); templates come from the dataset's meshes
categories: [backpack, basketball, boxlarge, boxlong, boxmedium, boxsmall, boxtiny, chairblack, chairwood, keyboard,
             monitor, plasticcontainer, stool, suitcase, tablesmall, tablesquare, toolbox, trashbin, yogaball, yogamat]

body:
  kind: smplh               # BEHAVE's fits are SMPL+H (the toolkit's README); set model_path to your licensed file
  model_path: null

data:
  source: behave
  behave_root: null         # the folder with split.json, sequences/, calibs/, objects/

annotate:
  defaults:
    # the annotation camera's assumed horizontal field of view: the Azure Kinect colour camera of BEHAVE (2048 x
    # 1536 px, fx about 976 px in its calibration.json) sees about 93 degrees
    fov_deg: 90.0

knn:
  defaults:
    k: 8                    # paper: "The cluster size k is set to 8 in the top-k nearest neighbor grouping"

flow:
  defaults:
    # paper: "we use the 2D human-object keypoints rendered from the ground truth and the camera pose obtained from
    # the 3D annotations to train our normalizing flow" (the train videos' truth 2.5D items; no SMPL or object pose)
    annotations: oracle
    epochs: 30              # paper: "trained objectwisely for 30 epochs"
    lr: 0.0001              # paper: "with the learning rate set to 1e-4"

fit:
  defaults:
    lambda_j: 0.1           # paper: "lambda_J, lambda_coor, lambda_prior is set to 0.1, 0.1, 1 respectively"
    lambda_coor: 0.1
    lambda_prior: 1.0
    lambda_contact: 0.0     # paper: "We didn't use the contact loss L_contact ... on the BEHAVE dataset"
    virtual_cameras: 8      # paper: "The number of the virtual camera m is set to 8 by default"
  methods:
    # the paper's one BEHAVE weight for every rung (the default world sets prior only apart)
    prior: {lambda_prior: 1.0}
    prior_global_fixed: {lambda_prior: 1.0}
  run: [isolation, phosa, ours]
  ablations:
    # the rows of metrics/behave.md: no prior, PHOSA's interaction terms, ours with 2D KNN supervision, ours with 3D
    # supervision (the paper's supervision ablation)
    behave: [isolation, phosa, ours, ours_sup_3d]
