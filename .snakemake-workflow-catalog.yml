# Usage instructions for the Snakemake workflow catalog
# (https://snakemake.github.io/snakemake-workflow-catalog, "standardized usage"; format as in the
# catalog's docs/about/adding_workflows.md). The configuration reference the catalog shows is
# config/README.md, generated from config/schema/config.schema.yaml by docs/gen_config_readme.py.
usage:
  mandatory-flags:
    desc: >-
      Give the number of cores (--cores, e.g. 2); profiles/default (applied automatically) asks
      for 2. The default config runs a 24-landing demonstration on the shipped SYNTHETIC
      recording; choose another study with --configfile (config/test.yaml: 3 landings, a smoke
      test; config/paper.yaml: the paper's n = 1000). Solve jobs are single-threaded and need gcc
      for the compiled derivatives (or --config ocp='{derivatives: sx}'). On SLURM use
      --workflow-profile profiles/slurm with SBATCH_ACCOUNT and SBATCH_PARTITION set.
    flags: --cores 2
  software-stack-deployment:
    # workflow/envs/skiacl.yaml (conda-forge, plus an editable pip install of this repository);
    # the tests and CI run without --sdm, in a virtual environment from `pip install -e ".[workflow]"`.
    conda: true
  # `snakemake --report report.html` (tested in tests/test_workflow_e2e.py)
  report: true
