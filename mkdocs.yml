site_name: ehsd
site_description: Model, simulate, analyse and tune an electrohydraulic servo drive and choose its correcting link
docs_dir: docs
site_dir: site
strict: true
validation:            # a broken link or anchor fails the strict build
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guide:
      - The study: guide/study.md
      - Simulate, transfer function, sweep: guide/simulate.md
      - Tune: guide/tune.md
      - Choose: guide/choose.md
      - The digital link: guide/digital.md
      - The configuration file: guide/config.md
      - The physical drive: guide/physical.md
      - Identify the drive from its logs: guide/identify.md
      - The web tuner (serve): guide/serve.md
      - Python: guide/python.md
      - Dask: guide/dask.md
  - How the numbers are made: methods.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Reference:
      - Configuration: reference/config.md
      - Table of figures: reference/figures.md
      - Python API: reference/api.md
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            heading_level: 2
            show_symbol_type_heading: true
            show_symbol_type_toc: true
