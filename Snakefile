# skiacl: Monte Carlo optimal control of ski jump landings and ACL forces
# (reproduction of Heinrich et al. 2019, CMBBE 22(1):3-10).
#
# This file only sets the config, validates it (in common.smk), includes the rule modules and
# defines the default target. Rule modules live in workflow/rules/, thin scripts in
# workflow/scripts/, the rule bodies in src/skiacl/jobs/ (one module per rule module).
#
# DAG per study variant v (results/<v>/): recording -> reference -> perturbations -> shard (x K)
# -> merge -> classify -> statistics, fig_*, medoids -> animate_*; with a non-empty sweep also
# results/sweep/.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/reference.smk"
include: "workflow/rules/montecarlo.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/coherence.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/animation.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/risk.smk"
include: "workflow/rules/export.smk"


rule all:
    default_target: True
    input:
        all_targets(),
        expand("results/{variant}/export/medoids", variant=VARIANTS),
