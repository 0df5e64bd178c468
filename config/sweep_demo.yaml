# The demonstration of the paired comparisons (issue 21): the default study with n = 200 and three
# sweep variants, each solved on the same 200 perturbations (the seed is shared, so the
# comparisons with base are paired landing by landing; rule compare_variants, results/sweep/paired.json).
# Use:  snakemake --cores 2 --configfile config/sweep_demo.yaml
# Cost: four 200-landing studies (base and three variants; the variants reuse base's OP_ref), about
# 4 x 200 landings x 1.5-2 min of CPU plus certification (README "Running the study"): about
# 12-14 h on 2 cores; on a cluster (profiles/slurm) the shards of all four run at once.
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
      base with another fill-reducing ordering in MUMPS (mumps_pivot_order 0, AMD, instead of 2,
      AMF): the same problem, the same answer up to rounding; its changes against base are the
      numerical noise of a paired comparison
    ocp: {ipopt_per: {mumps_pivot_order: 0}}
    noise_floor: true
