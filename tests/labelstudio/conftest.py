"""The real Label Studio server of ``make test-labelstudio``: started once for the session from the executable at
``$HOI_LABEL_STUDIO`` (``.venv-ls/bin/label-studio``, the environment built from ``labelstudio.lock``), offline and
bound to 127.0.0.1 on a free port, with a fresh data folder, one user with a legacy API token, and local file
serving from a folder holding two small PNG frames. Stopped at the end by its process group (SIGTERM, SIGKILL
after a grace period). Without ``HOI_LABEL_STUDIO`` the tests here are skipped (test_server.py)."""

import os
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

#: seconds for a fresh server to apply its migrations and answer /health (about 45 s on a 2-core machine)
START_TIMEOUT = 180
STOP_GRACE = 15


@dataclass(frozen=True)
class Server:
    url: str
    token: str
    username: str
    files_root: Path  #: LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT
    frames: Path  #: a sub-folder of it with the PNG frames (a Local Files storage must be a sub-folder)
    sizes: dict  #: PNG name -> (width, height)
    log: Path


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tail(path: Path, n: int = 4000) -> str:
    try:
        return path.read_text(errors="replace")[-n:]
    except OSError as e:
        return f"(no log: {e})"


def _write_frames(frames: Path) -> dict:
    import cv2

    frames.mkdir(parents=True)
    sizes = {"frame_a.png": (64, 48), "frame_b.png": (80, 60)}
    for i, (name, (w, h)) in enumerate(sizes.items()):
        img = np.zeros((h, w, 3), np.uint8)
        img[..., i] = 200
        cv2.circle(img, (w // 2, h // 2), min(w, h) // 4, (255, 255, 255), -1)
        assert cv2.imwrite(str(frames / name), img)
    return sizes


@pytest.fixture(scope="session")
def label_studio(tmp_path_factory):
    exe = os.environ.get("HOI_LABEL_STUDIO")
    if not exe:
        pytest.skip("a real Label Studio server test: make test-labelstudio (HOI_LABEL_STUDIO)")
    if not os.access(exe, os.X_OK):
        pytest.fail(f"HOI_LABEL_STUDIO={exe} is not an executable (build it: make test-labelstudio)")
    from hoi.review.labelstudio import LabelStudioClient

    tmp = tmp_path_factory.mktemp("labelstudio")
    files_root = tmp / "files"
    frames = files_root / "frames"
    sizes = _write_frames(frames)
    (tmp / "home").mkdir()
    port = _free_port()
    username, password, token = "reviewer@example.com", "review-pass-123", "hoi-test-token-0123456789"
    # A minimal environment: Label Studio reads many plain names too (HOST, PORT, USERNAME, PASSWORD, DEBUG, CI,
    # LOG_LEVEL, DATABASE_NAME, ...: core.utils.params.get_env tries LABEL_STUDIO_X, HEARTEX_X, then X).
    env = {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "HOME": str(tmp / "home"),
        "LANG": "C.UTF-8",
        "SENTRY_DSN": "",
        "FRONTEND_SENTRY_DSN": "",
        "LATEST_VERSION_CHECK": "false",
        "LABEL_STUDIO_LOCAL_FILES_SERVING_ENABLED": "true",
        "LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT": str(files_root),
    }
    cmd = [
        exe, "start", "--no-browser", "--internal-host", "127.0.0.1", "-p", str(port),
        "--data-dir", str(tmp / "data"), "--username", username, "--password", password,
        "--user-token", token, "--enable-legacy-api-token",
    ]  # fmt: skip
    log = tmp / "label-studio.log"
    url = f"http://127.0.0.1:{port}"
    t0 = time.monotonic()
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, env=env, cwd=tmp, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        client = LabelStudioClient(url, token, timeout=30)
        while not client.health():
            if proc.poll() is not None:
                raise RuntimeError(f"label-studio exited ({proc.returncode}) before answering /health:\n{_tail(log)}")
            if time.monotonic() - t0 > START_TIMEOUT:
                raise RuntimeError(f"label-studio did not answer {url}/health in {START_TIMEOUT} s:\n{_tail(log)}")
            time.sleep(1.0)
        if "is in use" in _tail(log, 100_000):  # the server moves to the next port without failing
            raise RuntimeError(f"port {port} was taken, label-studio moved elsewhere:\n{_tail(log)}")
        print(f"\nlabel-studio up at {url} after {time.monotonic() - t0:.0f} s (log: {log})")
        yield Server(url, token, username, files_root, frames, sizes, log)
    finally:
        _stop(proc)


def _stop(proc: subprocess.Popen) -> None:
    """Stop the server's process group (it runs in a session of its own): SIGTERM, SIGKILL after a grace period."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(STOP_GRACE)
            break
        except subprocess.TimeoutExpired:
            continue
