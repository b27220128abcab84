# The documentation site: `make docs` builds it with `mkdocs build --strict` into site/
# (warnings are errors: a broken link or anchor, an unresolved API reference, a tutorial
# cell that raises). Decision 85 in docs/architecture-decisions.md gives the choices.
site_name: smcgen
site_description: Symbolic-to-C sliding mode controller compiler for chemical processes (Peng 2004)
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false
hooks:
  - mkdocs_hooks.py          # drops the notebook template's MathJax loader; no remote assets

theme:
  name: material
  font: false          # no web fonts fetched at view time: the system's fonts
  features:
    - navigation.sections
    - content.code.copy

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - tables
  - toc:
      permalink: true
      # GitHub's anchors (lower case, Unicode kept, each space a hyphen), so that one link
      # works both on the site and in the repository's Markdown view
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - admonition
  - pymdownx.superfences

plugins:
  - search
  - mkdocs-jupyter:
      include: ["tutorial.md"]
      execute: true
      allow_errors: false       # a cell that raises fails the build
      cache: false              # always executed against the installed smcgen
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            members_order: source
            heading_level: 2

validation:
  omitted_files: info        # a new docs/*.md page not yet in the nav is still built
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - User guide:
      - Model format: model-format.md
      - Method and schemes: method.md
      - Tuning: tuning.md
      - Embedding (C contract): c-contract.md
      - FMU export: fmu.md
      - Monte Carlo (workers, Dask): montecarlo.md
      - JSON outputs: json-outputs.md
      - Derivation report: report.md
      - Security: security.md
      - Budgets: budgets.md
      - Files written: files.md
  - Thesis reproduction:
      - Shipped models and results: models.md
      - Thesis readings: thesis-readings.md
  - API reference:
      - Overview: api/index.md
      - Pipeline: api/pipeline.md
      - Simulation and Monte Carlo: api/simulation.md
      - Runtime (compiled controller): api/runtime.md
      - Data objects (ir): api/ir.md
      - Errors: api/errors.md
  - Design:
      - Architecture: architecture.md
      - Architecture decisions: architecture-decisions.md
      - Decision index: decisions.md
