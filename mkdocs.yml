site_name: time-energy-trajectories
site_description: Time–energy optimal trajectory planning for 6-axis industrial robots
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Overview, tour, guarantees, benchmarks: index.md
  - Architecture: architecture.md
  - API reference:
      - kinematics: api/kinematics.md
      - planning: api/planning.md
      - optim: api/optim.md
      - studies: api/studies.md
markdown_extensions:
  - admonition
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
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
