# The docs site: `.venv/bin/mkdocs serve` (or `mkdocs build --strict`, as tests/test_docs_site.py does).
# A new page under docs/readme/ needs one line in the nav below, in the section it belongs to.
site_name: robot-follow
site_description: Find, centre and follow a target with a camera on a mobile robot; every device has a byte-level fake.
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started:
      - A robot of your own: readme/real-robot.md
      - Bringing up a robot (check, drive): readme/bench-commands.md
      - Platforms: readme/platforms.md
  - Using it:
      - Commands: readme/commands.md
      - New configs, world paths, extras, start-up: readme/cli.md
      - The run summary: readme/summary.md
      - Operator tools: readme/operator.md
      - Randomised scenarios: readme/scenarios.md
  - Devices and drivers:
      - Ports: readme/ports.md
      - Cameras: readme/cameras.md
      - Pioneer (P2OS): readme/p2os.md
      - Kobuki: readme/kobuki.md
      - Sony VISCA: readme/visca.md
      - MAVLink PWM: readme/mavlink-pwm.md
  - Simulation:
      - Simulated worlds: readme/worlds.md
      - The simulated camera: readme/camera-model.md
  - Vision and behaviour:
      - Finding the target: readme/vision-detection.md
      - Tracking and robot track: readme/vision-tracking.md
      - Behaviour: readme/behaviour.md
      - Overhead fleet tracker (robot overhead): readme/overhead.md
  - Camera network:
      - Camera network (seed 004): readme/network.md
  - Safety and performance:
      - What stops the robot: readme/safety.md
      - Reliability: readme/reliability.md
      - Performance: readme/performance.md
      - Measurements: readme/bench.md
  - Reference:
      - Configuration keys: reference/config.md
      - World-file keys: reference/world.md
  - Internals:
      - Design: design.md
      - Code layout: readme/code-layout.md
      - Writing the docs: readme/writing-docs.md
