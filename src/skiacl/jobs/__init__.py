"""The workflow's rule bodies, one module per ``workflow/rules/*.smk`` file (rule ``shard`` ->
:func:`skiacl.jobs.montecarlo.run_shard`), plus :mod:`.environment` (thread limits, logs).

Every ``run_*`` function takes plain paths and values, so it can be called (and debugged)
without Snakemake. The scripts in ``workflow/scripts/`` import :func:`.environment.job_environment`
first and the job's module inside it, so nothing here imports a submodule.
"""
