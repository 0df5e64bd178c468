# Issue 34's lever "branch from OP_ref's trajectory", measured: 0.12.0's default design (the base,
# ocp.warm_start_from: reference, certification from the kinematic and adaptive starts) against
# 0.11.0's (variant op_per_0_branch: the warm start from OP_per(0), certification from the
# reference and adaptive starts, since the kinematic start is then the branch) on the same 30
# landings, in one `snakemake --cores 2` run on one machine; both variants share the reference job.
# Landings 0-23 are the default study's (same seed, per-landing streams, shard size).
#
#   snakemake --cores 2 --configfile config/branch_design.yaml
#   python bench/study_cost.py --old results/op_per_0_branch --new results/base \
#       --old-label "0.11.0 design" --new-label "0.12.0 design" --out bench/results/study_cost_branch.json
study:
  n: 30
sweep:
  op_per_0_branch:
    description: 0.11.0's design, every landing warm-started from OP_per(0)
    ocp: {warm_start_from: op_per_0}
