site_name: metaopt
site_description: Fair comparisons of metaheuristics, first on online UAV path planning
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Getting started: index.md
  - The problem, made exact: problem.md
  - Algorithms as implemented: algorithms.md
  - What each object accepts: inputs.md
  - Results: results.md
  - Run files and reports: files.md
  - Performance: performance.md
  - Reproducibility across CPUs: reproducibility.md
  - Running a study on a cluster: cluster.md
  - Extending (optimizers, problems, tuning, clusters): extending.md
  - Baselines against their libraries: baselines.md
  - Convex reference: convex.md
  - Clairvoyant ceiling: ceiling.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
