"""Warm start: the workflow's Python jobs run in processes forked from one that has already imported what they
import (torch, Anny, hoi's stages) and built the body model, instead of each paying for a fresh interpreter.

On this 2-core machine a cold job spends 3-8 s before its first line of work (``make bench-stages``): torch's
import (1.1-2.5 s), Anny's (about 1 s), hoi's and the data libraries' (0.5 s) and the body model's build from its
cache (1.7 s). A frames job (which imports no torch cold) takes 0.27 s warm, its work included, against 0.66 s
cold, and 0.49 s against 1.02 s with the machine loaded (interleaved runs of one job's script); a job that runs a
numba kernel no longer pays numba's own start (about 1 s, :func:`_start_numba`).

How it works (local execution on Linux only; a cluster job, a dry run, another OS or ``HOI_WARM_START=0`` runs
every job cold):

- The workflow's ``onstart`` calls :meth:`WarmStart.start`: a **server** (``python -m hoi.warmstart``, its own
  session, so a terminal's Ctrl-C reaches Snakemake and not it) records a digest of hoi's source
  (:func:`source_digests`), imports every module the workflow scripts import (read from the scripts with
  :mod:`ast`), builds the body model when the config's body is Anny and its asset cache is filled, and listens on
  a Unix socket, exported as ``HOI_WARM_SOCKET`` to the jobs. ``onsuccess`` and ``onerror`` stop it; it also
  exits when the Snakemake process that started it is gone.
- Every workflow script begins with :func:`hand_over` (after Snakemake's preamble, which unpickles the job). Where
  a server answers, the script's process (the **client**) passes its standard streams (the file descriptors, over
  the socket), working directory, environment and arguments to it; the server forks a **child**, which takes them
  over and runs the same script file from its top, where :func:`hand_over` now returns at once. The client waits,
  forwards SIGTERM, SIGINT and SIGHUP to the child, and exits with the child's status (``128 + n`` for a child
  killed by signal ``n``). Where no server answers (none started, not ready yet, restarting, gone) or it declines,
  the job runs cold in its own process: nothing is lost but time.
- **A code change restarts the server.** On each request it hashes hoi's source again (every ``*.py`` under the
  ``hoi`` package it imported, by content: 5 ms). Where that differs from the digest it recorded when it started,
  it declines the job, which runs cold with the code on disk, logs the files that changed and re-executes itself
  (:func:`_restart`: the same process id and socket path; jobs still running in its children finish and are
  reaped by the new server), which imports the new code: jobs are warm again once it listens (as long after as
  its first start took).
  It also declines a client that imports ``hoi`` from another folder than it did. Only hoi's own source is
  watched: a package installed during a run reaches warm jobs at the next ``onstart``.
- The child sets torch's and BLAS's thread counts from ``OMP_NUM_THREADS`` as a fresh interpreter does (Snakemake
  sets it to the job's threads; a job of more than one thread rebuilds the body model too), so a job computes what
  it computes cold: a world job's tables are byte for byte the same warm and cold (``tests/test_warmstart.py``).
- The child ends as an interpreter does, with its exit handlers (``atexit``'s and the live ``weakref``
  finalizers, the preloaded modules' included: torch's undo its operator registrations, 60-130 ms, as in a cold
  job that imports torch), then leaves with ``os._exit``. It runs the handlers with ``atexit._run_exitfuncs``,
  CPython's own, the only private function this module uses: the public way out, the interpreter's full
  teardown, costs a forked child 1.2-2 s (it touches every page it shares with the server).

The server never runs a torch operation on more than one thread and never initialises CUDA: forking a process with
an OpenMP pool or a CUDA context breaks the child. On a machine where CUDA is available the server exits without
serving (a GPU job's work outweighs its start-up).

Stdlib only at import: the workflow imports this module when it parses the rules; the client's side is
:mod:`hoi.warmstart.client`.
"""

from __future__ import annotations

import argparse
import ast
import atexit
import contextlib
import hashlib
import importlib
import logging
import os
import runpy
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hoi.warmstart import client as warm_client
from hoi.warmstart.client import ENV_CHILD, ENV_SOCKET, ENV_SWITCH, PACKAGE, hand_over, recv_message, send_message

__all__ = ["ENV_CHILD", "ENV_SOCKET", "ENV_SWITCH", "PACKAGE", "WarmStart", "hand_over", "serve", "source_digests"]

#: what Snakemake's script preamble imports to unpickle the job, and torch (the largest import of all)
BASE_MODULES = ("snakemake.iocontainers", "snakemake.logging", "torch")

log = logging.getLogger(__name__)

_DIR_PREFIX = "hoi-warm-"  # the folder of a server's socket (WarmStart.start)


# ----------------------------------------------------------------------------- the server
def script_imports(scripts: Iterable[str | os.PathLike]) -> list[str]:
    """The modules the given Python scripts import, at their top or inside a block, in first-seen order."""
    seen: dict[str, None] = {}
    for path in scripts:
        tree = ast.parse(Path(path).read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                seen.update((a.name, None) for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                seen[node.module] = None
    return list(seen)


def preload(modules: Iterable[str]) -> dict[str, str]:
    """Import ``modules``; returns ``{module: error}`` for those that fail (a child then imports them itself)."""
    failed = {}
    for name in modules:
        try:
            importlib.import_module(name)
        except Exception as e:  # noqa: BLE001 - a module a job may never need must not stop the server
            failed[name] = f"{type(e).__name__}: {e}"
    return failed


def source_digests(package: str | os.PathLike = PACKAGE) -> dict[str, str]:
    """``{path relative to package: sha256 of its bytes}`` for every ``*.py`` under ``package`` (hoi's folder).

    About 5 ms for hoi's 150 files (1.3 MB) on this machine; the server calls it on every request."""
    digests = {}
    for folder, dirs, files in os.walk(package):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                with contextlib.suppress(OSError), open(path, "rb") as f:  # one being replaced: gone, or new
                    digests[os.path.relpath(path, package)] = hashlib.sha256(f.read()).hexdigest()
    return digests


def changed_files(before: Mapping[str, str], now: Mapping[str, str]) -> list[str]:
    """The files added, removed or edited between two :func:`source_digests`."""
    return sorted(p for p in before.keys() | now.keys() if before.get(p) != now.get(p))


_lock = threading.Lock()  # guards _running
_running: dict[int, socket.socket] = {}  # the server's children (pid) and their clients' connections


def _child(conn: socket.socket, listener: socket.socket, request: dict, fds: list[int]) -> None:
    """In the forked child: take over the client's streams, directory and environment, run the script, exit."""
    warm_client._in_child = True
    code = 1
    try:
        listener.close()
        for other in list(_running.values()):  # other jobs' connections are theirs
            if other is not conn:
                other.close()
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        for target, fd in zip((0, 1, 2), fds):
            os.dup2(fd, target)
            os.close(fd)
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        os.environ[ENV_CHILD] = "1"
        sys.argv = list(request["argv"])
        _threads_as_cold(os.environ.get("OMP_NUM_THREADS", ""))
        # the client gone (killed): the job must not outlive it
        threading.Thread(target=_die_with, args=(conn,), daemon=True).start()
        try:
            runpy.run_path(request["script"], run_name="__main__")
            code = 0
        except SystemExit as e:
            if e.code is None or isinstance(e.code, int):
                code = e.code or 0
            else:
                sys.stderr.write(f"{e.code}\n")
                code = 1
        except BaseException:  # noqa: BLE001 - reported as a cold interpreter reports it
            traceback.print_exc()
            code = 1
        atexit._run_exitfuncs()  # CPython's: the exit handlers, as the interpreter runs them (module docstring)
        logging.shutdown()
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        with contextlib.suppress(Exception):  # the status from the child itself: it arrives even without the server
            send_message(conn, {"exit": code})
        os._exit(code)


def _threads_as_cold(omp_num_threads: str) -> None:
    """In a child: the thread counts a fresh interpreter would take from ``OMP_NUM_THREADS`` (Snakemake sets it to
    the job's threads). The server ran on one thread; a job of more threads also rebuilds the body model, as the
    body's rest pose would be computed on that many threads cold."""
    if not omp_num_threads.isdigit():
        return
    n = max(1, int(omp_num_threads))
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)
    if n == 1:
        return
    with contextlib.suppress(ImportError):
        import threadpoolctl  # present with scikit-learn; without it BLAS keeps one thread

        threadpoolctl.threadpool_limits(n, user_api="blas")
    body = sys.modules.get("hoi.body")
    if body is not None:
        body._build.cache_clear()


def _one_more(x):
    return x + 1


def _start_numba() -> None:
    """Compile one trivial function with numba, where the preload imported it: numba's first compilation or cache
    load in a process sets up its typing and code generation (about 1 s on this machine), which every child that
    runs a kernel (the renderer's z-buffer, the object pose's searches, the KNN's) then inherits; a child's first
    call of a cached kernel costs 10-25 ms instead (measured on forked children). It starts no threads: only a
    ``parallel=True`` kernel starts numba's thread pool, in the child that calls it."""
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.njit(_one_more)(1)


def _die_with(conn: socket.socket) -> None:
    with contextlib.suppress(OSError):
        while conn.recv(1):
            pass
    os.kill(os.getpid(), signal.SIGKILL)


def _reap(pid: int, conn: socket.socket) -> None:
    """In the server: wait for a child and send the client its exit status (which counts where the child could not
    send its own: killed by a signal)."""
    try:
        _, status = os.waitpid(pid, 0)
        code = os.waitstatus_to_exitcode(status)
    except ChildProcessError:  # reaped by the server before it restarted: the child sent its own status
        code = None
    with _lock:
        _running.pop(pid, None)
    with conn, contextlib.suppress(OSError):
        if code is not None:
            send_message(conn, {"exit": code})


def _decline(conn: socket.socket, reason: str) -> None:
    with conn, contextlib.suppress(OSError):
        send_message(conn, {"cold": reason})


class _Server:
    """The state of a serving server: its socket, the source digest it started with, and how to start it again."""

    def __init__(self, listener: socket.socket, digests: dict[str, str], argv: list[str], env: dict[str, str]):
        self.listener, self.digests, self.argv, self.env = listener, digests, argv, env
        self.other_packages: set[str] = set()

    def serve_one(self, conn: socket.socket) -> bool:
        """Answer one connection; False where hoi's source changed (the server must restart)."""
        try:
            conn.settimeout(10.0)  # a client that stalls mid-request must not hold up the others' jobs
            request, fds = recv_message(conn, max_fds=3)
            conn.settimeout(None)
            if len(fds) != 3 or not {"script", "cwd", "env", "argv"} <= request.keys():
                for fd in fds:
                    os.close(fd)
                raise ValueError(f"a malformed request ({len(fds)} descriptors, keys {sorted(request)})")
        except ConnectionError:  # closed without a request: WarmStart.ready()'s probe
            conn.close()
            return True
        except (OSError, ValueError) as e:
            log.warning("refused a request: %s", e)
            conn.close()
            return True
        declined = self.check(request.get("package"))
        if declined is not None:
            for fd in fds:
                os.close(fd)
            _decline(conn, declined)
            return declined != "changed"
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(conn, self.listener, request, fds)
        with _lock:
            _running[pid] = conn
        for fd in fds:
            os.close(fd)
        try:
            send_message(conn, {"pid": pid})
        except OSError:
            os.kill(pid, signal.SIGKILL)
        log.info("job %d: %s", pid, request["script"])
        threading.Thread(target=_reap, args=(pid, conn), daemon=True).start()
        return True

    def check(self, package: str | None) -> str | None:
        """Why a client's job must run cold (``"changed"``: hoi's source changed), or None: it may run here."""
        if package != PACKAGE:
            if package not in self.other_packages:
                self.other_packages.add(package)
                log.warning("jobs that import hoi from %s run cold: this server imported %s", package, PACKAGE)
            return "another hoi"
        changed = changed_files(self.digests, source_digests())
        if changed:
            shown = ", ".join(changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5 else "")
            log.info("hoi's source changed since the server started (%s): the job runs cold; restarting", shown)
            return "changed"
        return None


def _restart(server: _Server) -> None:
    """Re-execute the server (same process, same arguments and environment as it started with) to import hoi's
    new source. The socket goes first (jobs run cold until the new server listens); the running children's
    connections pass to the new server (``--adopt PID:FD``), which reaps them and sends their clients' statuses."""
    server.listener.close()
    with contextlib.suppress(OSError):
        os.unlink(server.argv[server.argv.index("--socket") + 1])
    with _lock:  # no reaper changes _running from here on: the process is replaced below
        adopt = []
        for pid, conn in _running.items():
            os.set_inheritable(conn.fileno(), True)
            adopt += ["--adopt", f"{pid}:{conn.fileno()}"]
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, *server.argv, *adopt], server.env)


def _adopt(children: Iterable[str]) -> None:
    """In a restarted server: reap the children of the server before it (``PID:FD``, see :func:`_restart`)."""
    for item in children:
        pid, fd = (int(x) for x in item.split(":"))
        conn = socket.socket(fileno=fd)
        os.set_inheritable(fd, False)
        with _lock:
            _running[pid] = conn
        threading.Thread(target=_reap, args=(pid, conn), daemon=True).start()
        log.info("job %d: still running, started by the server before its restart", pid)


def serve(
    socket_path: str,
    scripts: Iterable[str],
    anny_cache: str | None,
    parent: int,
    argv: list[str] | None = None,
    adopt: Iterable[str] = (),
) -> int:
    """The server's main loop (``python -m hoi.warmstart``): preload, then fork a child per request.

    Args:
        socket_path: where to listen; created when the server is ready, removed when it exits.
        scripts: the workflow scripts whose imports to preload.
        anny_cache: build the Anny body with this asset cache (``""``: the default) when the cache is filled;
            ``None``: no body model (the config's is not Anny).
        parent: the Snakemake process; the server exits when it is gone.
        argv: the arguments after the interpreter's that start this server again (:func:`server_command`); by
            default from the others.
        adopt: a restarted server's children from before (:func:`_restart`).
    Returns:
        The exit status (0; 3 where it refused to serve).
    """
    t0 = time.perf_counter()
    scripts = list(scripts)
    if argv is None:
        argv = server_command(socket_path, parent, anny_cache, scripts)[1:]
    env = dict(os.environ)  # before the preload: what a restart starts with
    _adopt(adopt)
    digests = source_digests()  # before the imports: a file edited while they run counts as changed
    modules = list(BASE_MODULES) + [m for m in script_imports(scripts) if m not in BASE_MODULES]
    import torch  # the server's own work: the module stays stdlib-only for the client

    if torch.cuda.is_available():
        log.info("CUDA is available: not serving (a forked child cannot use a CUDA context)")
        return 3
    torch.set_num_threads(1)  # no OpenMP pool before a fork
    failed = preload(modules)
    for name, err in failed.items():
        log.warning("not preloaded: %s (%s)", name, err)
    if anny_cache is not None:
        from hoi.body import build_body_model
        from hoi.body.anny_body import default_cache_dir

        cache = Path(anny_cache) if anny_cache else default_cache_dir()
        if cache.is_dir() and any(cache.iterdir()):
            build_body_model("anny", None, anny_cache or None)
        else:
            log.info("Anny's cache %s is empty: the first job builds it", cache)
    _start_numba()
    warm_client.keep_freed_memory()  # the children inherit the allocator's thresholds
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(socket_path)
    listener.listen(64)

    def stop(*_):
        with contextlib.suppress(OSError):
            os.unlink(socket_path)
            if os.path.basename(os.path.dirname(socket_path)).startswith(_DIR_PREFIX):
                os.rmdir(os.path.dirname(socket_path))  # WarmStart's own folder
        os._exit(0)

    signal.signal(signal.SIGTERM, stop)
    threading.Thread(target=_watch_parent, args=(parent, stop), daemon=True).start()
    server = _Server(listener, digests, argv, env)
    log.info(
        "serving on %s after %.1f s (%d modules, hoi from %s, %d source files)",
        socket_path,
        time.perf_counter() - t0,
        len(modules),
        PACKAGE,
        len(digests),
    )
    while True:
        conn, _ = listener.accept()
        if not server.serve_one(conn):
            _restart(server)


def _watch_parent(parent: int, stop) -> None:
    while True:
        time.sleep(1.0)
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            stop()


def server_command(socket_path: str, parent: int, anny_cache: str | None, scripts: Iterable[str]) -> list[str]:
    """The command that starts a server (:func:`serve`)."""
    cmd = [sys.executable, "-m", "hoi.warmstart", "--socket", socket_path, "--parent", str(parent)]
    if anny_cache is not None:
        cmd += ["--anny-cache", anny_cache]
    return cmd + [str(s) for s in scripts]


# ----------------------------------------------------------------------------- the workflow's handle
@dataclass
class WarmStart:
    """The workflow's handle on its warm server (:func:`serve`): started by ``onstart``, stopped when it ends.

    Attributes:
        scripts: the workflow scripts (their imports are preloaded).
        anny_cache: the body model to build (see :func:`serve`).
        log_path: the server's log.
    """

    scripts: list[str]
    anny_cache: str | None
    log_path: str
    _process: subprocess.Popen | None = field(default=None, repr=False)
    _dir: str | None = field(default=None, repr=False)

    @classmethod
    def of_workflow(
        cls, scripts_dir: str | os.PathLike, body: Mapping[str, Any], log_path: str | os.PathLike
    ) -> WarmStart:
        """From the workflow's scripts folder, the config's ``body`` section and where the server logs."""
        anny = (body.get("cache_dir") or "") if body.get("kind") == "anny" else None
        return cls(sorted(str(p) for p in Path(scripts_dir).glob("*.py")), anny, str(log_path))

    @property
    def socket_path(self) -> str | None:
        return None if self._dir is None else os.path.join(self._dir, "socket")

    def start(self, local_exec: bool = True, wait_s: float = 0.0) -> None:
        """Start the server and export its socket to the jobs, where the jobs run on this machine (Snakemake's
        ``workflow.local_exec``) and ``HOI_WARM_START`` is not ``0``; with ``wait_s``, wait up to that long for it
        to be ready (jobs started before then run cold)."""
        if not local_exec or os.environ.get(ENV_SWITCH, "1") == "0" or self._process is not None:
            return
        if not sys.platform.startswith("linux"):  # fork after importing torch is Linux's; elsewhere jobs run cold
            return
        self._dir = tempfile.mkdtemp(prefix=_DIR_PREFIX)
        Path(self.log_path).parent.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, **{v: "1" for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}}
        env.pop(ENV_SOCKET, None)
        package_root = os.path.dirname(PACKAGE)  # this hoi, also where it is not pip-installed
        env["PYTHONPATH"] = os.pathsep.join([package_root] + [p for p in [env.get("PYTHONPATH")] if p])
        cmd = server_command(self.socket_path, os.getpid(), self.anny_cache, self.scripts)
        with open(self.log_path, "ab") as out:
            self._process = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )
        os.environ[ENV_SOCKET] = self.socket_path
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and not self.ready():
            if self._process.poll() is not None:
                break
            time.sleep(0.1)

    def ready(self) -> bool:
        """Whether the server accepts jobs now."""
        path = self.socket_path
        if path is None or not os.path.exists(path):
            return False
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            try:
                s.connect(path)
            except OSError:
                return False
        return True

    def stop(self) -> None:
        """Stop the server (the jobs have ended) and stop exporting its socket."""
        if os.environ.get(ENV_SOCKET) == self.socket_path:
            os.environ.pop(ENV_SOCKET, None)
        if self._process is not None:
            if self._process.poll() is None:
                self._process.terminate()
                try:
                    self._process.wait(5)
                except subprocess.TimeoutExpired:
                    self._process.kill()
                    self._process.wait()
            self._process = None
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hoi.warmstart", description="The workflow's warm job server.")
    ap.add_argument("--socket", required=True)
    ap.add_argument("--parent", type=int, required=True, help="exit when this process is gone")
    ap.add_argument("--anny-cache", default=None, help="build the Anny body with this cache ('': the default)")
    ap.add_argument("--adopt", action="append", default=[], help="PID:FD, a child of the server before a restart")
    ap.add_argument("scripts", nargs="*", help="workflow scripts whose imports to preload")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s hoi.warmstart: %(message)s")
    return serve(a.socket, a.scripts, a.anny_cache, a.parent, adopt=a.adopt)
