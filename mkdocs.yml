site_name: coverplan
site_description: Planning multi-head PCB drilling machines — split the holes among K heads, order them, verify the plan.
docs_dir: docs
site_dir: site
# the gallery's pictures are made by docs/hooks/gallery.py from real runs at every build, never committed
hooks:
  - docs/hooks/gallery.py
  - docs/hooks/reference.py
exclude_docs: |
  hooks/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    primary: blue grey

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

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
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            separate_signature: true
            show_signature_annotations: true
            extensions:
              - docs/hooks/griffe_roles.py

# every broken link, anchor or reference is a warning, and `mkdocs build --strict` fails on warnings
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - How-to guides:
      - howto/index.md
      - "A board: PTH + NPTH with slots": howto/board.md
      - A panel: howto/panel.md
      - The shop's drills and the job report: howto/drills.md
      - Registration with fiducials: howto/registration.md
      - The LinuxCNC program: howto/linuxcnc.md
      - The objective and the time limit: howto/objective.md
      - A machine of your own: howto/machine.md
      - coverplan in a Python pipeline: howto/python.md
  - Machine design studies: studies.md
  - How it works:
      - how/index.md
      - The model: how/model.md
      - The pipeline: how/pipeline.md
      - What is proved, what is heuristic: how/guarantees.md
      - Benchmarks: how/benchmarks.md
  - The plan file: plan-file.md
  - Gallery: gallery.md
  - Reference:
      - reference/index.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Planning choices: reference/params.md
      - Registries: reference/choices.md
      - Plan records: reference/plan.md
      - Sweeps: reference/sweep.md
