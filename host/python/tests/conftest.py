"""Fixtures of the depthcue Python tests: a real depthcued on loopback.

As tests/device/process.h does for the C++ tests: depthcued (the path in
$DEPTHCUED, set by CTest) with the simulated street on a free port of
127.0.0.1 (--listen tcp://127.0.0.1:0, --discovery-port 0), the test waiting for
its ready file, which names the address it listens on.
"""

import json
import os
import pathlib
import secrets
import signal
import subprocess
import time

import pytest

DEPTHCUED = os.environ.get("DEPTHCUED", "")


class Daemon:
    """One depthcued process; start() waits for its ready file."""

    def __init__(self, folder: pathlib.Path, extra=(), listen="tcp://127.0.0.1:0"):
        self.folder = folder
        self.listen = listen
        self.config_dir = folder / "cfg"
        self.ready = folder / "ready.json"
        self.log = folder / "depthcued.log"
        self.extra = list(extra)
        self.proc = None
        self.uri = ""
        self.discovery_port = 0

    def start(self, timeout_s: float = 30.0) -> "Daemon":
        args = [DEPTHCUED, "--source", "synthetic", "--size", "160x120", "--fps", "20",
                "--listen", self.listen, "--discovery-port", "0", "--ready-file", str(self.ready),
                "--backend", "cpu", "--stereo", "none", "--config-dir", str(self.config_dir)] + self.extra
        with open(self.log, "wb") as log:
            self.proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        while not self.ready.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"depthcued exited with {self.proc.returncode}: {self.log.read_text()}")
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"depthcued wrote no ready file in {timeout_s} s: {self.log.read_text()}")
            time.sleep(0.05)
        ready = json.loads(self.ready.read_text())
        self.uri = ready["control_uri"]
        self.discovery_port = ready["discovery_port"]
        return self

    def stop(self) -> int:
        if self.proc is None or self.proc.poll() is not None:
            return self.proc.returncode if self.proc else 0
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return -9


def needs_daemon():
    if not DEPTHCUED:
        pytest.skip("no depthcued: set DEPTHCUED (CTest sets it)")


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    """One depthcued for a test module (tests reset its configuration: see `dev`)."""
    needs_daemon()
    d = Daemon(tmp_path_factory.mktemp("depthcued")).start()
    yield d
    assert d.stop() == 0, d.log.read_text()


@pytest.fixture
def dev(daemon):
    """A connection to the module's daemon, with the default configuration."""
    import depthcue

    with depthcue.connect(daemon.uri) as d:
        d.reset()
        d.clear_calibration()
        yield d


def write_private(path: pathlib.Path, text: str, mode: int = 0o600) -> pathlib.Path:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, mode)
    return path


@pytest.fixture(scope="module")
def secured(tmp_path_factory):
    """A depthcued that needs credentials also on loopback, and the credentials
    files of an installer, a viewer and an unknown key (docs/SECURITY.md)."""
    needs_daemon()
    folder = tmp_path_factory.mktemp("secured")
    installer = ("py-installer", "installer", secrets.token_hex(32))
    viewer = ("py-viewer", "viewer", secrets.token_hex(32))
    store = write_private(folder / "store", "".join(f"{k} {r} {s}\n" for k, r, s in (installer, viewer)))
    files = {}
    for name, cred in (("installer", installer), ("viewer", viewer),
                       ("stranger", ("py-installer", "installer", secrets.token_hex(32)))):
        files[name] = write_private(folder / f"{name}.cred", "{} {} {}\n".format(*cred))
    files["readable"] = write_private(folder / "readable.cred", "{} {} {}\n".format(*installer), 0o644)
    d = Daemon(folder, ["--require-credentials", "--credentials-file", str(store)]).start()
    d.credentials = files
    yield d
    assert d.stop() == 0, d.log.read_text()
