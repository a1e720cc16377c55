#!/usr/bin/python3
"""What a scene that uses none of a feature pays for it (issue 12, item 6): runs `photongate
simulate` on scenes without mirrors, non-Lambertian materials, the sun or atmospheric backscatter, with two builds in
turn (this one, and a baseline build given by --baseline, e.g. a worktree of the commit before
the feature), --repeats times each, interleaved so machine load hits both alike, and prints one
JSON line per scene: the median wall time of each build and their ratio (this / baseline), and
whether the two cubes hold the same counts.

  /usr/bin/python3 tests/bench/feature_cost.py --baseline /tmp/base/build/release/apps/photongate
                                                [--repeats 5] [--threads 2] [--scenes peer_flat,demo_400,house]

Scenes: the peer survey's flat plane (1 s of 100 kHz single-pixel pulses: the photon-free
direct path), the demo over hills and buildings (its first 400 pulses: photons, the indirect
pass, shadow rays) and the house (two 400 000-photon pulses: the forward pass dominates).

Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, os, statistics, subprocess, sys, tempfile, time

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PG = os.path.join(ROOT, "build", "release", "apps", "photongate")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_survey  # noqa: E402


def run(pg, scene, out, threads, extra):
    t = time.perf_counter()
    subprocess.run([pg, "simulate", scene, "-o", out, "--overwrite", "--quiet", "--threads", str(threads)] + extra,
                   check=True, cwd=os.path.dirname(scene))
    return time.perf_counter() - t


def total_counts(path):
    with h5py.File(path, "r") as f:
        return float(np.sum(f["cube/values"][...], dtype=np.float64))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", required=True, help="photongate binary of the baseline build")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenes", default="peer_flat,demo_400,house", help="comma-separated subset")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        peer = os.path.join(tmp, "peer.json")
        with open(peer, "w") as f:
            json.dump(peer_survey.scene(0.0, 1.0), f)
        scenes = [("peer_flat", peer, []),
                  ("demo_400", os.path.join(ROOT, "examples", "demo", "scene.json"),
                   ["--set", "tasks=[{\"start_s\": 0.0, \"pulses\": 400}]"]),
                  ("house", os.path.join(ROOT, "examples", "house", "scene.json"), [])]
        for name, scene, extra in scenes:
            if name not in a.scenes.split(","):
                continue
            times = {"this": [], "baseline": []}
            outs = {k: os.path.join(tmp, f"{name}_{k}.h5") for k in times}
            for _ in range(a.repeats):
                for k, pg in (("this", PG), ("baseline", a.baseline)):
                    times[k].append(run(pg, scene, outs[k], a.threads, extra))
            this, base = statistics.median(times["this"]), statistics.median(times["baseline"])
            c_this, c_base = total_counts(outs["this"]), total_counts(outs["baseline"])
            print(json.dumps({"scene": name, "this_s": round(this, 3), "baseline_s": round(base, 3),
                              "ratio": round(this / base, 4),
                              "spread_this_s": [round(min(times["this"]), 3), round(max(times["this"]), 3)],
                              "spread_baseline_s": [round(min(times["baseline"]), 3), round(max(times["baseline"]), 3)],
                              "counts_relative_difference": (c_this - c_base) / c_base if c_base else None}),
                  flush=True)


if __name__ == "__main__":
    main()
