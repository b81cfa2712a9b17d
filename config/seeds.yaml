# make seeds (docs/evidence.md): the five-method comparison with one tuning budget per method, layered on the
# default config (--configfile config/config.yaml config/seeds.yaml). The Makefile gives each world seed its own
# results root and one shared MLflow store: --config seed=S results=results-seeds/seedS
# "tracking={uri: 'sqlite:///<abs>/results-seeds/mlflow.db'}"; the values below are seed 0's.
results: results-seeds/seed0
seed: 0
fit:
  run: [isolation, contact, prior, ours, phosa]   # all five in the summary's tables and in each category's target
  tuning: {enabled: true}                         # the grids of config/config.yaml's fit.tuning
