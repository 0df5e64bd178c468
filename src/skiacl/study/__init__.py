"""The Monte Carlo study around the solver: perturbations, result storage, classification,
statistics, the audit and the certification's figures, export.

Submodules (imported explicitly, so that e.g. reading results does not import matplotlib):

- :mod:`.perturbations` — the Gaussian posture perturbation of landing ``i``, seeded from its
  global index so that results do not depend on how the study is sharded;
- :mod:`.store` — one HDF5 file per shard and one merged file (layout in ``docs/hdf5-layout.md``);
- :mod:`.classify` — injury-prone classification at a peak ACL force threshold and counts with a
  Clopper–Pearson interval;
- :mod:`.stats` — posture variables at initial ground contact, Table 1 (Mann–Whitney U) and
  Table 2 (Spearman), and their CSV / Markdown / LaTeX writers;
- :mod:`.posture` — stick-figure points of the model at a given posture (for Figure 3c/d);
- :mod:`.audit`, :mod:`.certify` — the audit's sample and the audit's and certification's figures
  for ``summary.json`` (their entries in ``attempts``: :mod:`.attempts`);
- :mod:`.export` — solved landings as OpenSim ``.sto`` / ``.mot`` files.

The figures are in :mod:`skiacl.figures`. Nothing here runs the optimal-control solver.
"""
