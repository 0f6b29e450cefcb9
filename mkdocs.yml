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
  - Home: index.md
  - Getting started: getting-started.md
  - How-to guides:
      - Your own waypoints: how-to/waypoints.md
      - Your own arm from a URDF: how-to/urdf.md
      - A Cartesian path: how-to/cartesian.md
      - Sending a trajectory to a robot: how-to/export.md
      - A study at scale: how-to/scale.md
  - Explanation:
      - The formulation: explanation/formulation.md
      - The guarantees: explanation/guarantees.md
      - Robot models and planning: explanation/models.md
      - Architecture: architecture.md
  - Benchmarks: benchmarks.md
  - The tour (notebook): tour.ipynb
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
  # the notebook examples/tour.ipynb (docs/tour.ipynb links to it), shown as saved
  - mkdocs-jupyter:
      execute: false
      include_source: true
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
