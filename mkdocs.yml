# The documentation site: `scripts/docs` (build into site/), `scripts/docs serve` (live preview).
# Pages marked "generated" are written by scripts/gen_docs.py; never edit them by hand.
site_name: bushing-pin
site_description: Kinematics, calibration, bushing localisation, statics and workflow of the UHV valve-side bushing replacement manipulator
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Regenerate the URDF: guides/urdf.md
      - Calibrate from a tracker campaign: guides/calibrate.md
      - The scanner's hand-eye: guides/hand-eye.md
      - Fit a scan (bushing localisation): guides/fit-scan.md
      - Plan and simulate the replacement: guides/replacement.md
      - Uncertainty budget and GO / NO-GO: guides/budget.md
      - Commission from measured files: guides/commission.md
      - Monte Carlo on a Dask cluster: guides/cluster.md
  - Concepts:
      - World and belief: concepts/world-and-belief.md
      - Frames: concepts/frames.md
      - The error model: concepts/error-model.md
      - The budget: concepts/budget.md
  - File formats: file-formats.md
  - CLI reference: cli.md
  - API reference:
      - api/index.md
      - bushing_pin (core modules): api/core.md
      - bushing_pin.ik: api/ik.md
      - bushing_pin.calibration: api/calibration.md
      - bushing_pin.scan: api/scan.md
      - bushing_pin.scene: api/scene.md
      - bushing_pin.load: api/load.md
      - bushing_pin.statics: api/statics.md
      - bushing_pin.workflow: api/workflow.md
      - bushing_pin.viz: api/viz.md
      - bushing_pin.budget: api/budget.md
      - bushing_pin.commission: api/commission.md
      - bushing_pin.pipeline: api/pipeline.md
      - bushing_pin.io: api/io.md
      - bushing_pin.cli: api/cli.md
  - Performance: performance.md
  - Limits: limits.md
  - Errata: errata.md
  - Architecture: architecture.md
