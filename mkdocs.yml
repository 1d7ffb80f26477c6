# The documentation site. Build it with warnings as errors, as CI does (tests/test_docs.py):
#   python -m mkdocs build --strict --site-dir /tmp/coopgvf-site
# It needs coopgvf importable (pip install -e '.[test]'): the scenario and CLI references are
# generated from the package at build time by the hook docs/gen_pages.py.
site_name: coopgvf
site_description: Non-singular cooperative guiding vector fields for paths on moving targets
docs_dir: docs
theme:
  name: readthedocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Theory: theory.md
  - Scenario files: scenario-reference.md
  - Command line: cli.md
  - Python API: api.md
  - Architecture: architecture.md
  - Adding a path or a transformation: extending.md
  - Conventions: conventions.md
  - Bad inputs and their messages: bad-inputs.md
  - Your data is safe: data-safety.md
  - Vehicles and the controller API: vehicles.md
  - Real dynamics (JSBSim): real-dynamics.md
  - Imperfect communication: communication.md
  - The interactive view: view.md
  - Collision avoidance: avoidance.md
  - ROS 2 logs (MCAP): export.md
  - The theta exchange over MAVLink: mavlink-theta.md
  - Flying vehicles over MAVLink (fly, sitl): mavlink.md
  - Swarms, batches and speed: performance.md
  - Studies:
      - The gain g: studies/gain-g.md

# The hook and the griffe extension are code, not pages.
exclude_docs: |
  gen_pages.py
  gen_api.py
  griffe_roles.py
  view_screenshots.py
  __pycache__/

# Pages and links are checked: a page missing from docs/, a broken link or anchor fails the
# strict build.
validation:
  nav:
    omitted_files: info
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

hooks:
  - docs/gen_pages.py

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  # MathJax renders the LaTeX of the theory page (pymdownx.arithmatex, generic mode); without
  # it the equations show as readable LaTeX source.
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
            extensions:
              - docs/griffe_roles.py
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false
            docstring_section_style: table
