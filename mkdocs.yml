site_name: windd
site_description: A multirotor as a flying anemometer — wind estimation on the companion computer, over MAVLink
docs_dir: docs
strict: true

theme:
  name: material
  font: false          # no web fonts: the site works offline, as the overlay does
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: blue grey

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - attr_list
  - pymdownx.superfences

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Use:
      - Install and try: install.md
      - Configure a vehicle: configure.md
      - Run the daemon: run.md
      - Run as a service: service.md
      - Read the output: output.md
      - Watch from the ground (overlay): overlay.md
  - Calibrate:
      - With a tunnel or a known wind: calibrate.md
      - Without a wind tunnel: calibrate-without-tunnel.md
      - Trim and the force offset: trim.md
      - Replay a log: replay.md
  - Figures:
      - Accuracy: accuracy.md
      - Reliability: reliability.md
  - Inside:
      - Architecture: architecture.md
      - Simulator: simulator.md
      - Development: development.md
