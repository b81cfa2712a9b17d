# hoi: monocular human-object reconstruction with a 2D-learned prior (WildHOI, ACM MM 2024).
# Usage: snakemake --cores 2 [target]; targets are listed in the README.
from snakemake.utils import min_version

min_version("8.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/targets.smk"
include: "workflow/rules/world.smk"
include: "workflow/rules/behave.smk"
include: "workflow/rules/frames.smk"
include: "workflow/rules/loop.smk"
include: "workflow/rules/annotate.smk"
include: "workflow/rules/occlusion.smk"
include: "workflow/rules/knn.smk"
include: "workflow/rules/flow.smk"
include: "workflow/rules/fit.smk"
include: "workflow/rules/tuning.smk"
include: "workflow/rules/metrics.smk"
include: "workflow/rules/human_eval.smk"


rule all:
    default_target: True
    input:
        all_frames(),
        contact_sheets(),
        all_annotations(),
        all_occlusion(),
        all_knn(),
        all_flows(),
        all_metrics(),


rule category_target:
    input:
        category_outputs,
    output:
        touch(R("done/{category}.done")),
    log:
        R("logs/category_target/{category}.log"),
