"""Subscriptions, frames as numpy arrays (zero-copy), events and the GIL,
against a real depthcued on loopback."""

import gc
import threading
import time

import numpy as np
import pytest

import depthcue


def test_raw_frames_are_zero_copy_views_of_the_frame(dev):
    with dev.subscribe("enhanced", "raw", max_frames=3) as sub:
        frames = list(sub)
        assert sub.ended
    assert len(frames) == 3
    seq = [f.header.capture_sequence for f in frames]
    assert seq == sorted(seq) and len(set(seq)) == 3
    f = frames[0]
    h = f.header
    assert (h.stream, h.codec, h.pixel_format) == ("enhanced", "raw", "rgb8")
    assert (h.width_px, h.height_px) == (160, 120)
    assert h.stages and all(isinstance(s, depthcue.StageTiming) for s in h.stages)
    assert h.to_dict()["capture_sequence"] in (h.capture_sequence, str(h.capture_sequence))
    a = f.to_numpy()
    assert a.shape == (120, 160, 3) and a.dtype == np.uint8
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0, 0] = 1
    # The array points into the frame's own bytes, and holds the frame.
    payload = np.frombuffer(f.payload, dtype=np.uint8)
    assert a.__array_interface__["data"][0] == payload.__array_interface__["data"][0]
    assert a.base is f
    assert np.shares_memory(a, f.to_numpy())
    assert np.array_equal(np.asarray(f), a)
    assert a.std() > 0  # a picture, not an empty buffer
    assert f.receive_time_unix_ns > 0 and f.age_ms() >= 0
    assert f.stage_ms("no such stage") == -1
    assert "enhanced 160x120 raw" in repr(f)


def test_jpeg_frames_decode(dev):
    f = dev.snapshot("enhanced", "jpeg", timeout=5.0, jpeg_quality=90)
    assert f.header.codec == "jpeg"
    assert bytes(f.payload[:2]) == b"\xff\xd8"
    a = f.to_numpy()
    assert a.shape == (120, 160, 3) and a.dtype == np.uint8 and not a.flags.writeable
    raw = dev.snapshot("enhanced", "raw").to_numpy().astype(int)
    assert abs(a.astype(int).mean() - raw.mean()) < 20  # the same scene, decoded


def test_raw_left_and_disparity_streams(dev):
    left = dev.snapshot("raw_left", "raw")
    assert left.header.stream == "raw" and left.to_numpy().shape == (120, 160, 3)
    if "disparity" not in dev.info.capabilities.streams:
        pytest.skip("this device offers no disparity stream")
    d = dev.snapshot("disparity", "raw")
    assert d.header.pixel_format == "disparity_f32"
    a = d.to_numpy()
    assert a.shape == (120, 160) and a.dtype == np.float32
    assert np.isfinite(a).any() and a.max() > 0
    with pytest.raises(depthcue.InvalidArgument, match="disparity"):
        dev.subscribe("disparity", "jpeg")


def test_a_frame_outlives_its_subscription_and_device(daemon):
    d = depthcue.connect(daemon.uri)
    sub = d.subscribe("enhanced", "raw")
    f = sub.next(timeout=10)
    assert f is not None
    a = f.to_numpy()
    expected = a.copy()
    sub.cancel()
    assert sub.ended and sub.next(timeout=0.1) is None
    d.close()
    del sub, d
    gc.collect()
    # The frame, its header and its arrays stay valid: it owns its bytes.
    assert np.array_equal(f.to_numpy(), expected)
    assert f.header.width_px == 160
    del f
    gc.collect()
    assert np.array_equal(a, expected)  # the array keeps the frame alive


def test_subscription_counters_and_options(dev):
    with dev.subscribe("enhanced", "jpeg", jpeg_quality=70, queue_depth=3, max_rate_fps=10) as sub:
        assert sub.next(timeout=10) is not None
        o = sub.options
        assert (o["stream"], o["codec"], o["jpeg_quality"], o["queue_depth"]) == ("enhanced", "jpeg", 70, 3)
        assert sub.received >= 1 and sub.dropped_on_host >= 0 and sub.id > 0
        assert not sub.ended
        assert sub.frozen is False or sub.frozen is True
    assert sub.ended


@pytest.mark.parametrize("kwargs, error, says", [
    ({"stream": "sideways"}, depthcue.InvalidArgument, "sideways"),
    ({"codec": "h265"}, depthcue.InvalidArgument, "h265"),
    ({"queue_depth": 99}, depthcue.InvalidArgument, "subscribe.queue_depth = 99"),
    ({"jpeg_quality": 500, "codec": "jpeg"}, depthcue.InvalidArgument, "subscribe.jpeg_quality"),
    ({"max_rate_fps": -1}, depthcue.InvalidArgument, "subscribe.max_rate_fps"),
    ({"host_queue_depth": 0}, depthcue.InvalidArgument, "subscribe.host_queue_depth"),
    ({"max_frames": -1}, TypeError, ""),
    ({"queue_depth": "deep"}, TypeError, ""),
    ({"stream": None}, TypeError, ""),
])
def test_bad_subscriptions_raise(dev, kwargs, error, says):
    with pytest.raises(error, match=says or None):
        dev.subscribe(**kwargs)


def test_bad_waits_raise(dev):
    with dev.subscribe() as sub:
        with pytest.raises(depthcue.InvalidArgument, match="timeout"):
            sub.next(timeout=-1)
        with pytest.raises(TypeError):
            sub.next(timeout="soon")
    with pytest.raises(depthcue.InvalidArgument, match="timeout"):
        dev.next_event(timeout=float("nan"))
    with pytest.raises(depthcue.InvalidArgument, match="timeout"):
        dev.snapshot(timeout=-3)


def test_frames_save_by_extension(dev, tmp_path):
    f = dev.snapshot("enhanced", "jpeg")
    f.save(tmp_path / "a.jpg")
    assert (tmp_path / "a.jpg").read_bytes() == bytes(f.payload)
    f.save(str(tmp_path / "a.ppm"))
    assert (tmp_path / "a.ppm").read_bytes().startswith(b"P6")
    with pytest.raises(depthcue.InvalidArgument, match="pfm"):
        f.save(tmp_path / "a.pfm")
    with pytest.raises(depthcue.Error):
        f.save(tmp_path / "no-such-folder" / "a.ppm")


def wait_for_event(dev, kind, timeout_s=15.0, where=lambda e: True, **match):
    """The first event of `kind` whose attributes match, skipping the others."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        e = dev.next_event(timeout=max(0.0, deadline - time.monotonic()))
        if e is not None and e.kind == kind and all(getattr(e, k) == v for k, v in match.items()) and where(e):
            return e
    return None


def test_config_changed_events(dev, daemon):
    with depthcue.connect(daemon.uri, client_name="other") as other:
        other.set("dof.aperture_mm=7")
    e = wait_for_event(dev, "config_changed", where=lambda e: "dof.aperture_mm" in e.paths)
    assert e is not None, "no config_changed event naming dof.aperture_mm"
    assert e.generation > 0 and "(other)" in e.text
    assert e.describe() and e.to_dict()


def test_frozen_events_from_a_still_camera(tmp_path):
    from conftest import Daemon, needs_daemon

    needs_daemon()
    d = Daemon(tmp_path, ["--still"]).start()
    try:
        watch = depthcue.PictureWatch(frozen_frames=3, frozen_after_ms=100)
        with depthcue.connect(d.uri, picture_watch=watch) as dev:
            assert dev.picture_watch.frozen_after_ms == 100
            with dev.subscribe("enhanced", "jpeg") as sub:
                e = wait_for_event(dev, "frozen", raised=True)
                assert e is not None, "no frozen event from a still camera"
                assert e.subscription_id == sub.id and e.stream == "enhanced"
                assert e.event_sequence == 0 and e.duration_ms >= 100
                assert sub.frozen
            dev.set_picture_watch(depthcue.PictureWatch(frozen_frames=0))
            assert dev.picture_watch.frozen_frames == 0
    finally:
        assert d.stop() == 0


def other_thread_runs_while(block):
    """How many times another Python thread ran its loop while `block()` ran in
    this one: none if `block` held the GIL all along."""
    count = 0
    stop = threading.Event()

    def spin():
        nonlocal count
        while not stop.is_set():
            count += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        block()
    finally:
        stop.set()
        t.join()
    return count


def test_waits_release_the_gil(dev):
    # Each waits about a second for nothing; the other thread must run meanwhile
    # (it would not run at all if the wait kept the GIL).
    assert other_thread_runs_while(lambda: dev.next_event(timeout=1.0)) > 1000
    with dev.subscribe("enhanced", "raw", max_rate_fps=0.5) as sub:
        sub.next(timeout=5)
        assert other_thread_runs_while(lambda: sub.next(timeout=1.0)) > 1000
    assert other_thread_runs_while(lambda: [dev.statistics() for _ in range(20)]) > 0


def test_a_subscription_from_another_thread(dev):
    got = []
    with dev.subscribe("enhanced", "raw", max_frames=5) as sub:
        t = threading.Thread(target=lambda: got.extend(sub))
        t.start()
        t.join(timeout=30)
        assert not t.is_alive()
    assert len(got) == 5 and all(f.to_numpy().shape == (120, 160, 3) for f in got)


def test_closing_the_device_wakes_a_waiting_thread(daemon):
    d = depthcue.connect(daemon.uri)
    result = []
    started = threading.Event()

    def wait():
        started.set()
        try:
            result.append(d.next_event(timeout=None))
        except depthcue.FailedPrecondition:  # closed before it began to wait
            result.append("closed")

    t = threading.Thread(target=wait)
    t.start()
    started.wait()
    d.close()
    t.join(timeout=10)
    assert not t.is_alive() and result in ([None], ["closed"])


def run_python(code, daemon, **kwargs):
    import os
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-c", code.replace("URI", daemon.uri)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ, **kwargs)


def test_exiting_with_a_live_device_and_subscription_is_clean(daemon):
    # Nothing closed: the interpreter's end destroys them; no hang, no crash.
    p = run_python("import depthcue\n"
                   "dev = depthcue.connect('URI')\n"
                   "sub = dev.subscribe('enhanced', 'jpeg')\n"
                   "frame = sub.next(timeout=10)\n"
                   "image = frame.to_numpy()\n"
                   "print(image.shape)\n", daemon)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert out == "(120, 160, 3)\n"


def test_ctrl_c_interrupts_a_wait(daemon):
    import signal

    p = run_python("import depthcue, sys\n"
                   "dev = depthcue.connect('URI')\n"
                   "sub = dev.subscribe('enhanced', 'jpeg', max_rate_fps=0.01)\n"
                   "sub.next(timeout=10)\n"  # the first frame comes at once, the next in 100 s
                   "try:\n"
                   "    print('waiting', flush=True)\n"
                   "    sub.next()\n"
                   "except KeyboardInterrupt:\n"
                   "    print('interrupted')\n", daemon)
    assert p.stdout.readline() == "waiting\n"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert out == "interrupted\n"


def test_late_events(dev):
    # Every frame is older than 1 ms on arrival (the device's own work takes
    # longer): late is raised. New limits start every watch afresh.
    dev.set_picture_watch(depthcue.PictureWatch(late_after_ms=1, late_clear_frames=1))
    with dev.subscribe("enhanced", "jpeg") as sub:
        e = wait_for_event(dev, "late", raised=True, subscription_id=sub.id)
        assert e is not None, "no late event"
        assert e.duration_ms > 1 and sub.late
        dev.set_picture_watch(depthcue.PictureWatch(late_after_ms=10000, late_clear_frames=1))
        assert sub.next(timeout=10) is not None and sub.next(timeout=10) is not None
        assert not sub.late


def test_frames_and_arrays_are_released(dev):
    import weakref

    refs = []
    with dev.subscribe("enhanced", "raw", max_frames=20) as sub:
        for f in sub:
            a, p = f.to_numpy(), f.payload
            refs.append(weakref.ref(f))
            assert a.base is f and p.base is f
            del a, p, f
    gc.collect()
    assert len(refs) == 20 and all(r() is None for r in refs)


def test_many_threads_and_a_close_in_the_middle(daemon):
    # Threads hammer one Device while another closes it: every call either works
    # or raises a depthcue error (FailedPrecondition once closed); nothing hangs.
    import random

    d = depthcue.connect(daemon.uri)
    errors, unexpected = [], []
    stop = threading.Event()

    def worker(seed):
        rng = random.Random(seed)
        while not stop.is_set():
            op = rng.randrange(6)
            try:
                if op == 0:
                    d.get("focus.distance_m")
                elif op == 1:
                    d.set({"dof.aperture_mm": rng.uniform(1, 20)})
                elif op == 2:
                    d.statistics()
                elif op == 3:
                    with d.subscribe("enhanced", "jpeg", max_frames=2) as sub:
                        for f in sub:
                            f.to_numpy()
                elif op == 4:
                    d.next_event(timeout=0.01)
                else:
                    d.set("decomposition.levels=99")  # always refused
            except depthcue.Error as e:
                errors.append(type(e).__name__)
            except Exception as e:  # noqa: BLE001 (anything else is a finding)
                unexpected.append(repr(e))

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline:
        time.sleep(0.05)
    d.close()
    time.sleep(0.3)
    stop.set()
    for t in threads:
        t.join(timeout=30)
    assert not any(t.is_alive() for t in threads)
    assert unexpected == []
    assert "InvalidArgument" in errors and "FailedPrecondition" in errors


def test_exiting_while_daemon_threads_wait_is_clean(daemon):
    # Daemon threads blocked in waits when the interpreter ends: the devices are
    # closed at exit and every waiting thread takes the GIL back before Python
    # finalizes (Python would end it inside the binding's GIL guard: an abort).
    code = ("import depthcue, threading, time\n"
            "dev = depthcue.connect('URI')\n"
            "sub = dev.subscribe('enhanced', 'jpeg', max_rate_fps=0.01)\n"
            "sub.next(timeout=10)\n"
            "def stats():\n"
            "    try:\n"
            "        while True:\n"
            "            dev.statistics()\n"
            "    except depthcue.FailedPrecondition:\n"
            "        pass\n"
            "for f in (lambda: sub.next(), lambda: dev.next_event(), stats):\n"
            "    threading.Thread(target=f, daemon=True).start()\n"
            "time.sleep(0.3)\n"
            "print('exiting')\n")
    for _ in range(2):  # four at once: under load the threads are slow to leave (it aborted 1 run in 5)
        runs = [run_python(code, daemon) for _ in range(4)]
        for p in runs:
            out, err = p.communicate(timeout=60)
            assert p.returncode == 0, err
            assert out == "exiting\n"
