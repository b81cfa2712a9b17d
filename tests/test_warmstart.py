"""The warm job server (hoi.warmstart): a job handed over runs as it would cold, in a child of the server; where
no server answers, or it imported another hoi, it runs cold; signals and the client's death reach the child; the
server ends with its parent; an edit of hoi's source runs the next job cold and restarts the server, whose jobs
then see the edit; every workflow script hands over first; and a stage's outputs are the same warm and cold."""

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

#: the page faults of 10 forward and backward passes of the fit's contact term at its default size, (22, 256, 256)
#: float64 distances: about a dozen 11.5 MB tensors a pass (one process's minor faults, after two passes)
HEAP_FAULTS = textwrap.dedent(
    """
    def heap_faults():
        import resource
        import torch
        from hoi.fit.losses import contact_loss

        g = torch.Generator().manual_seed(0)
        points = [torch.randn(22, 256, 3, generator=g, dtype=torch.float64, requires_grad=True) for _ in "bo"]
        weights = [torch.rand(22, 256, generator=g, dtype=torch.float64) for _ in "bo"]
        for _ in range(2):
            contact_loss(points[0], weights[0], points[1], weights[1]).sum().backward()
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(10):
            contact_loss(points[0], weights[0], points[1], weights[1]).sum().backward()
        return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    """
)

SCRIPT = HEAP_FAULTS + textwrap.dedent(
    '''
    """A stand-in for a Snakemake job script: the job hands over first."""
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
    if os.environ.get("NUMBA"):  # a kernel compiled and run in a child, after the server started numba
        import numba
        print(numba.njit(lambda x: 2 * x)(21), flush=True)
    if os.environ.get("HEAP"):  # the page faults of blocks freed and allocated again (keep_freed_memory)
        print(heap_faults(), flush=True)
    if os.environ.get("RAISE"):
        raise RuntimeError("the job failed")
    sys.exit(int(os.environ.get("CODE", "0")))
    '''
)


@pytest.fixture
def server(tmp_path, monkeypatch):
    """A warm server for the stand-in script (no body model), stopped after the test. It serves a snapshot of hoi,
    on the jobs' PYTHONPATH as well: an edit of src/hoi while the test runs would restart it."""
    snapshot = _hoi_copy(tmp_path / "snapshot", keep_bytecode=True)
    monkeypatch.setattr(warmstart, "PACKAGE", str(snapshot / "hoi"))  # the folder WarmStart.start gives the server
    monkeypatch.setenv("PYTHONPATH", str(snapshot))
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


def test_a_child_compiles_and_runs_numba_kernels_after_the_server_started_numba(server, tmp_path):
    import json

    warm, script = server
    hot = _run(script, tmp_path, warm.socket_path, NUMBA="1")
    assert hot.returncode == 0, hot.stderr
    report, answer = hot.stdout.splitlines()
    assert json.loads(report)["ppid"] == warm._process.pid and answer == "42"  # the server preloaded numba


def test_a_job_keeps_the_memory_it_frees_warm_and_cold(server, tmp_path):
    """keep_freed_memory, set by the server before it forks and by hand_over where a job runs cold: freed blocks are
    reused without faulting their pages in again. The reference: the same blocks in a bare interpreter."""
    warm, script = server
    bare = subprocess.run(
        [sys.executable, "-c", HEAP_FAULTS + "print(heap_faults())"], capture_output=True, text=True, timeout=120
    )
    pages = 10 * 11_534_336 // 4096  # one (22, 256, 256) float64 tensor's pages, once a pass
    # glibc maps and unmaps them: the test can fail (bare measured 80,000-130,000 on a quiet machine, 25,900 under
    # a load of 3 on 2 cores, where the kernel backs the mappings with fewer faults)
    assert int(bare.stdout) > pages // 2
    for socket_path in (warm.socket_path, None):
        proc = _run(script, tmp_path, socket_path, HEAP="1")
        assert proc.returncode == 0, proc.stderr
        report, faults = proc.stdout.splitlines()
        assert int(faults) < int(bare.stdout) // 2, (socket_path, faults, bare.stdout)  # measured: 2,800-8,500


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


def test_start_exports_the_socket_and_stop_withdraws_it(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/some/where")
    monkeypatch.delenv(warmstart.ENV_SOCKET, raising=False)
    warm = warmstart.WarmStart([], None, str(tmp_path / "log"))
    warm.start(local_exec=True)
    try:
        assert os.environ[warmstart.ENV_SOCKET] == warm.socket_path
        assert os.environ["PYTHONPATH"] == "/some/where"  # the jobs' path is theirs
    finally:
        warm.stop()
    assert warmstart.ENV_SOCKET not in os.environ and warm.socket_path is None


def test_only_the_interpreters_main_script_is_handed_over(server, tmp_path, monkeypatch):
    """hand_over() where it is not the main script (a module that calls it, imported) returns: nothing runs in
    the server."""
    warm, _ = server
    monkeypatch.setenv(warmstart.ENV_SOCKET, warm.socket_path)
    assert warmstart.hand_over({"__name__": "some_module"}) is None
    assert " job " not in Path(warm.log_path).read_text()


def test_source_digests_see_every_added_edited_or_removed_file(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("A = 1\n")
    (pkg / "sub" / "b.py").write_text("B = 1\n")
    (pkg / "sub" / "__pycache__" / "b.cpython-311.py").write_text("ignored")
    (pkg / "data.yaml").write_text("not source")
    before = warmstart.source_digests(pkg)
    assert sorted(before) == ["a.py", os.path.join("sub", "b.py")]
    os.utime(pkg / "a.py")  # touched, not changed
    (pkg / "data.yaml").write_text("still not source")
    assert warmstart.changed_files(before, warmstart.source_digests(pkg)) == []
    (pkg / "a.py").write_text("A = 2\n")
    (pkg / "sub" / "b.py").unlink()
    (pkg / "c.py").write_text("")
    assert warmstart.changed_files(before, warmstart.source_digests(pkg)) == ["a.py", "c.py", "sub/b.py"]


def _hoi_copy(dest: Path, keep_bytecode: bool = False) -> Path:
    """A copy of the hoi package under ``dest`` (the folder to put on PYTHONPATH), with a module to edit; with
    ``keep_bytecode``, its compiled modules too (their sources' times are kept: still valid)."""
    import shutil

    ignore = None if keep_bytecode else shutil.ignore_patterns("__pycache__")
    shutil.copytree(Path(warmstart.client.PACKAGE), dest / "hoi", ignore=ignore)
    (dest / "hoi" / "probe_for_tests.py").write_text("VALUE = 1\n")
    return Path(os.path.realpath(dest))


PROBE = textwrap.dedent(
    '''
    """A job that prints the value of a module of hoi's (the copy's, on PYTHONPATH)."""
    import os, sys
    from hoi.warmstart import hand_over

    hand_over(globals())
    import json
    import hoi.probe_for_tests

    if os.environ.get("SLEEP"):
        open(os.environ["STARTED"], "w").close()
        import time
        time.sleep(float(os.environ["SLEEP"]))
    print(json.dumps({"ppid": os.getppid(), "value": hoi.probe_for_tests.VALUE, "hoi": hoi.__file__}), flush=True)
    sys.exit(int(os.environ.get("CODE", "0")))
    '''
)


def test_a_client_that_imports_another_hoi_runs_cold(server, tmp_path):
    import json

    warm, _ = server
    copy = _hoi_copy(tmp_path / "copy")
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    proc = _run(script, tmp_path, warm.socket_path, PYTHONPATH=str(copy))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["ppid"] != warm._process.pid and report["hoi"].startswith(str(copy))
    assert f"jobs that import hoi from {copy / 'hoi'} run cold" in Path(warm.log_path).read_text()


def test_an_edit_of_hois_source_runs_the_next_job_cold_and_restarts_the_server(tmp_path):
    """A server of a copy of hoi: a job sees the module's value warm; the module edited, the next job runs cold
    with the new value and the server re-executes itself (same process), logging the file; the job after it runs
    warm with the new value. A job that was running in the server before the restart finishes there, and its
    status reaches its client (the new server reaps it)."""
    import json

    copy = _hoi_copy(tmp_path / "copy")
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    log_path, sock = tmp_path / "server.log", tmp_path / "socket"
    env = {**os.environ, "PYTHONPATH": str(copy), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "hoi.warmstart", "--socket", str(sock), "--parent", str(os.getpid()), str(script)]
    with open(log_path, "wb") as out:
        server = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait_for(sock)

        def job(**extra):
            proc = _run(script, tmp_path, str(sock), PYTHONPATH=str(copy), **extra)
            assert proc.returncode == 0, proc.stderr + log_path.read_text()
            return json.loads(proc.stdout)

        first = job()
        assert first == {"ppid": server.pid, "value": 1, "hoi": str(copy / "hoi" / "__init__.py")}
        started = tmp_path / "started"
        running_env = {**env, warmstart.ENV_SOCKET: str(sock), "SLEEP": "4", "STARTED": str(started), "CODE": "5"}
        running = subprocess.Popen([sys.executable, str(script)], cwd=tmp_path, env=running_env, stdout=subprocess.PIPE)
        _wait_for(started)
        child = int(log_path.read_text().split(" job ")[-1].split(":")[0])  # the second job's, still running

        (copy / "hoi" / "probe_for_tests.py").write_text("VALUE = 2\n")
        second = job()
        assert second["value"] == 2 and second["ppid"] != server.pid  # cold, with the code on disk
        t0 = time.time()
        while "serving on" not in log_path.read_text().split("restarting")[-1]:
            assert time.time() - t0 < 120 and server.poll() is None, log_path.read_text()
            time.sleep(0.1)
        third = job()
        assert third["ppid"] == server.pid and third["value"] == 2  # warm again, the same process, the new code
        text = log_path.read_text()
        assert "hoi's source changed since the server started (probe_for_tests.py)" in text
        assert text.count("serving on") == 2 and f"job {child}: still running" in text

        assert running.wait(30) == 5  # started before the restart: its status still reaches its client
        assert json.loads(running.stdout.read())["value"] == 1
        assert _gone(child), "the restarted server did not reap the child of the one before it"
    finally:
        server.terminate()
        server.wait(10)
