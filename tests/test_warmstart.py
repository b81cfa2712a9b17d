"""The warm job server (hoi.warmstart): a job handed over runs as it would cold, in a child of the server; where
no server answers it runs cold; signals and the client's death reach the child; the server ends with its parent;
every workflow script hands over first; and a stage's outputs are the same warm and cold."""

import ast
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from dag import ROOT, snakemake, write_config

from hoi import warmstart

SCRIPT = textwrap.dedent(
    '''
    """A stand-in for a Snakemake job script: the preamble sets __real_file__, then the job hands over."""
    __real_file__ = __file__
    import os, sys
    from hoi.warmstart import hand_over

    hand_over(globals())
    import json

    report = {"pid": os.getpid(), "ppid": os.getppid(), "cwd": os.getcwd(), "mark": os.environ.get("MARK"),
              "argv": sys.argv[1:], "torch_threads": None}
    if "torch" in sys.modules:
        report["torch_threads"] = sys.modules["torch"].get_num_threads()
    print(json.dumps(report), flush=True)
    print("to stderr", file=sys.stderr, flush=True)
    if os.environ.get("SLEEP"):
        open(os.environ["STARTED"], "w").close()
        import time
        time.sleep(float(os.environ["SLEEP"]))
    if os.environ.get("RAISE"):
        raise RuntimeError("the job failed")
    sys.exit(int(os.environ.get("CODE", "0")))
    '''
)


@pytest.fixture
def server(tmp_path):
    """A warm server for the stand-in script (no body model), stopped after the test."""
    script = tmp_path / "job.py"
    script.write_text(SCRIPT)
    warm = warmstart.WarmStart([str(script)], None, str(tmp_path / "server.log"))
    saved = os.environ.get(warmstart.ENV_SOCKET)
    warm.start(local_exec=True, wait_s=60)
    assert warm.ready(), (tmp_path / "server.log").read_text()
    yield warm, script
    warm.stop()
    if saved is not None:
        os.environ[warmstart.ENV_SOCKET] = saved


def _run(script, tmp_path, socket_path, **env):
    full = {**os.environ, "MARK": "m", "OMP_NUM_THREADS": "1", **env}
    full.pop(warmstart.ENV_SOCKET, None)
    if socket_path:
        full[warmstart.ENV_SOCKET] = socket_path
    return subprocess.run(
        [sys.executable, str(script), "a", "b"], cwd=tmp_path, env=full, capture_output=True, text=True, timeout=120
    )


def test_a_job_handed_over_runs_in_a_child_of_the_server_as_it_would_cold(server, tmp_path):
    import json

    warm, script = server
    cold = _run(script, tmp_path, None)
    hot = _run(script, tmp_path, warm.socket_path, OMP_NUM_THREADS="2")
    assert cold.returncode == hot.returncode == 0, hot.stderr
    c, h = json.loads(cold.stdout), json.loads(hot.stdout)
    assert h["ppid"] == warm._process.pid and c["ppid"] != warm._process.pid  # forked by the server
    assert h["cwd"] == c["cwd"] == str(tmp_path) and h["mark"] == c["mark"] == "m" and h["argv"] == ["a", "b"]
    assert h["torch_threads"] == 2  # as a fresh interpreter with OMP_NUM_THREADS=2; the server's is 1
    assert hot.stderr == cold.stderr == "to stderr\n"  # the job's stderr is the client's, nothing else printed


def test_exit_statuses_and_errors_reach_the_client(server, tmp_path):
    warm, script = server
    assert _run(script, tmp_path, warm.socket_path, CODE="3").returncode == 3
    failed = _run(script, tmp_path, warm.socket_path, RAISE="1")
    assert failed.returncode == 1
    assert "RuntimeError: the job failed" in failed.stderr and "Traceback" in failed.stderr


def test_without_a_server_the_job_runs_cold(tmp_path):
    import json

    script = tmp_path / "job.py"
    script.write_text(SCRIPT)
    for path in (str(tmp_path / "no-such-socket"), None):
        proc = _run(script, tmp_path, path, CODE="4")
        assert proc.returncode == 4 and json.loads(proc.stdout)["ppid"] != 1
    off = _run(script, tmp_path, str(tmp_path / "no-such-socket"), **{warmstart.ENV_SWITCH: "0"})
    assert off.returncode == 0


def _wait_for(path, timeout=60):
    t0 = time.time()
    while not Path(path).exists():
        assert time.time() - t0 < timeout, f"{path} never appeared"
        time.sleep(0.05)


def _child_pid(log_path, script, timeout=60):
    t0 = time.time()
    while True:
        for line in Path(log_path).read_text().splitlines():
            if line.endswith(str(script)) and " job " in line:
                return int(line.split(" job ")[1].split(":")[0])
        assert time.time() - t0 < timeout
        time.sleep(0.05)


def _gone(pid, timeout=10):
    t0 = time.time()
    while time.time() - t0 < timeout:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_signal_to_the_client_ends_the_child(server, tmp_path, sig):
    """SIGTERM is forwarded (the client exits 128 + 15); after SIGKILL of the client the child kills itself."""
    warm, script = server
    started = tmp_path / "started"
    env = {**os.environ, warmstart.ENV_SOCKET: warm.socket_path, "SLEEP": "60", "STARTED": str(started)}
    client = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.DEVNULL)
    _wait_for(started)
    child = _child_pid(warm.log_path, script)
    client.send_signal(sig)
    assert client.wait(30) == (128 + signal.SIGTERM if sig == signal.SIGTERM else -signal.SIGKILL)
    assert _gone(child), "the child outlived its client"


def test_the_server_ends_when_its_parent_is_gone(tmp_path):
    parent = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    sock = tmp_path / "s"
    server = subprocess.Popen(
        [sys.executable, "-m", "hoi.warmstart", "--socket", str(sock), "--parent", str(parent.pid)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _wait_for(sock)  # serving
    parent.kill()
    parent.wait()
    assert server.wait(30) == 0 and not sock.exists()


def test_start_is_a_no_op_off_the_local_machine_or_when_switched_off(tmp_path, monkeypatch):
    warm = warmstart.WarmStart([], None, str(tmp_path / "log"))
    warm.start(local_exec=False)
    assert warm._process is None and warm.socket_path is None
    monkeypatch.setenv(warmstart.ENV_SWITCH, "0")
    warm.start(local_exec=True)
    assert warm._process is None
    warm.stop()  # stopping what never started is fine


def test_script_imports_lists_every_import_once_in_order(tmp_path):
    p = tmp_path / "s.py"
    p.write_text("import os, json\nfrom hoi.tables import x\nwith a:\n    import torch\nfrom . import rel\nimport os\n")
    assert warmstart.script_imports([p]) == ["os", "json", "hoi.tables", "torch"]


def test_the_server_preloads_what_the_workflow_scripts_import():
    """Each workflow script's imports are in the server's preload list, and the first statement after the
    docstring hands the job over (before the job's own imports, which are then the server's)."""
    scripts = sorted((ROOT / "workflow/scripts").glob("*.py"))
    modules = set(warmstart.script_imports(scripts))
    assert {"hoi.fit", "hoi.synth.world", "hoi.body", "torch"} <= modules
    for path in scripts:
        body = ast.parse(path.read_text()).body
        first, second = body[1], body[2]  # body[0] is the docstring
        assert isinstance(first, ast.ImportFrom) and first.module == "hoi.warmstart", path.name
        assert ast.unparse(second) == "hand_over(globals())", path.name


@pytest.mark.slow
def test_a_world_job_writes_the_same_tables_warm_and_cold(tmp_path):
    """The tiny world's first category rendered by the workflow warm (the server's log lists the job) and cold
    (HOI_WARM_START=0): the same truth and detections tables."""
    import yaml

    cat = yaml.safe_load((ROOT / "config/test.yaml").read_text())["categories"][0]
    out = {}
    for mode in ("warm", "cold"):
        results = tmp_path / mode
        cfg = write_config(tmp_path / f"{mode}.yaml", results)
        env = {**os.environ, warmstart.ENV_SWITCH: "1" if mode == "warm" else "0"}
        env.pop(warmstart.ENV_SOCKET, None)
        snakemake("--", str(results / f"world/{cat}/manifest.csv"), config_file=cfg, env=env)
        tables = ("train.truth", "test.detections")
        out[mode] = {t: pd.read_parquet(results / f"world/{cat}/{t}.parquet") for t in tables}
        log = results / "logs/warm_start.log"
        assert log.exists() == (mode == "warm")
    assert "world.py" in (tmp_path / "warm/logs/warm_start.log").read_text()  # the job ran warm
    for t, table in out["warm"].items():
        pd.testing.assert_frame_equal(table, out["cold"][t], check_exact=True)


def test_a_job_outlives_a_server_killed_while_it_runs_and_reports_its_status(server, tmp_path):
    warm, script = server
    started = tmp_path / "started"
    env = {**os.environ, warmstart.ENV_SOCKET: warm.socket_path, "SLEEP": "2", "STARTED": str(started), "CODE": "5"}
    client = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.DEVNULL)
    _wait_for(started)
    warm._process.kill()
    assert client.wait(30) == 5  # the child's own status message


def test_a_child_takes_the_thread_counts_of_a_cold_job_and_more_threads_rebuild_the_body(monkeypatch):
    import threadpoolctl
    import torch

    import hoi.body

    cleared, blas = [], []
    monkeypatch.setattr(hoi.body._build, "cache_clear", lambda: cleared.append(True))
    monkeypatch.setattr(threadpoolctl, "threadpool_limits", lambda n, user_api: blas.append((n, user_api)))
    before = torch.get_num_threads()
    try:
        warmstart._threads_as_cold("1")
        assert torch.get_num_threads() == 1 and cleared == []  # the server's own count: its body is the job's
        warmstart._threads_as_cold("2")
        assert torch.get_num_threads() == 2 and cleared == [True] and blas == [(2, "blas")]
        warmstart._threads_as_cold("")  # not set: nothing changes
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
