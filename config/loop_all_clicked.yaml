# The reference for the loop on the larger world (config/loop.yaml): every train frame clicked and solved by the
# loop's own click solver from its coarse start (round 0 clicks them all), and every test frame's map rendered from
# its clicked pose (the paper's test protocol). Unlike data.object_annotation: clicks on the synthetic world, no
# frame's pose starts from the producer's object estimate (the truth plus noise) and no test map is the true render:
#   snakemake --cores 2 all ablation_losses --configfile config/loop.yaml config/loop_all_clicked.yaml
results: results-loop-all-clicked
data:
  object_annotation: loop
loop:
  seed_fraction: 1.0
  max_rounds: 1
  test_maps: labelled
