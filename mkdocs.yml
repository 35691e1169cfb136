site_name: armjog
site_description: Drive a robot arm's tip in Cartesian space.
docs_dir: docs
strict: true
exclude_docs: |
  hooks/
  make_figures.py
  make_page_media.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - docs/hooks/generated.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The maths:
      - The planar arm: maths.md
      - The spatial arm: spatial.md
  - The jog loop: jog-loop.md
  - The arm file: arm-file.md
  - Real arms:
      - Overview: hardware/index.md
      - StandardFirmata: hardware/firmata.md
      - PCA9685: hardware/pca9685.md
      - Feetech: hardware/feetech.md
      - Dynamixel: hardware/dynamixel.md
  - The web page: web-page.md
  - A gamepad: gamepad.md
  - Moves, programs and plots: moves.md
  - The command line: cli.md
  - The Python API: api.md
  - Speed: performance.md
