# The documentation site: `mkdocs build --strict` (tests/test_docs.py builds it, so CI does).
# The README is the home page, the notebooks the tutorials (executed at build time in their
# smoke mode; SPINEJAX_SMOKE=0 in the environment runs them in full), the API and CLI
# references are generated from the docstrings and the argparse parsers (docs/hooks/site.py).
site_name: spinejax
site_description: Differentiable dynamics of the curved human spine under +Gz acceleration
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
  __pycache__/
  refinements_figure.py
  tables.py
  table_*.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    scheme: default
extra_css:
  - stylesheets/extra.css
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
hooks:
  - docs/hooks/site.py
plugins:
  - search
  - mkdocs-jupyter:
      include: ["tutorials/[0-9]*.py"]  # links to notebooks/
      cache: false
      execute: true
      allow_errors: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            show_attribute_values: false  # a constant's docstring says what it holds
            separate_signature: true
nav:
  - Home: index.md
  - Getting started:
      - Using spinejax: guide.md
      - Data sets: data.md
  - Tutorials:
      - The paper, reproduced: tutorials/01_paper.py
      - Identification: tutorials/02_identify.py
      - Uncertainty: tutorials/03_uncertainty.py
      - A drop test of your own: tutorials/04_researcher.py
  - The model:
      - Equations and verification: model.md
      - The paper, point by point: paper_comparison.md
  - How-to:
      - A measured pulse: howto_pulse.md
      - Your own campaign, and experiment design: fit.md
      - Identification, the results: identification.md
      - An uncertainty spec, Monte Carlo and sensitivity: uncertainty.md
      - The exact kinematics and the refinements: refinements.md
      - A law, seat or restraint of your own: components.md
  - Reference:
      - Python API: api.md
      - Command line: cli.md
      - File formats: formats.md
  - Performance: performance.md
  - Development: development.md
  - Changelog: changelog.md
