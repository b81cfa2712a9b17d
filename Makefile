# One-command set-up: every target creates the virtual environment from environment.lock if missing.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
CORES  ?= 2
CONFIG ?= config/config.yaml
GPU    ?= 0

.PHONY: all venv demo test test-fast test-slurm test-labelstudio bench lint lock clean-venv report report-check results-doc ui-check bench-stages bench-slurm bench-side-by-side seeds seeds-evidence probe

all: demo

$(STAMP): environment.lock lint.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
ifeq ($(GPU),1)
	# GPU machine: everything from the lock except its CPU torch, then PyPI's CUDA build of the same release.
	awk '/^torch==/{skip=1; next} skip && /^[^ ]/{skip=0} !skip' environment.lock > $(VENV)/lock-no-torch.txt
	$(BIN)/python -m pip install --quiet --no-input --require-hashes --no-deps -r $(VENV)/lock-no-torch.txt
	$(BIN)/python -m pip install --quiet --no-input "torch==2.13.0"
else
	$(BIN)/python -m pip install --quiet --no-input --require-hashes --no-deps -r environment.lock
endif
	$(BIN)/python -m pip install --quiet --no-input --require-hashes --no-deps -r lint.lock
	$(BIN)/python -m pip install --quiet --no-input --no-deps --no-build-isolation -e .
	touch $(STAMP)

venv: $(STAMP)

# Label Studio's own environment (its pins clash with environment.lock); labelstudio.lock is pip-compile's
# --generate-hashes lock of requirements-labelstudio.in, made as make lock makes environment.lock.
LS_VENV  = .venv-ls
LS_STAMP = $(LS_VENV)/.installed

$(LS_STAMP): labelstudio.lock
	test -x $(LS_VENV)/bin/python || $(PYTHON) -m venv $(LS_VENV)
	$(LS_VENV)/bin/python -m pip install --quiet --no-input --require-hashes --no-deps -r labelstudio.lock
	touch $(LS_STAMP)

## demo: run the whole DAG on the embedded synthetic world and print the metrics.
demo: $(STAMP)
	$(BIN)/snakemake --cores $(CORES) --configfile $(CONFIG) --workflow-profile workflow/profiles/default
	@RES=$$($(BIN)/python -c "import yaml,sys; c={}; [c.update(yaml.safe_load(open(f)) or {}) for f in sys.argv[1:]]; print(c['results'])" config/config.yaml $(CONFIG)); \
	awk '/^## Main comparison/{p=1} /^## Loss ablation|^## Virtual cameras|^## Supervision/{p=0} p' $$RES/metrics/summary.md; \
	echo; echo "All tables: $$RES/metrics/summary.md; figures: $$RES/metrics/<method>/<category>.png"; \
	echo "MLflow: $(BIN)/mlflow ui --backend-store-uri sqlite:///$$(cd $$RES && pwd)/mlflow.db"

## seeds: the five-method comparison (targets all and ablation_losses with config/seeds.yaml: isolation, contact,
## prior, ours, phosa; one tuning budget of 9 settings per tuned method on each seed's own held-out train videos)
## on each world seed of SEEDS, each in its own results root $(SEEDS_ROOT)/seed<S> (its own world, KNN, flows,
## tuning and fits), every run in one MLflow store ($(SEEDS_ROOT)/mlflow.db, tagged world_seed), then
## seeds-evidence. SEEDS=1 reruns one seed only (what is missing or out of date); one category of one seed:
## docs/evidence.md. Cost, measured at 69d705d on 2 cores (other work beside it): 762 jobs a seed, 44-65 min,
## so 2.5-3 h for seeds 0, 1, 2. Not part of .ci/run.
SEEDS      ?= 0 1 2
SEEDS_ROOT ?= results-seeds
seeds: $(STAMP)
	@st=0; for s in $(SEEDS); do \
	  echo "== world seed $$s: $(SEEDS_ROOT)/seed$$s"; \
	  $(BIN)/snakemake --cores $(CORES) --workflow-profile workflow/profiles/default \
	    --configfile $(CONFIG) config/seeds.yaml \
	    --config seed=$$s results=$(SEEDS_ROOT)/seed$$s "tracking={uri: 'sqlite:///$(abspath $(SEEDS_ROOT))/mlflow.db'}" \
	    -- all ablation_losses || st=1; \
	done; test $$st = 0
	$(MAKE) --no-print-directory seeds-evidence

## seeds-evidence: the evidence table over every seed<S> under $(SEEDS_ROOT) (seeds 0, 1 and 2 must be there):
## $(SEEDS_ROOT)/evidence.md and .csv (python -m hoi.metrics.evidence; a few seconds).
seeds-evidence: $(STAMP)
	$(BIN)/python -m hoi.metrics.evidence --root $(SEEDS_ROOT)

## probe: the unseen-interaction probe (target all with config/probe_unseen.yaml, in $(PROBE_ROOT); docs/evidence.md,
## "Unseen interactions"): in barbell, baseball_bat, basketball, bicycle, skateboard and tennis_racket one archetype
## is held out of every train video and 16 extra test videos show it (24 for tennis_racket), scored apart; contact
## only, prior only and ours, each tuned on its own held-out train videos; prints the summary's probe table (ours -
## contact only on those frames, target <= +2 cm). Cost, an ESTIMATE from the default run's job times (not run end
## to end): 597 jobs, ~85 CPU-minutes, about 45-55 min on 2 cores (162 tuning fits ~31, the 18 test fits of ~3x the
## default's test frames ~22, their metrics ~10, six flows ~12, the annotation of 56-64 videos a category ~8).
## Not part of .ci/run.
PROBE_ROOT ?= results-probe
probe: $(STAMP)
	$(BIN)/snakemake --cores $(CORES) --workflow-profile workflow/profiles/default \
	  --configfile $(CONFIG) config/probe_unseen.yaml --config results=$(PROBE_ROOT) -- all
	@awk '/^## Unseen interactions/{p=1; print; next} p && /^## /{p=0} p' $(PROBE_ROOT)/metrics/summary.md
	@echo "All tables: $(PROBE_ROOT)/metrics/summary.md"

## test: run the test suite, on two pytest-xdist workers (the DAG tests are chains of single-core jobs: two of
## them at a time keep both cores busy); the expensive session fixtures are built once (tests/conftest.py).
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist worksteal

## test-fast: the fast lane, every test not marked slow (no DAG run, no Anny body, no long training; ~1 min).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

RESULTS_ROOT = $$($(BIN)/python -c "import yaml,sys; c={}; [c.update(yaml.safe_load(open(f)) or {}) for f in sys.argv[1:]]; print(c['results'])" config/config.yaml $(CONFIG))

## report: the self-contained HTML report of a finished run, <results>/report.html (open it in any browser).
report: $(STAMP)
	$(BIN)/snakemake --cores 1 --configfile $(CONFIG) --report $(RESULTS_ROOT)/report.html
	@echo "Open $(RESULTS_ROOT)/report.html in a browser (e.g. chromium $(RESULTS_ROOT)/report.html)"

## results-doc: docs/results.md from a finished run's tables (<results>/metrics/summary.md, and the loop's), with
## the commit, the date (UTC) and the machine (hoi.viz.results_doc); generated: do not edit it by hand. Where
## $(SEEDS_ROOT)/evidence.md exists (make seeds) it is the page's headline, and $(PROBE_ROOT)'s probe table
## (make probe) follows it; e.g. make results-doc RESULTS_ROOT=results-seeds/seed0 CONFIG=config/seeds.yaml.
results-doc: $(STAMP)
	$(BIN)/python -m hoi.viz.results_doc --results $(RESULTS_ROOT) --out docs/results.md \
	    --config config/config.yaml $(if $(filter-out config/config.yaml,$(CONFIG)),--config $(CONFIG)) \
	    $(if $(wildcard $(SEEDS_ROOT)/evidence.md),--evidence $(SEEDS_ROOT)/evidence.md) \
	    $(if $(wildcard $(PROBE_ROOT)/metrics/summary.md),--probe $(PROBE_ROOT))

## report-check: render the report in headless Chromium (installed with apt-get if missing) and check what it shows.
report-check: report
	command -v chromium >/dev/null || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium)
	$(BIN)/python -m hoi.viz.report_check $(RESULTS_ROOT)/report.html --expect "Tables" --expect "Qualitative" \
	    --expect "Mean occlusion" --expect "KNN" --expect "Flows" --expect "hoi: monocular human-object reconstruction"

## ui-check: serve a finished run's MLflow store and open its experiment in headless Chromium (installed with
## apt-get if missing) as the printed link does: it must show the runs, not MLflow 3's GenAI page; writes
## <results>/mlflow_ui.png.
ui-check: $(STAMP)
	command -v chromium >/dev/null || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium)
	RES=$(RESULTS_ROOT); $(BIN)/python -m hoi.viz.mlflow_ui_check --store "sqlite:///$$(cd $$RES && pwd)/mlflow.db" \
	    --experiment hoi --screenshot $$RES/mlflow_ui.png

## test-slurm: the tiny DAG on a real single-node SLURM cluster that tests/slurm/cluster.sh installs (Debian's
## slurm-wlm, slurmdbd, munge, mariadb-server; as root), starts and stops; compared with a local run.
test-slurm: $(STAMP)
	HOI_TEST_SLURM=1 $(BIN)/python -m pytest -q -s tests/slurm

## test-labelstudio: a review round against a real Label Studio server (label-studio from .venv-ls, built from
## labelstudio.lock if missing; offline, on 127.0.0.1) through hoi.review's REST client (~1 GB; 2.5 min from
## scratch, 1 min after).
test-labelstudio: $(STAMP) $(LS_STAMP)
	HOI_LABEL_STUDIO=$(abspath $(LS_VENV))/bin/label-studio $(BIN)/python -m pytest -q -s tests/labelstudio

## bench: print timings against peers measured in the same run.
bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

## bench-stages: where each job's seconds go: the tiny DAG, then each of its jobs rerun alone with timers
## (interpreter, imports, body build, work) and each stage's first job profiled (benchmarks/bench_stages.py).
bench-stages: $(STAMP)
	$(BIN)/python benchmarks/bench_stages.py

## bench-side-by-side: the demo's DAG of BASE (default 2d780ba) and HEAD at once, one core each, from fresh
## checkouts; prints wall, CPU, job walls and MLflow durations per rule and their ratios (35-50 min on the default
## world; WORLD=config/world_static.yaml BASE_WORLD= for 2d780ba's own world: its default, which that file restates)
## (benchmarks/side_by_side.py).
BASE  ?= 2d780ba
WORLD ?=
BASE_WORLD ?= $(WORLD)
bench-side-by-side: $(STAMP)
	$(BIN)/python benchmarks/side_by_side.py --base $(BASE) $(if $(WORLD),--configfile $(WORLD)) \
	    --base-configfile $(BASE_WORLD)

## bench-slurm: the tiny DAG on tests/slurm's single-node SLURM cluster with --jobs 1 and --jobs 2 (as root, ~10 min)
bench-slurm: $(STAMP)
	$(BIN)/python benchmarks/bench_slurm_jobs.py

## lint: the workflow (snakemake --lint, snakefmt) and the Python (ruff check, ruff format), all must be clean.
lint: $(STAMP)
	$(BIN)/snakemake --lint
	$(BIN)/snakefmt -l 120 --check Snakefile workflow/
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

## lock: recompile environment.lock from requirements.in, and lint.lock (the lint tools, held to the pins of
## environment.lock) from requirements-lint.in (needs network access to the package index).
lock:
	$(PYTHON) -m venv /tmp/hoi-lock-env && /tmp/hoi-lock-env/bin/pip install --quiet pip-tools
	/tmp/hoi-lock-env/bin/pip-compile --generate-hashes --allow-unsafe --strip-extras \
	    --no-emit-index-url --no-emit-find-links -o environment.lock requirements.in
	/tmp/hoi-lock-env/bin/pip-compile --generate-hashes --allow-unsafe --strip-extras \
	    --no-emit-index-url --no-emit-find-links -o lint.lock requirements-lint.in

clean-venv:
	rm -rf $(VENV)
