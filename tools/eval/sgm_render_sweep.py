#!/usr/bin/python3
"""Runs depthcue-eval once per variant of our SGM's parameters (--sgm) and tables, per
variant, the render fidelity of the refined map against a baseline, and whether the
refined map keeps the refinement's rules (bad-2.0 over all pixels below raw's and the
fill's, the edge band no worse than raw's, 100 % dense).

  tools/eval/sgm_render_sweep.py --eval build/tools/eval/depthcue-eval --data ../shared/data/stereo \\
      --baseline old.json [--jobs 2] [--refine fill_median] VARIANT...

VARIANT: "default" (SgmParams{}) or a --sgm list, e.g. p2=200 or p1=16,lr_max_diff=1.
--baseline: render_against_gt.py's JSON for the code the target was set on (its
de_mean per scene); the target is a ratio <= 0.5 on every scene of it. The ratio divides
depthcue-eval's mean dE (the pipeline's own sRGB -> CIELAB) by render_against_gt.py's
(numpy's): the two agree to about 0.01 dE on the same renders (docs/STEREO_EVAL.md), so a
ratio within 0.01 of 0.5 is borderline.
Prints a Markdown table: per variant, the number of scenes meeting the target, the mean
and the largest ratio, the mean bad-2.0 of the refined map over the scenes evaluated, how
many of them keep the rules (density as depthcue-eval prints it, to 1e-6; a scene
without a GT depth edge has no edge band and is judged on the other rules), and every
scene's ratio.
"""
import argparse
import concurrent.futures
import json
import subprocess
import sys


def run(args, variant):
    cmd = [args.eval, "--data", args.data, "--backend", "reference", "--refine", args.refine,
           "--render-fidelity", "--json"]
    if variant != "default":
        cmd += ["--sgm", variant]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if p.returncode != 0:
        raise RuntimeError(f"{variant}: depthcue-eval failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    return json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--eval", required=True, help="a depthcue-eval binary")
    ap.add_argument("--data", required=True, help="the shared stereo folder")
    ap.add_argument("--baseline", required=True, help="render_against_gt.py --json of the baseline code")
    ap.add_argument("--refine", default="fill_median", help="one refine mode (default fill_median)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("variants", nargs="+")
    args = ap.parse_args()
    base = {r["scene"]: r["de_mean"] for r in json.load(open(args.baseline))}
    try:
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as ex:
            results = list(ex.map(lambda v: run(args, v), args.variants))
    except RuntimeError as e:
        sys.exit(f"sgm_render_sweep.py: {e}")
    scenes = sorted(base)
    print("| variant | met (of %d) | mean ratio | largest (scene) | mean bad-2.0 all (%%) | rules kept | %s |"
          % (len(scenes), " | ".join(s.split("/")[-1] for s in scenes)))
    print("|---|---:|---:|---|---:|---:|" + "---:|" * len(scenes))
    for v, recs in zip(args.variants, results):
        by = {(r["scene"], r["map"]): r for r in recs}
        ratios = {}
        b2, kept = [], 0
        for (scene, m), r in by.items():
            if m != "refined":
                continue
            raw, fill = by[(scene, "raw")], by[(scene, "filled")]
            b2.append(r["bad2_all"])
            edge_ok = "edge_bad2" not in raw or r.get("edge_bad2", 2.0) <= raw["edge_bad2"]
            kept += (r["bad2_all"] < raw["bad2_all"] and r["bad2_all"] < fill["bad2_all"] and edge_ok
                     and r["density"] >= 1.0)
            if scene in base:
                ratios[scene] = r["render_de_mean"] / base[scene]
        missing = [s for s in scenes if s not in ratios]
        if missing:
            sys.exit(f"sgm_render_sweep.py: {v}: no record for {', '.join(missing)}")
        worst = max(ratios, key=ratios.get)
        print(f"| {v} | {sum(q <= 0.5 for q in ratios.values())} | {sum(ratios.values()) / len(ratios):.3f} "
              f"| {ratios[worst]:.2f} ({worst.split('/')[-1]}) | {100 * sum(b2) / len(b2):.2f} | {kept} of {len(b2)} | "
              + " | ".join(f"{ratios[s]:.2f}" for s in scenes) + " |", flush=True)


if __name__ == "__main__":
    main()
