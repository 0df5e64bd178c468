"""Rule bodies by stage of the workflow: one module per ``workflow/rules/*.smk`` file that has
moved here from :mod:`skiacl.pipeline` (so far: ``risk.smk`` -> :mod:`skiacl.jobs.risk`)."""
