# The paper's study (Heinrich et al. 2019): n = 1000 perturbed landings, SDs of Barone et al.
# 1999, threshold 2000 N. Use with
#   snakemake --configfile config/paper.yaml --cores N   (or a cluster profile)
# Merged over config/config.yaml. At about 15 min per OP_per solve (the paper's figure) this was
# ~250 CPU hours; here a median 56 s and a 90th percentile 97 s of CPU per solve, at most 324 s
# over 50 landings (bench/results/solve_paper.json, version 0.4.0; mean 67 s), ~19 CPU hours:
# 100 shards of 10 landings, one core each (the shard size changes no result).
# The paper's horizon and a finer mesh than the default study (the paper does not give its
# mesh). Measured on this machine (version 0.4.0): OP_ref 704 IPOPT iterations (99 s), OP_per(0)
# 83 s, peak memory of a solving process 235 MiB.
ocp:
  mesh_step: 0.01
  mesh_fine_step: null
  reference_before_touchdown: 0.15
  reference_after_touchdown: 0.4
  # the mesh-error envelopes (ocp.refinement.envelope) were measured on the default 20 ms mesh's
  # levels; on this mesh every landing is refined to the end until they are refit
  # (bench/refine_envelope.py on a study of this mesh)
  refinement: {envelope: {enabled: false}}

study:
  n: 1000
  seed: 20190101
  sd_deg: {trunk: 9.2, hip: 9.4, knee: 8.7, ankle: 5.2}
  shard_size: 10
  threshold: 2000.0
  confidence: 0.95
  allow_failed_reference: false

# runtimes about 4x the measured (see above; a landing's worst case is 195 s); memory kept
# generous because a Snakemake job adds its own interpreter to the solver's 231 MiB
resources:
  reference: {mem_mb: 3000, runtime: 20}
  shard: {mem_mb: 3000, runtime: 10, runtime_per_landing: 5}
