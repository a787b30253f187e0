#!/usr/bin/python3
"""Renders each Middlebury scene with a depthcue-render binary twice, from the stereo
backend's own disparity and from the ground truth, with the same settings, and compares
the two pictures (PSNR of the 8-bit sRGB values, mean CIE76 dE, share of pixels with
dE > 10). It needs only depthcue-render's command line, so the same comparison runs with
a binary built from any commit: that is what it is for (the render fidelity of a past
state of the code, which has no depthcue-eval --render-fidelity).

  tools/eval/render_against_gt.py --render BUILD/tools/render/depthcue-render \
      --data ../shared/data/stereo [--scenes Art,cones] [--json out.json] \
      [--truth-render OTHER/depthcue-render] [-- extra render options]

--truth-render renders the ground truth with another binary than the stereo backend's
map: the old code's picture from our SGM against today's picture from the GT, one fixed
reference picture for both. Every record also gives the three figures over the pixels
where the GT is defined only (`gt_*`): elsewhere the GT's render shows the pipeline's
fill of the GT's holes, which is no truth (Tsukuba's 20.7 % frame).

Settings per scene: the reference backend, depthcue-eval's disparity range for the
scene, the focus at the median of the ground truth's valid disparities (depthcue-eval's
rule), everything else at depthcue-render's defaults. Aloe's views are halved (2x2
box, rounded) as depthcue-eval halves them; its GT is at that size already. CIE76 here is numpy's sRGB (D65) -> CIELAB, not the pipeline's
own conversion: compare its numbers with each other, not with depthcue-eval's.
Needs python3-numpy and python3-pil (Debian).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

# name, left, right, GT, GT scale (d = stored / scale), disparity range (depthcue-eval's)
SCENES = [
    ("middlebury2001/tsukuba", "imL.png", "imR.png", "groundtruth.png", 16, 16),
    ("middlebury2001/venus", "imL.png", "imR.png", "groundtruth.png", 8, 32),
    ("middlebury2003/cones", "im2.png", "im6.png", "disp2.png", 4, 64),
    ("middlebury2003/teddy", "im2.png", "im6.png", "disp2.png", 4, 64),
    ("middlebury2005/Art", "view1.png", "view5.png", "disp1.png", 3, 96),
    ("middlebury2005/Books", "view1.png", "view5.png", "disp1.png", 3, 96),
    ("middlebury2005/Dolls", "view1.png", "view5.png", "disp1.png", 3, 96),
    ("middlebury2005/Laundry", "view1.png", "view5.png", "disp1.png", 3, 96),
    ("middlebury2005/Reindeer", "view1.png", "view5.png", "disp1.png", 3, 96),
    ("middlebury2006/Cloth3", "view1.png", "view5.png", "disp1.png", 2, 128),
    ("middlebury2014/Motorcycle", "im0.png", "im1.png", "disp0GT.pfm", 1, 80),
    ("opencv_aloe", "aloeL.jpg", "aloeR.jpg", "disp1.png", 2, 128),
]


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind != b"Pf":
            raise ValueError(f"{path}: not a grey PFM ({kind!r})")
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    return np.flipud(data.reshape(h, w)).astype(np.float64)


def gt_disparity(path, scale):
    """The ground truth in px, NaN where missing (0 in PNG, inf in PFM)."""
    if path.endswith(".pfm"):
        d = read_pfm(path)
        d[~np.isfinite(d)] = np.nan
    else:
        img = Image.open(path)
        # Palette PNGs (Tsukuba's, Aloe's GT) hold grey levels in the palette, not the index.
        if img.mode in ("P", "RGB", "RGBA", "LA"):
            img = img.convert("L")
        d = np.asarray(img).astype(np.float64)
        d[d == 0] = np.nan
    return d / scale


def lab(rgb8):
    a = rgb8.astype(np.float64) / 255.0
    a = np.where(a <= 0.04045, a / 12.92, ((a + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124564, 0.3575761, 0.1804375],
                  [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = a @ m.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 216 / 24389, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def compare(a_path, b_path, mask):
    """PSNR, mean dE and the share above dE 10 over every pixel, and (gt_*) over `mask`."""
    a = np.asarray(Image.open(a_path).convert("RGB"))
    b = np.asarray(Image.open(b_path).convert("RGB"))
    if a.shape != b.shape:
        raise ValueError(f"{a_path} is {a.shape}, {b_path} is {b.shape}")
    if mask.shape != a.shape[:2]:
        raise ValueError(f"the GT is {mask.shape}, the renders {a.shape[:2]}")
    se = ((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean(-1)
    de = np.sqrt(((lab(a) - lab(b)) ** 2).sum(-1))
    rec = {}
    for prefix, sel in (("", np.ones_like(mask)), ("gt_", mask)):
        mse = se[sel].mean()
        rec[prefix + "psnr_db"] = float("inf") if mse == 0 else float(10 * np.log10(255.0 ** 2 / mse))
        rec[prefix + "de_mean"] = float(de[sel].mean())
        rec[prefix + "de_over10_percent"] = float(100 * (de[sel] > 10).mean())
    rec["gt_pixels_percent"] = float(100 * mask.mean())
    return rec


def halve(src, dst):
    a = np.asarray(Image.open(src)).astype(np.float64)
    h, w = a.shape[0] // 2 * 2, a.shape[1] // 2 * 2
    a = a[:h, :w]
    a = np.floor((a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2] + 2) / 4)
    Image.fromarray(a.astype(np.uint8)).save(dst)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--render", required=True, help="a depthcue-render binary")
    ap.add_argument("--data", required=True, help="the shared stereo folder")
    ap.add_argument("--scenes", default="", help="comma-separated substrings of scene names (default: all)")
    ap.add_argument("--json", default="", help="write the records here too")
    ap.add_argument("--keep", default="", help="keep the renders in this folder")
    ap.add_argument("--truth-render", default="", help="render the ground truth with this binary instead")
    ap.add_argument("extra", nargs="*", help="more depthcue-render options (after --)")
    args = ap.parse_args()
    wanted = [s for s in args.scenes.split(",") if s]
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = args.keep or tmp
        os.makedirs(out_dir, exist_ok=True)
        for name, left, right, gt, scale, ndisp in SCENES:
            if wanted and not any(w in name for w in wanted):
                continue
            d = os.path.join(args.data, name)
            left, right, gt = (os.path.join(d, f) for f in (left, right, gt))
            if name == "opencv_aloe":
                hl, hr = (os.path.join(tmp, f"aloe_{k}.png") for k in ("l", "r"))
                halve(left, hl)
                halve(right, hr)
                left, right = hl, hr
            disp = gt_disparity(gt, scale)
            focus = float(np.nanmedian(disp))
            tag = name.replace("/", "_")
            sgm_png = os.path.join(out_dir, f"{tag}_sgm.png")
            gt_png = os.path.join(out_dir, f"{tag}_gt.png")
            common = ["--left", left, "--focus-disparity", f"{focus:.6g}", "--backend", "cpu"] + args.extra
            runs = [
                (args.render, common + ["--right", right, "--stereo-backend", "reference",
                                        "--num-disparities", str(ndisp), "--out", sgm_png]),
                (args.truth_render or args.render,
                 common + ["--disparity", gt, "--disparity-scale", str(scale), "--out", gt_png]),
            ]
            for binary, r in runs:
                p = subprocess.run([binary] + r, capture_output=True, text=True, timeout=600)
                if p.returncode != 0:
                    sys.exit(f"render_against_gt.py: {name}: depthcue-render failed ({p.returncode}): "
                             f"{p.stderr.strip()[-400:]}")
            rec = {"scene": name, "focus_disparity": focus, "num_disparities": ndisp,
                   "render": args.render, "truth_render": args.truth_render or args.render}
            rec.update(compare(sgm_png, gt_png, np.isfinite(disp)))
            records.append(rec)
            print(f"{name:28s} focus {focus:6.2f}  PSNR {rec['psnr_db']:6.2f} dB  mean dE {rec['de_mean']:5.3f}"
                  f"  dE>10 {rec['de_over10_percent']:5.2f} %  |  GT pixels ({rec['gt_pixels_percent']:5.1f} %):"
                  f" {rec['gt_psnr_db']:6.2f} dB  {rec['gt_de_mean']:5.3f}  {rec['gt_de_over10_percent']:5.2f} %",
                  flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(records, f, indent=1)


if __name__ == "__main__":
    main()
