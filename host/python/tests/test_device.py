"""The Device against a real depthcued on loopback: connect, get and set with
the CLI's dotted paths and errors, save, reset, calibration, statistics."""

import os
import subprocess

import pytest

import depthcue

CTL = os.environ.get("DEPTHCUE_CTL", "")


def test_connect_describes_the_device(dev, daemon):
    assert dev.uri == daemon.uri
    assert dev.state == "connected"
    assert dev.role == "installer"  # loopback, no credentials
    info = dev.info
    assert info.identity.model == "depthcue-sim"
    assert (info.width_px, info.height_px) == (160, 120)
    assert "synthetic" in info.source
    assert "enhanced" in info.capabilities.streams and "jpeg" in info.capabilities.codecs
    assert info.protocol == depthcue.PROTOCOL_VERSION
    asked = dev.get_info()
    assert asked.identity.serial == info.identity.serial
    assert asked.to_dict()["identity"]["model"] == "depthcue-sim"
    assert "tcp://127.0.0.1" in repr(dev)


def test_get_and_set_by_dotted_path(dev):
    default = dev.get("focus.distance_m")
    assert isinstance(default, float)
    r = dev.set("focus.distance_m=3")
    assert r["changed"] == ["focus.distance_m"]
    assert dev.get("focus.distance_m") == 3.0
    r2 = dev.set({"dof.aperture_mm": 8, "contrast.gamma": [1.5, 1.5], "desat.enabled": False})
    assert sorted(r2["changed"]) == ["contrast.gamma", "desat.enabled", "dof.aperture_mm"]
    assert r2["generation"] == r["generation"] + 1
    assert dev.get("dof.aperture_mm") == 8.0
    assert dev.get("desat.enabled") is False
    assert dev.get("contrast.gamma")[:2] == [1.5, 1.5]
    group = dev.get("dof")
    assert isinstance(group, dict) and group["aperture_mm"] == 8.0
    whole = dev.get()
    assert whole["focus"]["distance_m"] == 3.0
    # An enumeration reads back as the name set() takes.
    dev.set("focus.mode=disparity", "focus.disparity_px=12")
    assert dev.get("focus.mode") == "disparity"
    # No change is no error, and says so.
    assert dev.set("focus.disparity_px=12")["changed"] == []
    assert dev.get("calibration") is None
    assert all(isinstance(p, str) for p in depthcue.config_paths())
    assert "focus.distance_m" in depthcue.config_paths()


def test_numpy_values_set_like_python_ones(dev):
    import numpy as np

    dev.set({"dof.aperture_mm": np.float32(9.5), "decomposition.levels": np.int64(4),
             "contrast.gamma": np.array([1.25, 1.5], dtype=np.float32), "usm.enabled": np.bool_(False)})
    assert dev.get("dof.aperture_mm") == 9.5 and dev.get("decomposition.levels") == 4
    assert dev.get("contrast.gamma")[:2] == [1.25, 1.5] and dev.get("usm.enabled") is False
    with pytest.raises(TypeError, match="contrast.gamma"):
        dev.set({"contrast.gamma": np.array(["a", "b"])})


def test_conditional_set(dev):
    config, gen = dev.get_config()
    assert config["focus"]["distance_m"] == dev.get("focus.distance_m")
    dev.set("focus.distance_m=4", if_generation=gen)
    with pytest.raises(depthcue.Aborted):
        dev.set("focus.distance_m=6", if_generation=gen)
    assert dev.get("focus.distance_m") == 4.0


@pytest.mark.parametrize("assignment, says", [
    ("decomposition.levels=99", "decomposition.levels = 99 is out of range [1, 8]"),
    ("dof.aperture_mm=-1", "dof.aperture_mm"),
    ("desat.xi=0", "desat.xi"),
    ("focus.distance_m=nan", "focus.distance_m = nan"),
    ("focus.distance_m=far", "focus.distance_m"),
    ("sparkle.enabled=on", "sparkle.enabled"),
    ("focus.distance_m", "focus.distance_m"),
])
def test_refusals_name_the_field_and_change_nothing(dev, assignment, says):
    before = dev.get_config()
    with pytest.raises(depthcue.InvalidArgument) as e:
        dev.set("dof.aperture_mm=9", assignment)
    assert says in str(e.value)
    assert isinstance(e.value, ValueError) and e.value.code == "invalid_argument"
    assert dev.get_config() == before


@pytest.mark.skipif(not CTL, reason="no depthcue-ctl: set DEPTHCUE_CTL (CTest sets it)")
@pytest.mark.parametrize("assignment", ["decomposition.levels=99", "desat.xi=0", "sparkle.enabled=on",
                                        "focus.distance_m=far"])
def test_refusals_are_the_clis(dev, assignment):
    with pytest.raises(depthcue.InvalidArgument) as e:
        dev.set(assignment)
    r = subprocess.run([CTL, "--device", dev.uri, "set", assignment], capture_output=True, text=True)
    assert r.returncode != 0
    assert r.stderr.strip() == f"depthcue-ctl: set: {e.value}"


def test_get_of_an_unknown_path_names_it(dev):
    with pytest.raises(depthcue.NotFound, match="'nope.x' is not a configuration field"):
        dev.get("nope.x")


@pytest.mark.parametrize("args, kwargs", [
    ((3,), {}),
    (({"focus.distance_m": None},), {}),
    (({"focus.distance_m": object()},), {}),
    (({"contrast.gamma": [1.0, "x"]},), {}),
    (({3: 1.0},), {}),
    (("focus.distance_m=3",), {"if_generation": -1}),
    (("focus.distance_m=3",), {"if_generation": "1"}),
])
def test_set_with_bad_types_raises_type_error(dev, args, kwargs):
    with pytest.raises(TypeError):
        dev.set(*args, **kwargs)


def test_set_of_nothing_is_refused(dev):
    with pytest.raises(depthcue.InvalidArgument, match="no assignment"):
        dev.set()


def test_typed_setters(dev):
    dev.set_focus_distance_m(7.5)
    assert dev.get("focus.distance_m") == 7.5
    dev.set_effect("usm", False)
    assert dev.get("usm.enabled") is False
    with pytest.raises(depthcue.InvalidArgument, match="sparkle"):
        dev.set_effect("sparkle", True)
    dev.set_focus_nearest((0.25, 0.5, 0.5, 0.5))
    assert dev.get("focus.mode") == "nearest"
    with pytest.raises(depthcue.InvalidArgument, match=r"focus.roi.w = 0 is out of range"):
        dev.set_focus_nearest((0.25, 0.5, 0.0, 0.5))
    with pytest.raises(TypeError):
        dev.set_focus_nearest((0.25, 0.5))
    focus = dev.get_focus()
    assert isinstance(focus, depthcue.FocusStatus) and isinstance(focus.describe(), str)


def test_save_and_reset(dev, daemon):
    dev.set("dof.aperture_mm=12")
    path = dev.save()
    assert path.startswith(str(daemon.config_dir)) and os.path.exists(path)
    assert '"aperture_mm": 12' in open(path).read()
    default = depthcue.connect(daemon.uri)
    gen = dev.reset()
    assert isinstance(gen, int)
    assert dev.get("dof.aperture_mm") != 12.0
    default.close()


def middlebury_calib(folder, width=160, height=120, f=200.0):
    p = folder / "calib.txt"
    p.write_text(f"cam0=[{f} 0 {width / 2}; 0 {f} {height / 2}; 0 0 1]\n"
                 f"cam1=[{f} 0 {width / 2}; 0 {f} {height / 2}; 0 0 1]\n"
                 f"doffs=0\nbaseline=120\nwidth={width}\nheight={height}\nndisp=64\n")
    return p


def test_calibration_install_read_back_and_clear(dev, tmp_path):
    assert dev.get_calibration() is None
    cal = depthcue.read_calibration_file(str(middlebury_calib(tmp_path)))
    assert (cal.width, cal.height, cal.rectified) == (160, 120, True)
    assert cal.left.fx == 200.0 and abs(cal.baseline_m - 0.12) < 1e-9
    gen = dev.set_calibration(cal)
    back = dev.get_calibration()
    assert back is not None and (back.width, back.left.fx) == (160, 200.0)
    assert dev.get("calibration.width") == 160
    assert dev.clear_calibration() > gen
    assert dev.get_calibration() is None
    # From a path, read here.
    dev.set_calibration(middlebury_calib(tmp_path))
    assert dev.get_calibration().left.fx == 200.0


def test_calibration_refusals_name_the_field(dev, tmp_path):
    wrong = depthcue.read_calibration_file(str(middlebury_calib(tmp_path, width=640, height=480)))
    with pytest.raises(depthcue.InvalidArgument, match=r"calibration.width = 640 is not the camera's width"):
        dev.set_calibration(wrong)
    built = depthcue.Calibration()
    built.width, built.height, built.rectified = 160, 120, True
    built.left.fx, built.left.fy, built.left.cx, built.left.cy = -5.0, 5.0, 80.0, 60.0  # members by reference
    right = depthcue.CameraIntrinsics()
    right.fx, right.fy, right.cx, right.cy = 200.0, 200.0, 80.0, 60.0
    built.right = right
    built.translation_m = [-0.12, 0.0, 0.0]
    assert built.left.fx == -5.0
    with pytest.raises(depthcue.InvalidArgument, match=r"calibration.left.fx"):
        dev.set_calibration(built)
    with pytest.raises(TypeError):
        built.rotation = [1.0, 0.0]  # R has 9 values
    with pytest.raises(depthcue.NotFound):
        depthcue.read_calibration_file(str(tmp_path / "none.txt"))
    with pytest.raises(depthcue.NotFound):
        dev.set_calibration(tmp_path / "none.txt")
    with pytest.raises(TypeError):
        dev.set_calibration(42)
    assert dev.get_calibration() is None


def test_statistics(dev):
    s = dev.statistics()
    assert s.uptime_s > 0 and s.frames_captured >= 0
    assert any(c.client_name == "depthcue-python" for c in s.connections)
    assert s.to_dict()["uptime_s"] > 0
    assert isinstance(s.capture, depthcue.CaptureStatistics)
    assert isinstance(s.focus, depthcue.FocusStatus)


def test_closed_device_raises_and_closes_once(daemon):
    d = depthcue.connect(daemon.uri)
    sub = d.subscribe()
    d.close()
    d.close()
    assert d.closed and "closed" in repr(d)
    for call in (lambda: d.get("focus.distance_m"), lambda: d.set("focus.distance_m=3"), d.statistics, d.save,
                 d.reset, d.get_calibration, d.clear_calibration, d.subscribe, d.snapshot, lambda: d.info,
                 lambda: d.role, lambda: d.state, lambda: d.next_event(0)):
        with pytest.raises(depthcue.FailedPrecondition, match="is closed"):
            call()
    # Its subscription ended with it.
    assert sub.ended
    assert sub.next(timeout=0.1) is None
    assert list(sub) == []
    with depthcue.connect(daemon.uri) as d2:
        assert not d2.closed
    assert d2.closed


@pytest.mark.parametrize("uri, error", [
    ("nonsense://x", depthcue.InvalidArgument),
    ("tcp://127.0.0.1", depthcue.InvalidArgument),
    # NotFound where a resolver answers, Unavailable where none can be reached.
    ("tcp://no-such-host.invalid:7530", (depthcue.NotFound, depthcue.Unavailable)),
])
def test_connect_failures_raise(uri, error):
    with pytest.raises(error):
        depthcue.connect(uri, connect_timeout=1.0)


def test_connect_to_a_closed_port_is_unavailable():
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nobody listens there now
    with pytest.raises(depthcue.Unavailable) as e:
        depthcue.connect(f"tcp://127.0.0.1:{port}", connect_timeout=1.0)
    assert str(port) in str(e.value)


def test_connect_with_bad_arguments():
    with pytest.raises(TypeError):
        depthcue.connect(123)
    with pytest.raises(depthcue.InvalidArgument, match="connect_timeout"):
        depthcue.connect("tcp://127.0.0.1:1", connect_timeout=-1)
    with pytest.raises(TypeError):
        depthcue.connect("tcp://127.0.0.1:1", credentials_file=3)
    with pytest.raises(depthcue.InvalidArgument, match="picture_watch.frozen_frames"):
        depthcue.PictureWatch(frozen_frames=1)
    with pytest.raises(depthcue.InvalidArgument, match="clock"):
        depthcue.PictureWatch(clock="sundial")


def test_usb_without_a_device_raises():
    # The real USB path needs the VM (tests/vm, docs/USB.md): here there is no
    # USB bus, and connecting or listing must fail cleanly, not crash.
    with pytest.raises((depthcue.NotFound, depthcue.Unavailable)):
        depthcue.connect("usb://1209:0001", connect_timeout=1.0)
    with pytest.raises(depthcue.InvalidArgument):
        depthcue.connect("usb://not-an-id", connect_timeout=1.0)
    try:
        cams = depthcue.list_usb_cameras()
    except depthcue.Unavailable:
        cams = []
    assert isinstance(cams, list)
    try:
        watcher = depthcue.UsbWatcher(report_present=True)
    except depthcue.Unavailable:  # no USB support or no hotplug here
        return
    with watcher:
        assert watcher.next(timeout=0.2) is None  # nothing attached, nothing arrives
    watcher.close()
    with pytest.raises(depthcue.FailedPrecondition, match="closed"):
        watcher.next(timeout=0)


def test_discover_over_udp(daemon):
    found = depthcue.discover([f"127.0.0.1:{daemon.discovery_port}"], timeout=1.0)
    assert len(found) == 1
    d = found[0]
    assert d.transport == "tcp" and d.model == "depthcue-sim"
    assert d.protocol == depthcue.PROTOCOL_VERSION
    with depthcue.connect(d.uri) as dev:
        assert dev.info.identity.model == "depthcue-sim"
    # Nobody there: no error, nothing found.
    assert depthcue.discover(["127.0.0.1:9"], timeout=0.2) == []
    with pytest.raises(depthcue.InvalidArgument, match="discover.port"):
        depthcue.discover(port=0)
    with pytest.raises(TypeError):
        depthcue.discover("127.0.0.1", timeout="soon")


def test_credentials(secured):
    files = secured.credentials
    with depthcue.connect(secured.uri) as anon:
        assert anon.role == "none"
        with pytest.raises(depthcue.PermissionDenied):
            anon.get("focus.distance_m")
    with depthcue.connect(secured.uri, credentials_file=files["viewer"]) as viewer:
        assert viewer.role == "viewer"
        assert isinstance(viewer.get("focus.distance_m"), float)
        with pytest.raises(depthcue.PermissionDenied, match="installer") as e:
            viewer.set("focus.distance_m=3")
        assert isinstance(e.value, PermissionError)
    with depthcue.connect(secured.uri, credentials_file=str(files["installer"])) as installer:
        assert installer.role == "installer"
        installer.set("focus.distance_m=3")
    with pytest.raises(depthcue.PermissionDenied, match="refused"):
        depthcue.connect(secured.uri, credentials_file=files["stranger"])
    with pytest.raises(depthcue.PermissionDenied, match="chmod 600"):
        depthcue.connect(secured.uri, credentials_file=files["readable"])
    with pytest.raises(depthcue.NotFound):
        depthcue.connect(secured.uri, credentials_file=secured.folder / "missing.cred")
