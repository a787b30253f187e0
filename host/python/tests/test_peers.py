"""Broken and vanishing peers: a "device" that speaks garbage, one that never
answers, and a real depthcued that restarts under a live subscription. The
binding must raise or recover, never crash or hang."""

import socket
import threading
import time

import pytest

import depthcue
from conftest import Daemon, needs_daemon


class FakeDevice:
    """A TCP listener on loopback whose every connection gets `behaviour(conn)`."""

    def __init__(self, behaviour):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.uri = "tcp://127.0.0.1:%d" % self.sock.getsockname()[1]
        self.behaviour = behaviour
        self.conns = []
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            threading.Thread(target=self.behaviour, args=(conn,), daemon=True).start()

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


def garbage(conn):
    try:
        conn.sendall(bytes(range(256)) * 64)
        conn.recv(4096)
    except OSError:
        pass


def huge_header(conn):
    # A well-formed record header (framing.h) that announces a 4 GiB message, then nothing.
    try:
        conn.sendall(b"DCUE" + bytes([1, 2, 0, 0]) + b"\xff\xff\xff\xff" + bytes(4))
        time.sleep(3)
    except OSError:
        pass


def silent(conn):
    time.sleep(5)


def hang_up(conn):
    conn.close()


@pytest.mark.parametrize("behaviour", [garbage, huge_header, silent, hang_up])
def test_a_broken_device_fails_connect_cleanly(behaviour):
    fake = FakeDevice(behaviour)
    try:
        with pytest.raises(depthcue.Error):
            depthcue.connect(fake.uri, connect_timeout=1.0, request_timeout=1.0, reconnect=False)
    finally:
        fake.close()


def test_a_restarted_device_resumes_the_same_subscription(tmp_path):
    needs_daemon()
    (tmp_path / "a").mkdir()
    first = Daemon(tmp_path / "a").start()
    port = first.uri.rsplit(":", 1)[1]
    watch = depthcue.PictureWatch(stalled_after_ms=300)
    with depthcue.connect(first.uri, picture_watch=watch, request_timeout=1.0) as dev:
        with dev.subscribe("enhanced", "jpeg") as sub:
            assert sub.next(timeout=10) is not None
            assert first.stop() == 0
            deadline = time.monotonic() + 10
            while dev.state == "connected" and time.monotonic() < deadline:
                time.sleep(0.05)
            assert dev.state == "reconnecting"
            while sub.next(timeout=0) is not None:  # frames that came before the restart
                pass
            with pytest.raises(depthcue.Error):
                dev.get("focus.distance_m")  # waits for the connection, then gives up
            (tmp_path / "b").mkdir()
            second = Daemon(tmp_path / "b", listen=f"tcp://127.0.0.1:{port}").start()
            try:
                f = None
                deadline = time.monotonic() + 20
                while f is None and time.monotonic() < deadline:
                    f = sub.next(timeout=1.0)
                assert f is not None, "the subscription did not resume"
                assert f.to_numpy().shape == (120, 160, 3)
                assert dev.state == "connected" and dev.reconnects >= 1
                kinds = []
                while (e := dev.next_event(timeout=0)) is not None:
                    kinds.append((e.kind, e.raised))
                assert ("stalled", True) in kinds
            finally:
                assert second.stop() == 0
