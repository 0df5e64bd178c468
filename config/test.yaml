# Tiny smoke test of the whole workflow (about 1-2 minutes on 2 cores), used by
# tests/test_workflow_e2e.py:  snakemake --configfile config/test.yaml --cores 2
# Merged over config/config.yaml. The coarse mesh (20 ms) and short horizon (touchdown - 0.12 s
# to touchdown + 0.06 s) make the solves cheap; they converge (OP_ref in about 230 IPOPT
# iterations), but the numbers are not a study's: this config tests the workflow, not the landing.
ocp:
  mesh_step: 0.02
  mesh_fine_step: null
  reference_before_touchdown: 0.12
  reference_after_touchdown: 0.06
  homotopy_steps: 1
  # OP_per(eps) from the warm start gives up after 300 iterations (the tiny study's landings that
  # fail take 450-560 to be declared infeasible; its converged landing needs under 200): CI time
  ipopt_warm: {max_iter: 300}
  # one impact-refinement level (10 ms on the window around each landing's IGC): exercises the
  # refined store, the numerical error bars and their shard invariance at little cost
  # (the mesh-error envelopes that settle landings early were measured for the default mesh's
  # levels, not this one: off; tests/test_envelope.py tests them)
  refinement: {enabled: true, fine_steps: [0.01], envelope: {enabled: false}}
  # OP_per(0) from two starts instead of the default five: exercises the choice of the lowest J2
  # (tests/test_reference_warm.py tests it on the default starts) at a second's cost per run
  base_starts: [{mu_init: 0.01}]

study:
  n: 3
  shard_size: 2
  audit: {fraction: 0.0, min_landings: 0}  # off: the audit is tested in tests/test_ocp_audit.py
  # off: with it on, the low_threshold variant below would certify (and merge) base's solves for
  # its own threshold, and the tests that doctor base's landings.h5 rely on both variants sharing
  # it. Certification is tested in tests/test_certify.py (run_certify, store, summary),
  # tests/test_ocp_audit.py (a real one) and tests/test_workflow_e2e.py (the certify rule over
  # this study's shards)
  certify: {enabled: false}

# Short, small animations (12 frames): the tests count frames, they do not watch them.
figures:
  animation: {fps: 6, duration_s: 2.0, dpi: 50}

resources:
  reference: {mem_mb: 2000, runtime: 10}
  shard: {mem_mb: 2000, runtime: 5, runtime_per_landing: 1}

# One sensitivity variant that re-solves nothing (only the threshold differs, so it reuses the
# base study's landings): exercises the sweep rule, its table and its figure.
sweep:
  low_threshold:
    description: injury threshold 1000 N instead of 2000 N
    study: {threshold: 1000.0}
