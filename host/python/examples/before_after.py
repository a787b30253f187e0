#!/usr/bin/env python3
"""Saves one camera picture before and after its depth cues, side by side.

    before_after.py [--device tcp://HOST:PORT] [--out FILE.png|FILE.ppm]
                    [--offline] [--credentials FILE] [--timeout S]

Before: the camera's left image (stream raw_left). After: the device's enhanced
frame of the same capture or, with --offline, the depth cues rendered here with
depthcue.render() (cpu backend) from that left image and the device's disparity
of the same capture, with the device's depth-cue settings. Prints what it wrote;
exits 1 with one line on stderr when it cannot.
"""

import argparse
import sys
import time

import depthcue

# The configuration groups that are depth-cue parameters (the others are the
# device's own: stereo, temporal, calibration).
RENDER_GROUPS = ("decomposition", "refinement", "focus", "dof", "contrast", "usm", "desat", "camera")


def same_capture(dev, streams, timeout_s):
    """One frame of each stream, all of the same capture (capture_sequence),
    skipping plain pictures (cold start) of the enhanced stream."""
    subs = {s: dev.subscribe(s, "raw", queue_depth=4, host_queue_depth=16) for s in streams}
    seen = {s: {} for s in streams}
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            for s, sub in subs.items():
                f = sub.next(timeout=0.05)
                if f is None or (s == "enhanced" and f.header.plain):
                    continue
                seen[s][f.header.capture_sequence] = f
            common = set.intersection(*(set(v) for v in seen.values()))
            if common:
                seq = max(common)
                return [seen[s][seq] for s in streams]
    finally:
        for sub in subs.values():
            sub.cancel()
    raise depthcue.Timeout(f"no capture seen on {', '.join(streams)} within {timeout_s} s")


def device_render_params(dev):
    """The device's depth-cue settings as {path: value} for depthcue.render()."""
    return {p: dev.get(p) for p in depthcue.config_paths() if p.split(".")[0] in RENDER_GROUPS}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default="tcp://127.0.0.1:7530")
    ap.add_argument("--out", default="before_after.png", help=".png or .ppm")
    ap.add_argument("--offline", action="store_true", help="render the cues here from the raw image and disparity")
    ap.add_argument("--credentials", default=None, help="a credentials file (docs/SECURITY.md)")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the frames")
    args = ap.parse_args(argv)
    try:
        with depthcue.connect(args.device, credentials_file=args.credentials) as dev:
            if args.offline:
                left, disparity = same_capture(dev, ["raw_left", "disparity"], args.timeout)
                before = left.to_numpy()
                after = depthcue.render(before, disparity.to_numpy(), device_render_params(dev), backend="cpu")
                how = "rendered here (cpu)"
            else:
                left, enhanced = same_capture(dev, ["raw_left", "enhanced"], args.timeout)
                before, after = left.to_numpy(), enhanced.to_numpy()
                how = f"the device's ({dev.info.backend})"
            depthcue.write_side_by_side(before, after, args.out)
    except depthcue.Error as e:
        print(f"before_after.py: {e}", file=sys.stderr)
        return 1
    h, w = before.shape[:2]
    print(f"{args.out}: capture {left.header.capture_sequence}, {w}x{h}, before | after {how}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
