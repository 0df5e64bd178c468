# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (http://127.0.0.1:8000)
# or `mkdocs build --strict` (into site/; a broken link, reference or macro fails the build).
# tests/test_docs.py builds it in strict mode and checks every rendered number against its JSON.
site_name: skiacl
site_description: >-
  Monte Carlo optimal control of ski-jump landings and ACL forces: an open reproduction of
  Heinrich et al. (2019), CMBBE 22(1):3-10
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: light mode}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

hooks:
  - docs/hooks.py

plugins:
  - search
  - macros:
      module_name: docs/macros
      on_undefined: strict
      on_error_fail: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: false
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - Running a study: guide/running.md
      - How long a study takes: guide/cost.md
      - Configuration: guide/configuration.md
      - Configuration reference: guide/config-reference.md
      - Your own recording: guide/recordings.md
      - Recording format: recording-format.md
      - OpenSim presets: opensim-presets.md
      - The synthetic landing: synthetic-landing.md
      - Sweeps and paired comparisons: guide/sweeps.md
      - Animations and OpenSim export: guide/animation-export.md
      - Running on SLURM: guide/cluster.md
      - When things go wrong: guide/troubleshooting.md
  - Method:
      - The study, step by step: method/study.md
      - The model: method/model.md
      - Model parameters: parameters.md
      - Ranges of the estimates: method/estimates.md
      - OP_ref and OP_per: method/ocp.md
      - Mesh refinement and error bars: method/refinement.md
      - Certification near the threshold: method/certification.md
      - The two intervals of the fraction: method/uncertainty.md
      - Risk model and paired comparisons: method/analysis.md
      - Known limitations: method/limitations.md
      - Glossary: glossary.md
      - HDF5 layout: hdf5-layout.md
  - Results:
      - The default study: results/default.md
      - 200 landings: results/study200.md
      - The sweep demonstration: results/sweep.md
      - Credibility checks: results/credibility.md
  - Benchmarks:
      - Benchmark scripts: bench/index.md
      - Performance of the solves: performance.md
  - Architecture and contributing:
      - Architecture: dev/architecture.md
      - Testing: dev/testing.md
      - Contributing: dev/contributing.md
  - Changelog: CHANGELOG.md
  - API reference:
      - api/index.md
      - skiacl.model: api/model.md
      - skiacl.data: api/data.md
      - skiacl.ocp: api/ocp.md
      - skiacl.study: api/study.md
      - skiacl.figures: api/figures.md
      - skiacl.jobs, variants, cli: api/jobs.md
      - skiacl.config, fileio: api/config.md
