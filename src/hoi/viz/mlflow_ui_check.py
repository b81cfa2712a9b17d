"""Check the MLflow UI the way a user first sees it: ``mlflow server`` on the run's store, the experiment's page
rendered by headless Chromium, with a screenshot.

``python -m hoi.viz.mlflow_ui_check --store sqlite:///results/mlflow.db --experiment hoi --screenshot ui.png``
fails unless the page shows the experiment's runs (some of their names) and not MLflow 3's GenAI page ("Send your
first trace"). MLflow 3 opens an experiment in its GenAI view unless its workflow type is "model training": the
stage runs tag the experiment ``mlflow.experimentKind = custom_model_development``, and the link the workflow
prints (:func:`hoi.tracking.experiment_url`) asks for the model-training view, which MLflow 3.18 takes from the URL
alone.
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Sequence
from pathlib import Path

from hoi.tracking import experiment_url
from hoi.viz.report_check import ReportError, render_dom, visible_text

GENAI_PAGE = "Send your first trace"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(url: str, proc: subprocess.Popen, timeout_s: float) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc.poll() is not None:
            raise ReportError(f"mlflow server exited ({proc.returncode}): {proc.stderr.read()[-800:]}")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise ReportError(f"mlflow server did not answer at {url} within {timeout_s:.0f} s")


def check_mlflow_ui(
    store: str,
    experiment: str,
    screenshot: str | Path | None = None,
    browser: str | None = None,
    timeout_s: float = 120.0,
) -> str:
    """Serve ``store`` with ``mlflow server``, open the experiment's page as the workflow links it, and fail
    (:class:`ReportError`) unless it shows at least one of the experiment's run names and not the GenAI page.
    Returns the page's visible text."""
    import mlflow

    client = mlflow.MlflowClient(store)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        raise ReportError(f"{store}: no experiment {experiment!r}")
    names = [r.info.run_name for r in client.search_runs([exp.experiment_id], max_results=50) if r.info.run_name]
    if not names:
        raise ReportError(f"{store}: experiment {experiment!r} has no runs to show")
    port = _free_port()
    cmd = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", store]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        base = f"http://127.0.0.1:{port}"
        _wait_for(base + "/", proc, timeout_s)
        url = experiment_url(base, exp.experiment_id)
        text = visible_text(render_dom(url, browser, budget_ms=20000, screenshot=screenshot))
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
    if GENAI_PAGE in text:
        raise ReportError(f"{url}: the UI shows MLflow's GenAI page ({GENAI_PAGE!r}), not the runs")
    if not any(n in text for n in names):
        raise ReportError(f"{url}: none of the experiment's run names is on the page (it shows: {text[:300]!r})")
    return text


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, help="the tracking URI (e.g. sqlite:///results/mlflow.db)")
    ap.add_argument("--experiment", default="hoi")
    ap.add_argument("--screenshot", default=None, help="write a PNG of the page here")
    ap.add_argument("--browser", default=None, help="the Chromium executable (default: found on PATH)")
    args = ap.parse_args(argv)
    try:
        check_mlflow_ui(args.store, args.experiment, args.screenshot, args.browser)
    except ReportError as e:
        print(f"MLflow UI check failed: {e}", file=sys.stderr)
        return 1
    print(
        f"MLflow UI: experiment {args.experiment!r} opens on its runs"
        + (f"; {args.screenshot}" if args.screenshot else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
