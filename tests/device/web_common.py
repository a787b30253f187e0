"""What the set-up page's scripted tests share (web_test.py, web_roles_test.py, web_browser_test.py)."""
import json
import os
import time


def wait_for_file(path, proc, seconds=60):
    """The JSON of depthcued's ready file once it is written; fails if the process ends first."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if os.path.exists(path) and os.path.getsize(path) > 0:
            with open(path) as f:
                return json.load(f)
        if proc.poll() is not None:
            raise RuntimeError("depthcued exited with %d" % proc.returncode)
        time.sleep(0.05)
    raise RuntimeError("depthcued did not write its ready file")
