# The manual as a site: `make docs` serves it (mkdocs serve); CI builds it with `mkdocs build --strict`.
site_name: pickplace
site_description: Object detection and recognition for a pick and place robot, reproduced and carried further
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
# docs/results is a symlink to experiments/results: the figures are served from where the
# commands write them (no copies). The tables there are included into pages (snippets), so
# they are not pages of their own.
exclude_docs: |
  /results/*
  !/results/figures/
# A broken link, anchor or a page left out of the nav fails `mkdocs build --strict`.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.snippets:
      # Result tables are included from the files their commands write, never typed here;
      # a missing file fails the build.
      base_path: ["."]
      check_paths: true
nav:
  - Home: index.md
  - Stages:
      - Synthetic data: synthetic-data.md
      - Extraction & coordinates: extraction.md
      - Training & Table 1: training.md
      - Export, predict, evaluate: predict.md
      - Real photos: real-photos.md
      - Learned detector (heatnet): heatnet.md
      - Driving the arm: arm.md
      - The physical cell: physics.md
      - Cell page: cell-page.md
      - Calibrate page: calibrate-page.md
      - The studio: studio.md
      - The audit of the shared frames: audit.md
  - Add your own kind of part: teach.md
  - Bring your own data: own-data.md
  - Bad input: bad-input.md
  - Where outputs land: outputs.md
  - Measured figures: figures.md
  - Dependencies: dependencies.md
  - Development: development.md
