"""The example host/python/examples/before_after.py runs against a real depthcued."""

import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "before_after.py"


def ppm_size(path):
    head = path.read_bytes()[:32].split()
    assert head[0] == b"P6"
    return int(head[1]), int(head[2])


@pytest.mark.parametrize("extra", [[], ["--offline"]])
def test_before_after_saves_both_pictures(daemon, tmp_path, extra):
    out = tmp_path / "before_after.ppm"
    r = subprocess.run([sys.executable, str(EXAMPLE), "--device", daemon.uri, "--out", str(out)] + extra,
                       capture_output=True, text=True, timeout=120, env=os.environ)
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout
    assert ppm_size(out) == (2 * 160, 120)


def test_before_after_fails_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLE), "--device", "tcp://127.0.0.1:1", "--out",
                        str(tmp_path / "x.ppm")], capture_output=True, text=True, timeout=60, env=os.environ)
    assert r.returncode == 1
    assert r.stderr.startswith("before_after.py: ") and r.stderr.count("\n") == 1
    assert not (tmp_path / "x.ppm").exists()
