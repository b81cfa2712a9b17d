# The jobs' software for `snakemake --use-conda` (e.g. on a cluster node without the project's venv).
# It installs hoi with its loose requirement ranges, so pip takes PyPI's default (CUDA) torch build on Linux;
# environment.lock is the exact, CPU-only set used by `make` on a workstation.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
