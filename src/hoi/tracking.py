"""MLflow tracking: an SQLite store inside the results root by default, one run per pipeline job.

The tracking URI is ``$MLFLOW_TRACKING_URI`` if set, else the config's ``tracking.uri``, else
``sqlite:///<results>/mlflow.db``; artifacts go to ``<results>/mlartifacts`` (set explicitly: MLflow 3 refuses the
old file store). :func:`init_tracking` creates the database and experiment once, before jobs start; each job
then opens :func:`recorded_run`, tagged with rule, category, method, config hash and code version (and, from the
workflow, the data source, the world seed and the data-scale subset), with the config slice it used as params named
by its dotted config path (``fit.lambda_prior``, ``seed``; the job's inputs by their plain name: ``video``), which
writes the run to a JSON record (a declared output of the job). The workflow imports each record as soon as the job
has written it (:class:`RecordWatcher`, every few seconds) and once more when it ends (:func:`import_records`). No
job reads the tracking URI, so where the runs go never reruns a job.

One job, one current run: a run is tagged with its job (``job``: the record's path under the records folder, e.g.
``fit/ours/cello``) and its results root (``results``: :func:`results_id`); importing a rerun job's record deletes
the job's earlier runs (MLflow's soft delete: the UI's "Deleted" filter still shows them, tagged ``superseded_by``
the new run).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import subprocess
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hoi import __version__
from hoi.io import atomic_path, write_json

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
    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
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


def scalar_metrics(d: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """The finite numbers of a nested mapping as MLflow metrics ``{"a.b": 1.0}`` (booleans, strings, lists and
    non-finite values left out)."""
    import math

    out: dict[str, float] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(scalar_metrics(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)):
            out[key] = float(v)
    return out


def _retry(fn, what: str, attempts: int = 8):
    """SQLite allows one writer at a time: retry briefly when parallel jobs collide."""
    for i in range(attempts):
        try:
            return fn()
        except Exception as e:  # mlflow wraps sqlite's "database is locked" in several exception types
            if "locked" not in str(e).lower() or i == attempts - 1:
                raise
            time.sleep(0.2 * 2**i)
            log.debug("retrying %s after %s", what, e)


@contextlib.contextmanager
def store_lock(uri: str) -> Iterator[None]:
    """An exclusive lock on an SQLite tracking store (``<db>.lock``, ``flock``) for as long as the block runs; a
    no-op for other stores. Two workflows that create or import into one store at once would otherwise race on
    MLflow's schema migrations ("duplicate column") and on SQLite's single writer ("database is locked")."""
    if not uri.startswith("sqlite:///"):
        yield
        return
    import fcntl

    db = Path(uri[len("sqlite:///") :])
    db.parent.mkdir(parents=True, exist_ok=True)
    with open(db.with_name(db.name + ".lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def init_tracking(uri: str, experiment: str, artifact_root: str | os.PathLike) -> str:
    """Create the tracking store and the experiment if missing; return the experiment id."""
    with store_lock(uri):
        return _init_tracking(uri, experiment, artifact_root)


#: the experiment tag that makes MLflow 3's UI open an experiment on its runs (its "model training" view) rather
#: than on the GenAI page that asks for a first trace
EXPERIMENT_KIND = ("mlflow.experimentKind", "custom_model_development")


def _init_tracking(uri: str, experiment: str, artifact_root: str | os.PathLike) -> str:
    import mlflow

    client = mlflow.MlflowClient(uri)
    exp = _retry(lambda: client.get_experiment_by_name(experiment), "get experiment")
    if exp is None:
        Path(artifact_root).mkdir(parents=True, exist_ok=True)
        try:
            exp_id = _retry(
                lambda: client.create_experiment(
                    experiment,
                    artifact_location=Path(artifact_root).resolve().as_uri(),
                    tags=dict([EXPERIMENT_KIND]),
                ),
                "create experiment",
            )
            return exp_id
        except Exception:  # created concurrently by another process
            exp = client.get_experiment_by_name(experiment)
            if exp is None:
                raise
    if exp.tags.get(EXPERIMENT_KIND[0]) != EXPERIMENT_KIND[1]:  # a store an older hoi created
        _retry(lambda: client.set_experiment_tag(exp.experiment_id, *EXPERIMENT_KIND), "tag experiment")
    return exp.experiment_id


def experiment_url(base: str, experiment_id: str) -> str:
    """The experiment's page in the model-training view (its runs), under the UI at ``base``."""
    return f"{base.rstrip('/')}/#/experiments/{experiment_id}?workflowType=machine_learning"


def browse_hint(uri: str, experiment: str, artifact_root: str | os.PathLike) -> str:
    """How to look at the runs: the ``mlflow ui`` command for the store and the experiment's page in the
    model-training view (:func:`experiment_url`; MLflow 3 opens on its GenAI view
    otherwise)."""
    exp_id = init_tracking(uri, experiment, artifact_root)
    page = experiment_url("http://127.0.0.1:5000", exp_id)
    return f"browse runs with: mlflow ui --backend-store-uri {uri} and open {page}"


@dataclass(frozen=True)
class WorkflowTracking:
    """Where a workflow imports its jobs' MLflow records: the store (:func:`resolve_tracking_uri`), the experiment,
    the artifact root and the records' folder, all under the results root unless configured. Never a job's param:
    changing the store or moving the checkout reruns nothing."""

    uri: str
    experiment: str
    artifacts: str
    records: str

    @classmethod
    def of_run(cls, results_root: str | os.PathLike, tracking: Mapping[str, Any]) -> WorkflowTracking:
        """From the results root and the config's ``tracking`` section (``uri``, ``experiment``)."""
        root = Path(results_root)
        uri = resolve_tracking_uri(root, tracking.get("uri"))
        return cls(uri, tracking["experiment"], str((root / "mlartifacts").resolve()), str(root / "tracking/records"))

    def record(self, rule: str, pattern: str) -> str:
        """The JSON file a job records its run to (a declared output): ``<records>/<rule>/<pattern>.json``."""
        return str(Path(self.records) / rule / f"{pattern}.json")

    def start(self, watch_s: float | None = 5.0) -> None:
        """Create the store and the experiment (the workflow's onstart), and with ``watch_s`` import each job's record
        within that many seconds of the job writing it (:class:`RecordWatcher`), while the workflow runs."""
        init_tracking(self.uri, self.experiment, self.artifacts)
        if watch_s is not None:
            _stop_watcher(self.records)
            _WATCHERS[self.records] = RecordWatcher(self.uri, self.artifacts, self.records, watch_s)

    def finish(self, results_root: str | os.PathLike | None = None) -> None:
        """Stop the watcher, import the records written since, and print how many were imported in all; with
        ``results_root`` (a run that succeeded) also where the results are and how to browse the runs."""
        n = _stop_watcher(self.records) + import_records(self.uri, self.artifacts, self.records)
        if n:
            print(f"MLflow: imported {n} job runs into {self.uri}")
        if results_root is not None:
            hint = browse_hint(self.uri, self.experiment, self.artifacts)
            print(f"Results under {Path(results_root).resolve()}; {hint}")


class RecordWatcher:
    """A daemon thread of the workflow's process that imports the jobs' records (:func:`import_records`) every
    ``every_s`` seconds, so that a job's run is in MLflow shortly after the job ends, not only when the workflow
    does. An import that fails (a store that is briefly unreachable) is logged and tried again next time.
    ``stop()`` ends it and returns how many runs it imported."""

    def __init__(self, uri: str, artifact_root: str | os.PathLike, records_dir: str | os.PathLike, every_s: float):
        self.uri, self.artifacts, self.records, self.every_s = uri, artifact_root, records_dir, float(every_s)
        self.imported = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="hoi-mlflow-import", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.wait(self.every_s):
            try:
                self.imported += import_records(self.uri, self.artifacts, self.records)
            except Exception as e:  # never stop the workflow for its tracking
                log.warning("MLflow import of %s failed (retried later): %s", self.records, e)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.imported


_WATCHERS: dict[str, RecordWatcher] = {}


def _stop_watcher(records: str) -> int:
    watcher = _WATCHERS.pop(records, None)
    return watcher.stop() if watcher is not None else 0


class JobRun:
    """Handle on an open MLflow run: metrics, params and artifacts, all retried on SQLite lock contention."""

    def __init__(self, client, run_id: str):
        self.client, self.run_id = client, run_id

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        items = [Metric(k, v, now, step or 0) for k, v in _finite(metrics).items()]
        if items:
            _retry(lambda: self.client.log_batch(self.run_id, metrics=items), "log metrics")

    def log_params(self, params: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v[:6000]) for k, v in flatten(params).items()]
        for i in range(0, len(items), 90):
            _retry(lambda chunk=items[i : i + 90]: self.client.log_batch(self.run_id, params=chunk), "log params")

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        _retry(lambda: self.client.log_artifact(self.run_id, str(path), artifact_path), "log artifact")


class RecordedRun:
    """The same interface as :class:`JobRun`, recorded to a JSON file that :func:`import_records` turns into an
    MLflow run later. Small per-video jobs use it: importing MLflow costs ~3 s a process, more than the job."""

    def __init__(self, record: dict):
        self.record = record

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        now = int(time.time() * 1000)
        self.record["metrics"] += [[k, v, now, step or 0] for k, v in _finite(metrics).items()]

    def log_params(self, params: Mapping[str, Any]) -> None:
        self.record["params"].update(flatten(params))

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        self.record["artifacts"].append([str(Path(path).resolve()), artifact_path])


def metric_name(name: str) -> str:
    """``name`` as MLflow accepts a metric's name (alphanumerics, ``_ - . : /`` and spaces): ``+`` becomes ``plus``,
    ``%`` ``pct``, anything else not allowed ``_`` (``median_rise_at_+50cm`` -> ``median_rise_at_plus50cm``)."""
    import re

    return re.sub(r"[^\w\-. :/]", "_", str(name).replace("+", "plus").replace("%", "pct"))


def _finite(metrics: Mapping[str, float]) -> dict[str, float]:
    """The finite numbers of ``metrics``, by :func:`metric_name`."""
    import math

    out = {}
    for k, v in metrics.items():
        if v is not None and not isinstance(v, (str, bytes)) and math.isfinite(float(v)):
            out[metric_name(k)] = float(v)
    return out


def _tags(
    rule: str, params: Mapping[str, Any], category: str | None, method: str | None, extra_tags: Mapping[str, str] | None
) -> dict[str, str]:
    tags = {"rule": rule, "config_hash": config_hash(params), "code_version": code_version()}
    if category:
        tags["category"] = category
    if method:
        tags["method"] = method
    tags.update(extra_tags or {})
    return tags


@contextlib.contextmanager
def recorded_run(
    record_to: str | os.PathLike,
    experiment: str,
    rule: str,
    params: Mapping[str, Any],
    category: str | None = None,
    method: str | None = None,
    extra_tags: Mapping[str, str] | None = None,
) -> Iterator[RecordedRun]:
    """A pipeline job's MLflow run, recorded to the JSON file ``record_to`` (one of the job's declared outputs) and
    created in MLflow by :func:`import_records` when the workflow ends. The job needs no tracking store: where the
    runs go (``MLFLOW_TRACKING_URI``, ``tracking.uri``) is the importer's business, so changing it reruns nothing.
    The record ends FINISHED; if the job raises, the exception propagates and the record, marked FAILED, goes to
    ``<record>.failed.json`` instead (Snakemake deletes a failed job's outputs; that file is not one of them)."""
    tags = _tags(rule, params, category, method, extra_tags)
    record = {
        "experiment": experiment,
        "name": _run_name(rule, category, method, extra_tags),
        "tags": tags,
        "params": {},
        "metrics": [],
        "artifacts": [],
        "start": int(time.time() * 1000),
        "status": "RUNNING",
    }
    handle = RecordedRun(record)
    handle.log_params(params)

    def finish(status: str) -> None:
        record.update(status=status, end=int(time.time() * 1000))
        path = Path(record_to)
        write_json(path if status == "FINISHED" else path.with_name(path.stem + ".failed.json"), record)

    try:
        yield handle
    except BaseException:
        finish("FAILED")
        raise
    finish("FINISHED")


def _run_name(rule, category, method, extra_tags) -> str:
    return "/".join(x for x in (rule, method, category, (extra_tags or {}).get("video")) if x)


@contextlib.contextmanager
def job_run(
    uri: str,
    experiment: str,
    artifact_root: str | os.PathLike,
    rule: str,
    params: Mapping[str, Any],
    category: str | None = None,
    method: str | None = None,
    extra_tags: Mapping[str, str] | None = None,
    record_to: str | os.PathLike | None = None,
) -> Iterator[JobRun | RecordedRun]:
    """One MLflow run for a pipeline job; it ends FINISHED, or FAILED if the job raises.

    With ``record_to`` (a ``.json`` path), the run is recorded there instead (:func:`recorded_run`) and created in
    MLflow by :func:`import_records`.
    """
    if record_to is not None:
        with recorded_run(record_to, experiment, rule, params, category, method, extra_tags) as handle:
            yield handle
        return
    tags = _tags(rule, params, category, method, extra_tags)
    name = _run_name(rule, category, method, extra_tags)
    import mlflow

    exp_id = init_tracking(uri, experiment, artifact_root)
    client = mlflow.MlflowClient(uri)
    run = _retry(lambda: client.create_run(exp_id, run_name=name, tags=tags), "create run")
    handle = JobRun(client, run.info.run_id)
    try:
        handle.log_params(params)
        yield handle
    except BaseException:
        _retry(lambda: client.set_terminated(run.info.run_id, "FAILED"), "end run")
        raise
    _retry(lambda: client.set_terminated(run.info.run_id, "FINISHED"), "end run")


def import_records(uri: str, artifact_root: str | os.PathLike, records_dir: str | os.PathLike) -> int:
    """Create the MLflow runs of the JSON records under ``records_dir`` (see :func:`recorded_run`), once each.

    The records are the jobs' outputs and stay; an imported record gets a marker ``*.imported`` beside it that holds
    the record's SHA-256, so a record that a rerun job rewrote is imported again. Returns how many were imported.
    """
    paths = (
        sorted(p for p in Path(records_dir).rglob("*.json") if not p.name.startswith("."))
        if Path(records_dir).exists()
        else []
    )  # (a name starting with "." is a record being written)
    pending = []
    for path in paths:
        marker = path.with_suffix(".imported")
        try:
            text = path.read_bytes()
            digest = hashlib.sha256(text).hexdigest()
            if _imported(marker, digest):
                continue
            rec = json.loads(text)
        except (OSError, ValueError) as e:
            log.warning("skipping unreadable tracking record %s: %s", path, e)
            continue
        pending.append((int(rec.get("start", 0)), str(path), path, marker, digest, rec))
    if not pending:
        return 0
    with store_lock(uri):  # one importer at a time per store: no "database is locked", no migration race
        return _import_pending(uri, artifact_root, Path(records_dir), sorted(pending, key=lambda p: p[:2]))


def results_id(records_dir: str | os.PathLike) -> str:
    """The identity of the results root a records folder belongs to: a random id kept beside the records
    (``<records>/.results_id``, written once), so that the root's runs stay one job's runs when the root or its
    checkout moves, and two roots importing into one store never supersede each other's runs."""
    import uuid

    path = Path(records_dir) / ".results_id"
    try:
        return path.read_text().strip()
    except FileNotFoundError:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:  # importers hold the store's lock: one writes it
            Path(tmp).write_text(uuid.uuid4().hex + "\n")
        return path.read_text().strip()


def _imported(marker: Path, digest: str) -> bool:
    try:
        return marker.read_text().strip() == digest
    except FileNotFoundError:
        return False


def job_key(records_dir: str | os.PathLike, path: str | os.PathLike) -> str:
    """The job a record belongs to: its path under the records folder without ``.json`` or ``.failed.json``
    (``fit/ours/cello``), the same for a job's failed and finished records."""
    rel = Path(path).relative_to(records_dir).as_posix()
    for suffix in (".failed.json", ".json"):
        if rel.endswith(suffix):
            return rel[: -len(suffix)]
    return rel


def _quoted(value: str) -> str:
    """A value in an MLflow filter string."""
    if "'" not in value:
        return f"'{value}'"
    if '"' in value:
        raise ValueError(f"cannot quote {value!r} in an MLflow filter")
    return f'"{value}"'


def _current_runs(client, exp_id: str, results: str) -> dict[str, list[str]]:
    """``{job: [run ids]}`` of the active runs of one results root in an experiment."""
    from mlflow.entities import ViewType

    out: dict[str, list[str]] = {}
    token = None
    while True:
        page = _retry(
            lambda: client.search_runs(
                [exp_id],
                filter_string=f"tags.results = {_quoted(results)}",
                run_view_type=ViewType.ACTIVE_ONLY,
                max_results=5000,
                page_token=token,
            ),
            "search runs",
        )
        for r in page:
            if "job" in r.data.tags:
                out.setdefault(r.data.tags["job"], []).append(r.info.run_id)
        token = page.token
        if not token:
            return out


def _import_pending(uri, artifact_root, records_dir: Path, pending: list) -> int:
    """Import ``pending`` records (in time order: a job's failed run before its rerun's), superseding each job's
    earlier runs; the caller holds the store's lock."""
    import mlflow

    client = mlflow.MlflowClient(uri)
    n = 0
    experiments: dict[str, str] = {}  # name -> id: created (if missing) once per import
    current: dict[str, dict[str, list[str]]] = {}  # experiment id -> the results root's current runs by job
    results = results_id(records_dir)
    for _, _, path, marker, digest, rec in pending:
        if _imported(marker, digest):  # by another importer of these records since the scan (it held the lock)
            continue
        if rec["experiment"] not in experiments:
            experiments[rec["experiment"]] = _init_tracking(uri, rec["experiment"], artifact_root)
        exp_id = experiments[rec["experiment"]]
        if exp_id not in current:
            current[exp_id] = _current_runs(client, exp_id, results)
        job = job_key(records_dir, path)
        try:
            run_id = _import_record(client, exp_id, rec, {**rec["tags"], "job": job, "results": results})
        except Exception as e:  # one bad record must not keep the others out: it stays, unmarked, for a later try
            log.warning("tracking record %s not imported: %s", path, e)
            continue
        for old in current[exp_id].get(job, []):  # the job's earlier runs: superseded by this one
            _retry(lambda old=old: client.set_tag(old, "superseded_by", run_id), "tag superseded run")
            _retry(lambda old=old: client.delete_run(old), "delete superseded run")
        current[exp_id][job] = [run_id]
        with atomic_path(marker) as tmp:
            Path(tmp).write_text(digest + "\n")
        n += 1
    return n


def _import_record(client, exp_id: str, rec: dict, tags: dict) -> str:
    """One record as an MLflow run (deleted again if its import fails half-way); returns the run's id."""
    from mlflow.entities import Metric, Param

    run = _retry(
        lambda: client.create_run(exp_id, run_name=rec["name"], tags=tags, start_time=rec["start"]), "create run"
    )
    try:
        params = [Param(k, v[:6000]) for k, v in rec["params"].items()]
        metrics = [Metric(metric_name(k), v, ts, step) for k, v, ts, step in rec["metrics"]]
        for i in range(0, max(len(params), len(metrics)), 90):
            _retry(
                lambda: client.log_batch(run.info.run_id, metrics=metrics[i : i + 90], params=params[i : i + 90]),
                "log batch",
            )
        for art, sub in rec["artifacts"]:
            if Path(art).exists():
                _retry(lambda: client.log_artifact(run.info.run_id, art, sub), "log artifact")
        status = rec["status"] if rec["status"] in ("FINISHED", "FAILED") else "KILLED"
        _retry(lambda: client.set_terminated(run.info.run_id, status, end_time=rec.get("end")), "end run")
    except Exception:
        client.delete_run(run.info.run_id)
        raise
    return run.info.run_id
