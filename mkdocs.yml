# The documentation site: make docs (mkdocs build --strict --site-dir build/site).
# It builds offline: no web fonts, no plugin that fetches anything at build time.
site_name: jaxarrival
site_description: Noise-optimal arrival trajectories for passenger aircraft, in JAX
docs_dir: docs
site_dir: build/site
copyright: Copyright (c) 2026 the jaxarrival authors, MIT License

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

hooks:
  - docs/hooks/config_reference.py   # the configuration reference and the notebooks

exclude_docs: |
  hooks/

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              ignore_init_summary: true
              warn_unknown_params: false
              warn_missing_types: false
            show_submodules: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
  - mkdocs-jupyter:
      execute: false
      include: ["notebooks/*.ipynb"]
      include_source: true

validation:
  omitted_files: info
  absolute_links: info
  unrecognized_links: info

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model:
      - The model: model.md
      - Any ANP jet: ANP_MODEL.md
      - Departures: departures.md
      - "A night's traffic": traffic.md
      - From the optimum to a procedure: procedures.md
  - How-to guides:
      - "The search: any order, one budget": howto/search.md
      - A real airport: howto/real-airport.md
      - Populations: howto/populations.md
      - The fleet and fuel: howto/fleet.md
      - Pareto fronts: howto/pareto.md
      - Sweeps and clusters: howto/sweeps.md
      - "Studies: hundreds of optimisations": howto/studies.md
      - Studies on Ray or SLURM: howto/studies-cluster.md
      - Resume, interrupts and errors: howto/resume.md
      - Adding a strategy, aircraft kind or objective: howto/extend.md
  - Reference:
      - Configuration: reference/config.md
      - API:
          - reference/api/index.md
          - jaxarrival.config: reference/api/config.md
          - jaxarrival.geo: reference/api/geo.md
          - jaxarrival.model: reference/api/model.md
          - jaxarrival.operations: reference/api/operations.md
          - jaxarrival.traffic: reference/api/traffic.md
          - jaxarrival.procedure: reference/api/procedure.md
          - jaxarrival.populations: reference/api/populations.md
          - jaxarrival.evaluate: reference/api/evaluate.md
          - jaxarrival.search: reference/api/search.md
          - jaxarrival.io: reference/api/io.md
          - jaxarrival.viz: reference/api/viz.md
          - jaxarrival.cli: reference/api/cli.md
  - "Reliability: what a run guarantees": reliability.md
  - Results and benchmarks: results.md
  - Notebooks:
      - Model tour: notebooks/01_model_tour.ipynb
      - Results: notebooks/02_results.ipynb
      - Trade-offs: notebooks/03_tradeoffs.ipynb
      - Departures: notebooks/04_departures.ipynb
      - "A night's traffic": notebooks/05_night.ipynb
