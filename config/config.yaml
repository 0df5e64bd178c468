# skiacl study configuration: the default, a real but small study (n = 24 perturbed landings).
# Validated against config/schema/config.schema.yaml (defaults filled in, unknown keys refused).
# Other configurations: config/paper.yaml (the paper's n = 1000), config/test.yaml (a tiny
# smoke test), selected with `snakemake --configfile config/<name>.yaml`; they override the keys
# below (a config given with --configfile is merged over this file).

# Model parameter file (every value with unit and source), relative to the working directory.
model_parameters: config/model.yaml

# Changes to single model parameters for this study, as dotted keys of the loaded parameters,
# e.g. {"boot.stiffness_rearward": 8000, "muscles.table.vasti.fmax": 6000}.
model_overrides: {}

recording:
  path: data/recordings/synthetic_landing.csv  # SYNTHETIC demonstration recording

# Optimal-control settings. The default study uses a coarse mesh (20 ms) on the paper-like horizon
# (touchdown - 0.12 s to touchdown + 0.4 s; with + 0.2 s, 4 of 20 OP_per solves were infeasible)
# so that it finishes in minutes; config/paper.yaml uses a 10 ms mesh
# (touchdown - 0.15 s to + 0.4 s). What a landing costs with refinement and certification:
# bench/results/study_cost.json (bench/study_cost.py; docs/guide/cost.md).
ocp:
  mesh_step: 0.02
  reference_before_touchdown: 0.12
  reference_after_touchdown: 0.4
  # Impact-adaptive refinement (skiacl.ocp.refine): every landing, OP_ref and OP_per(0) solved on
  # the 20 ms mesh, then again with 5 ms and 2.5 ms steps over [IGC - 40 ms, IGC + 80 ms] of their
  # own IGC, until the deciding peak and J2 change by <= 5 %; the last change is the landing's
  # numerical error bar. Its agreement with the finest meshes: bench/results/mesh_convergence.json.
  # A landing stops refining once its class is settled within its level's mesh-error envelope
  # (outside the certification band: ocp.refinement.envelope, bench/results/refine_envelope.json);
  # its error bar is then that envelope, labelled so (classification.csv, column error_bar).
  refinement: {enabled: true}

study:
  n: 24                 # perturbed landings
  seed: 20190101        # root seed; landing i uses SeedSequence(seed, spawn_key=(i,))
  sd_deg: {trunk: 9.2, hip: 9.4, knee: 8.7, ankle: 5.2}  # Barone et al. 1999
  shard_size: 6         # landings per job: 4 shards
  threshold: 2000.0     # N, injury prone above this peak ACL force in either knee
  confidence: 0.95      # Clopper-Pearson interval of the injury-prone fraction
  allow_failed_reference: false

tables:
  digits: 1

figures:
  dpi: 150
  histogram_bins: 30
  model_left_offset: [0.0, 0.0]

# Memory (MB) and runtime (minutes) of the solve jobs, for cluster executors: about 3x what was
# measured on this mesh (bench/results/solve.json and the default run: OP_ref + OP_per(0) ~3-5 min,
# OP_per 45-100 s per landing, < 1 GB resident per process).
resources:
  reference: {mem_mb: 2000, runtime: 15}
  shard: {mem_mb: 2000, runtime: 5, runtime_per_landing: 5}

# Sensitivity variants (results/<name>/), each the base config deep-merged with its overrides;
# a non-empty sweep adds results/sweep/ comparing the injury-prone fraction. Example:
#
# sweep:
#   stiff_boot:
#     description: rear boot stiffness +50 %
#     model_overrides: {"boot.stiffness_rearward": 7500}   # config/model.yaml: 5000 N m/rad
#   small_perturbations:
#     description: half the perturbation SDs
#     study: {sd_deg: {trunk: 4.6, hip: 4.7, knee: 4.35, ankle: 2.6}}
sweep: {}
