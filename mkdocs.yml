# The documentation site: pip install -e ".[docs]"; mkdocs serve (http://127.0.0.1:8000) or
# mkdocs build --strict --site-dir <folder outside the checkout>. tests/test_docs.py builds it
# with --strict, so a broken link, a missing page or a page outside the nav fails the suite.
site_name: tumbench
site_description: A reproducible evaluation harness for motion segmentation on TUM Kitchen
docs_dir: docs
# Never inside the checkout by default: `mkdocs build` without --site-dir writes here (ignored by git).
site_dir: .cache/site
strict: true
theme:
  name: material
  # No web fonts: the build and the site work offline (the system's fonts are used).
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
plugins:
  # Material's search runs in the browser from an index built here; nothing is fetched.
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  # A link to a folder (`runs/`, in a published sweep) is left as is; a link to a missing file fails.
  unrecognized_links: info
  anchors: warn
# The published reports, reached through docs/reports (a link to ../reports): their pages are
# part of the site, outside the nav; a sweep's per-job folders (whose figures are not committed)
# are left out.
not_in_nav: |
  /reports/
exclude_docs: |
  /reports/*/runs/
  /reports/*/multirun.yaml
nav:
  - Home: index.md
  - Tutorials:
      - Reproduce Fig. 13 in five minutes: tutorials/reproduce-fig13.md
      - Score your own segmenter: tutorials/your-segmenter.md
  - How-to guides:
      - Add a segmenter: how-to/add-segmenter.md
      - Add a dataset: how-to/add-dataset.md
      - Add a metric: how-to/add-metric.md
      - Add an experiment: how-to/add-experiment.md
      - Run part of a sweep: how-to/part-of-a-sweep.md
      - Use MLflow or an MLflow server: how-to/mlflow.md
      - Run a sweep on SLURM or Ray: how-to/cluster.md
      - Publish a report: how-to/publish.md
  - Reference:
      - The command line: reference/cli.md
      - Every config key: reference/config.md
      - Config groups: reference/config-groups.md
      - What a run writes: reference/outputs.md
      - The record fields: reference/records.md
      - The Python API: reference/api.md
  - Background:
      - The method and the harness: background/method.md
      - The readings of "similar": background/similarity.md
      - Chance controls: background/chance.md
      - What the paper leaves unstated: background/unstated.md
      - The data: background/data.md
      - Guarantees: background/guarantees.md
      - Performance notes: background/performance.md
