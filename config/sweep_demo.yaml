# The demonstration of the paired comparisons (issue 21): the default study with n = 200 and three
# sweep variants, each solved on the same 200 perturbations (the seed is shared, so the
# comparisons with base are paired landing by landing; rule compare_variants, results/sweep/paired.json).
# Use:  snakemake --cores 2 --configfile config/sweep_demo.yaml
# Cost (measured on this project's 2-core machine, 2026-12-18): the two references (base and
# stiff_boot) 15 min, then 45-107 min of 2 cores per 10 landings of all four variants (each
# solved, refined and, for 4-9 in 10, certified from the audit's starts; three blocks measured,
# the slowest with 8-9 in 10 certified and tests running beside it): about 15-36 h in all.
# On a cluster (profiles/slurm) the shards of all four run at once. `skiacl progress --config
# config/sweep_demo.yaml` shows the interim fractions and paired comparisons while it runs.
study:
  n: 200
  shard_size: 10

sweep:
  stiff_boot:
    description: rear boot 50 % stiffer (boot.stiffness_rearward 5000 -> 7500 N m/rad)
    model_overrides: {"boot.stiffness_rearward": 7500.0}
  small_perturbations:
    description: half the perturbation SDs (the skier perturbed less)
    study: {sd_deg: {trunk: 4.6, hip: 4.7, knee: 4.35, ankle: 2.6}}
  noise_floor:
    description: >-
      base with another fill-reducing ordering in MUMPS (mumps_pivot_order 0, AMD, instead of OP_per's
      5, METIS): the same problem, which should have the same answer; its changes against base (other
      rounding, and hence often another local optimum) are the numerical noise of a paired
      comparison
    ocp: {ipopt_per: {mumps_pivot_order: 0}}
    noise_floor: true
