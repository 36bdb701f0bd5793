site_name: chute-env
site_description: Gymnasium environments and tools for a guided round cargo parachute (G-12/A-22, PMA risers)
docs_dir: docs
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Environments:
      - LandingCalm-v0: envs/landing_calm.md
      - Landing-v0: envs/landing.md
      - LandingGusty-v0: envs/landing_gusty.md
      - Aircraft-v0: envs/aircraft.md
      - Common reference: envs/reference.md
  - The model: model.md
  - The whole airdrop: airdrop.md
  - Modes and stability: modes.md
  - Clusters: clusters.md
  - Drop-log format: drop-log.md
  - Benchmark: benchmark.md
  - Wind estimation: guidance.md
  - Training: training.md
  - Rerun: rerun.md
  - System identification: sysid.md
  - Sysid studies, session by session: sysid-studies.md
  - Real data in: import.md
  - Scale-out: scale-out.md
  - Extending: extending.md
  - Security and errors: security.md
  - Test times: test-times.md
  - API reference: api.md
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs-src]  # the package as installed, staged by docs/hooks.py
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - toc:
      permalink: true
