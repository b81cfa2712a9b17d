"""The client side of :mod:`hoi.warmstart`: a job's process hands its job to the run's warm server
(:func:`hand_over`, the first call of every workflow script) and exits with the status of the child that ran it.

A job's process gets :func:`keep_freed_memory` either way: from the server, which calls it before it forks, or
from :func:`hand_over` where the job runs cold.

Stdlib only, and only the light part of it (about 10 ms to import): every job's process loads it.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import struct
import sys
from collections.abc import Iterable, Mapping
from typing import Any

#: the server's socket path, in the environment of the workflow's jobs
ENV_SOCKET = "HOI_WARM_SOCKET"
#: ``0`` turns warm start off (every job then starts its own interpreter)
ENV_SWITCH = "HOI_WARM_START"
#: set in a child's environment: its script, and any Python it starts, runs where it is
ENV_CHILD = "HOI_WARM_CHILD"

#: glibc's ``mallopt`` parameters (``malloc.h``) and the values :func:`keep_freed_memory` sets
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
HEAP_MMAP_THRESHOLD = 256 << 20  # bytes: blocks up to this size come from the heap, not a fresh mapping
HEAP_TRIM_THRESHOLD = 1 << 30  # bytes: the free memory at the heap's top that is kept before some is returned

#: the folder of the ``hoi`` package this process imports: the server serves only where it imported the same one
PACKAGE = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))

_in_child = False  # set in a forked child (hoi.warmstart._child): its script's hand_over() returns at once


# ----------------------------------------------------------------------------- wire format
def send_message(sock: socket.socket, message: Mapping[str, Any], fds: Iterable[int] = ()) -> None:
    """One length-prefixed JSON message; ``fds`` travel with its first bytes (SCM_RIGHTS)."""
    payload = json.dumps(dict(message)).encode()
    data = struct.pack("!I", len(payload)) + payload
    fds = list(fds)
    if fds:
        socket.send_fds(sock, [data], fds)
    else:
        sock.sendall(data)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the peer closed the connection")
        buf += chunk
    return buf


def recv_message(sock: socket.socket, max_fds: int = 0) -> tuple[dict, list[int]]:
    """The next message of :func:`send_message` and the file descriptors that came with it."""
    if max_fds:
        head, fds, _, _ = socket.recv_fds(sock, 4, max_fds)
        if not head:
            raise ConnectionError("the peer closed the connection")
        head += _recv_exact(sock, 4 - len(head))
    else:
        head, fds = _recv_exact(sock, 4), []
    (n,) = struct.unpack("!I", head)
    return json.loads(_recv_exact(sock, n)), list(fds)


# ----------------------------------------------------------------------------- the client
def run_in_server(script: str) -> int | None:
    """Run the job script ``script`` in the warm server, if one serves; ``None`` where it did not start there.

    Returns:
        The child's exit status (``128 + n`` for a child killed by signal ``n``), or ``None``: no server answers
        (none exported, not ready, gone, restarting), the server declined (hoi's source changed since it imported
        it, or it imported ``hoi`` from another folder than this process), warm start is off, this process is a
        warm child, or a standard stream is closed. Nothing of the job ran then, and it may run here.
    """
    path = os.environ.get(ENV_SOCKET)
    if _in_child or not path or not script or os.environ.get(ENV_SWITCH) == "0" or os.environ.get(ENV_CHILD):
        return None
    try:
        fds = [fd for fd in (0, 1, 2) if _is_open(fd)]
        if len(fds) != 3:
            return None
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.connect(path)
    except OSError:
        return None  # no server (not started, not ready, gone): run cold
    with sock:
        request = {
            "script": str(script),
            "cwd": os.getcwd(),
            "env": dict(os.environ),
            "argv": sys.argv,
            "package": PACKAGE,
        }
        try:
            send_message(sock, request, fds)
            started, _ = recv_message(sock)
        except (OSError, ConnectionError, ValueError):
            return None  # the server failed before it forked: nothing ran, run cold
        if "pid" not in started:
            return None
        child = int(started["pid"])

        def forward(signum, _frame):
            with contextlib.suppress(ProcessLookupError):
                os.kill(child, signum)

        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(sig, forward)
        try:
            ended, _ = recv_message(sock)
            code = int(ended["exit"])
        except (OSError, ConnectionError, ValueError, KeyError):
            code = 1
            sys.stderr.write("hoi.warmstart: lost the warm server while the job ran\n")
    return code if code >= 0 else 128 - code


def keep_freed_memory() -> bool:
    """Let this process's allocator keep the memory the job frees, for its next blocks, instead of returning it.

    glibc's ``malloc`` serves a block of 128 kB or more (up to 32 MB, as its threshold adapts) from a fresh
    mapping and unmaps it when freed; the next block of that size then faults every page in again, and the kernel
    zeroes each one. The fit's contact term allocates about a dozen ``(22, 256, 256)`` float64 tensors (11.5 MB)
    a step, forward and backward: 4,000-13,000 page faults a pass on this machine, about 400 with the thresholds
    raised, and 56-66 ms of CPU a pass against 41-56 ms (alternated runs). Raising the mapping threshold
    (:data:`HEAP_MMAP_THRESHOLD`) and the trim threshold (:data:`HEAP_TRIM_THRESHOLD`) keeps freed blocks in the
    heap for reuse. The arithmetic is the same: only where the memory comes from changes. The cost: a job's
    resident memory stays at its peak until it exits (the annotation job's peak 0.86 GB became 0.91 GB; the fit's
    did not change).

    Returns:
        Whether both thresholds were set (False where the C library has no glibc ``mallopt``: nothing changes).
    """
    import ctypes  # here, not at the top: a warm job's client never needs it

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (AttributeError, OSError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, HEAP_MMAP_THRESHOLD) and mallopt(_M_TRIM_THRESHOLD, HEAP_TRIM_THRESHOLD))


def hand_over(script_globals: Mapping[str, Any]) -> None:
    """Run this job in the warm server, if one serves, and exit with its status; else return (the job runs here,
    with :func:`keep_freed_memory`, as in a server's child).

    Call it first in a workflow script, with ``globals()``. It hands over only the interpreter's main script
    (``__name__`` is ``"__main__"``), the file ``sys.argv[0]`` names: the job script Snakemake wrote, which the
    server's child then runs from its top (Snakemake's preamble, that unpickles the job, included).

    Raises:
        SystemExit: with the child's exit status, when the job ran warm.
    """
    script = sys.argv[0] if sys.argv else ""
    main = script_globals.get("__name__") == "__main__" and script and os.path.isfile(script)
    code = run_in_server(os.path.abspath(script)) if main else None
    if code is None:
        if not _in_child:  # a server's child has it from the server
            keep_freed_memory()
        return
    sys.stdout.flush()
    raise SystemExit(code)


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
        return True
    except OSError:
        return False
