site_name: seq2seq_pose
site_description: 2D robot pose from laser scans and wheel odometry with recurrent networks, as scikit-learn estimators
repo_name: seq2seq_pose
strict: true
validation:
  anchors: warn            # broken #anchors fail the strict build
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The method: method.md
  - Data model and formats: data.md
  - Datasets: datasets.md
  - Command line: cli.md
  - Your own robot: your-own-robot.md
  - Localization on new recordings: localization.md
  - On the robot: on-the-robot.md
  - Examples: examples.md
  - Benchmarks: benchmarks.md
  - Scaling out and robustness: robustness.md
  - API reference: api.md
hooks:
  - docs/_hooks.py
exclude_docs: |
  _hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
