# Is the right leg's larger weight in the risk model (docs/results/study200.md, "One knee at a time") a property of
# the SYNTHETIC recording's small left-right asymmetry? The same study on the recording without
# its legs' seeded offsets (data/recordings/synthetic_landing_symmetric.csv: asymmetry_deg 0, the
# same seed and noise; the trunk and the hip's path unchanged), paired landing by landing with
# base, with the noise floor of config/sweep_demo.yaml.
# Use:  snakemake --cores 2 --configfile config/sweep_symmetry.yaml
# Read: results/<variant>/risk.json (the per-leg odds ratios of each variant), results/sweep/
# paired.json, and `python bench/leg_asymmetry.py --classification results/<variant>/classification.csv`
# for each variant: if the asymmetry is the recording's, the symmetric variant's right and left
# knees respond alike (the mirror bootstrap's intervals hold 0, and base's do not).
# Cost: base and noise_floor are exactly config/sweep_demo.yaml's variants (same config hashes), so
# in the results directory of a finished demonstration (run with --rerun-triggers mtime input, so
# that a newer code version does not re-solve them) only symmetric_recording is solved (its own
# OP_ref and 200 landings, about a quarter of the demonstration: 4-9 h on 2 cores, measured there).
study:
  n: 200
  shard_size: 10

sweep:
  symmetric_recording:
    description: >-
      the SYNTHETIC recording without its legs' seeded knee and ankle offsets (asymmetry_deg 0
      instead of 2: right knee +1.8 deg and left -1.3 deg in flight, ankles +1.8 and +1.7 deg);
      the same trunk, hip path and noise
    recording: {path: data/recordings/synthetic_landing_symmetric.csv}
  noise_floor:
    description: >-
      base with another fill-reducing ordering in MUMPS (mumps_pivot_order 0, AMD, instead of OP_per's
      5, METIS): the same problem, which should have the same answer; its changes against base (other
      rounding, and hence often another local optimum) are the numerical noise of a paired
      comparison
    ocp: {ipopt_per: {mumps_pivot_order: 0}}
    noise_floor: true
