"""MLflow tracking: an SQLite store inside the results root by default, one run per pipeline job.

The tracking URI is ``$MLFLOW_TRACKING_URI`` if set, else the config's ``tracking.uri``, else
``sqlite:///<results>/mlflow.db``; artifacts go to ``<results>/mlartifacts`` (set explicitly: MLflow 3 refuses the
old file store). :func:`init_tracking` creates the database and experiment once, before jobs start; each job
then opens :func:`job_run`, tagged with rule, category, method, config hash and code version, with the config
slice it used as params.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import subprocess
import time
from pathlib import Path
from typing import Any, Iterator, Mapping

log = logging.getLogger(__name__)


def resolve_tracking_uri(results_root: str | os.PathLike, configured: str | None = None) -> str:
    """``$MLFLOW_TRACKING_URI`` > ``configured`` > ``sqlite:///<results_root>/mlflow.db`` (absolute path)."""
    if os.environ.get("MLFLOW_TRACKING_URI"):
        return os.environ["MLFLOW_TRACKING_URI"]
    if configured:
        return configured
    return f"sqlite:///{Path(results_root).resolve() / 'mlflow.db'}"


def config_hash(obj: Any) -> str:
    """Stable short hash of a JSON-serialisable config slice."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:12]


def code_version() -> str:
    """``hoi`` version plus the git commit of the checkout (``+dirty`` with local changes), when available."""
    from hoi import __version__

    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return f"{__version__}+{sha}{'.dirty' if dirty else ''}"
    except (OSError, subprocess.SubprocessError):
        return __version__


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested mapping -> ``{"a.b.c": "value"}`` with values as strings (MLflow params)."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = json.dumps(v, default=str) if not isinstance(v, str) else v
    return out


def _retry(fn, what: str, attempts: int = 8):
    """SQLite allows one writer at a time: retry briefly when parallel jobs collide."""
    for i in range(attempts):
        try:
            return fn()
        except Exception as e:  # mlflow wraps sqlite's "database is locked" in several exception types
            if "locked" not in str(e).lower() or i == attempts - 1:
                raise
            time.sleep(0.2 * 2 ** i)
            log.debug("retrying %s after %s", what, e)


def init_tracking(uri: str, experiment: str, artifact_root: str | os.PathLike) -> str:
    """Create the tracking store and the experiment if missing; return the experiment id."""
    import mlflow

    if uri.startswith("sqlite:///"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    mlflow.set_tracking_uri(uri)
    client = mlflow.MlflowClient(uri)
    exp = _retry(lambda: client.get_experiment_by_name(experiment), "get experiment")
    if exp is not None:
        return exp.experiment_id
    Path(artifact_root).mkdir(parents=True, exist_ok=True)
    try:
        return _retry(lambda: client.create_experiment(experiment, artifact_location=Path(artifact_root).resolve().as_uri()),
                      "create experiment")
    except Exception:  # created concurrently by another process
        exp = client.get_experiment_by_name(experiment)
        if exp is None:
            raise
        return exp.experiment_id


class JobRun:
    """Handle on an open MLflow run: metrics, params and artifacts, all retried on SQLite lock contention."""

    def __init__(self, client, run_id: str):
        self.client, self.run_id = client, run_id

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        import math

        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, step or 0) for k, v in metrics.items() if v is not None and math.isfinite(float(v))]
        if items:
            _retry(lambda: self.client.log_batch(self.run_id, metrics=items), "log metrics")

    def log_params(self, params: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        flat = flatten(params)
        items = [Param(k, v[:6000]) for k, v in flat.items()]
        for i in range(0, len(items), 90):
            _retry(lambda chunk=items[i:i + 90]: self.client.log_batch(self.run_id, params=chunk), "log params")

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        _retry(lambda: self.client.log_artifact(self.run_id, str(path), artifact_path), "log artifact")


@contextlib.contextmanager
def job_run(uri: str, experiment: str, artifact_root: str | os.PathLike, rule: str, params: Mapping[str, Any],
            category: str | None = None, method: str | None = None, extra_tags: Mapping[str, str] | None = None,
            ) -> Iterator[JobRun]:
    """Open one MLflow run for a pipeline job; it ends FINISHED, or FAILED if the job raises."""
    import mlflow

    exp_id = init_tracking(uri, experiment, artifact_root)
    client = mlflow.MlflowClient(uri)
    tags = {"rule": rule, "config_hash": config_hash(params), "code_version": code_version()}
    if category:
        tags["category"] = category
    if method:
        tags["method"] = method
    tags.update(extra_tags or {})
    name = "/".join(x for x in (rule, method, category) if x)
    run = _retry(lambda: client.create_run(exp_id, run_name=name, tags=tags), "create run")
    handle = JobRun(client, run.info.run_id)
    try:
        handle.log_params(params)
        yield handle
    except BaseException:
        _retry(lambda: client.set_terminated(run.info.run_id, "FAILED"), "end run")
        raise
    _retry(lambda: client.set_terminated(run.info.run_id, "FINISHED"), "end run")
