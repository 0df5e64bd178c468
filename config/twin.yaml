# Twin experiment (issue 12): the study run on a SYNTHETIC (model-generated) recording with a known
# truth, data/recordings/twin_landing.csv, made by
#   python -m skiacl.ocp.twin --out data/recordings/twin_landing.csv
# (a minimum-J2 landing of this model from the default recording's flight state, sampled at
# 200 Hz with 1 deg / 1 cm Gaussian noise; the noise-free truth is twin_landing_truth.csv).
# OP_ref on it must recover the truth within the noise, and OP_per(0) must reproduce the truth
# on [t1, T] (tests/test_twin.py). Use: snakemake --configfile config/twin.yaml --cores 2
# Merged over config/config.yaml.
recording:
  path: data/recordings/twin_landing.csv  # SYNTHETIC (model-generated)

ocp:
  # tracking scales equal to the twin's known noise SDs (1 cm, 1 deg): J1 is then the mean squared
  # standardised residual, the maximum-likelihood fit under Gaussian noise. With the default
  # config's 2 cm / 2 deg, effort (J2) pulls OP_ref off the truth by up to 1.51 deg RMS (knee_l)
  sigma: {hip_x: 0.01, hip_y: 0.01, trunk: 1.0, hip: 1.0, knee: 1.0, ankle: 1.0}
  # the twin file ends 0.4 s after the truth's touchdown (exactly the default horizon end, which
  # rounding can push past the last sample)
  reference_after_touchdown: 0.38
  # OP_per(0) starts from OP_ref's whole state at t1, muscle states included: only then is the
  # truth's tail the optimum of the tail problem (Bellman's principle; ocp/twin.py)
  fix_muscle_states_at_t1: true
  # The truth is a collocation solution on the 20 ms study mesh, and Bellman's principle holds
  # for the same discretisation only: OP_ref and OP_per(0) are solved on that mesh, unrefined
  # (a refined OP_ref gives OP_per other boundary states; with 0.6.0's defaults, refinement and t1 alignment, OP_per(0) moved
  # knee_l 6.3 deg RMS off the truth), and t1 is the generator's node.
  refinement: {enabled: false}
  t1_alignment: nearest_node
