site_name: coverage_env
site_description: Multi-robot coverage and exploration in non-Euclidean metric spaces (Bhattacharya, Ghrist, Kumar 2012) as a MuJoCo / PettingZoo benchmark
docs_dir: docs
site_dir: build/site
strict: true
# the Griffe extension the API pages load (not a page)
exclude_docs: |
  griffe_rst.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

markdown_extensions:
  - admonition
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/griffe_rst.py:RstToMarkdown
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
            heading_level: 2

nav:
  - Home: index.md
  - Design:
      - environment.md
      - geometry.md
      - exploration.md
      - reweighted.md
      - world.md
      - policy.md
      - figures.md
      - benchmarks.md
      - learned.md
      - real-maps.md
  - changelog.md
  - API reference:
      - api/env.md
      - api/scenarios.md
      - api/team.md
      - api/geometry.md
      - api/exploration.md
      - api/maps.md
      - api/policies.md
      - api/sim.md
      - api/render.md
