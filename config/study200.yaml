# A 200-landing study on the default mesh (20 ms) and horizon (issue 12, item 9): the default
# study's settings with n = 200, so that the injury-prone fraction and Tables 1-2 rest on more
# than 24 landings. Use:  snakemake --configfile config/study200.yaml --cores 2
# Merged over config/config.yaml. Measured cost: docs/guide/cost.md.
study:
  n: 200
  shard_size: 10
