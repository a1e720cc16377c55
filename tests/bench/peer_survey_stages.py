#!/usr/bin/python3
"""Cost per pulse of `photongate detect` and `photongate points` on the peer survey
(tests/bench/peer_survey.py's scene and detector), timed on their own: the cube of each plane
is simulated once into --work (and reused if it is already there), then detect and points run
--reps times each. Prints one JSON line per plane: wall and CPU (user + sys of the child) µs
per pulse of every repetition, and the range error of every pulse's return against the known
plane (mean, std, NMAD = 1.4826·median|e − median e|, and the count beyond 50 mm, which
dominates the std: single early electrons in the pulse's leading tail).

  /usr/bin/python3 tests/bench/peer_survey_stages.py [--seconds 1] [--reps 3] [--threads 2]
      [--work /tmp/peer_stages] [--photongate build/release/apps/photongate] [--seed 1]

--photongate lets two builds be compared on the same cubes. Not part of the test run.
"""
import argparse, json, os, subprocess, sys, time

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_survey as ps  # noqa: E402


def timed(cmd, cwd):
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    if status != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}")
    return time.monotonic() - t0, ru.ru_utime + ru.ru_stime


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--discriminator", default="peak")
    ap.add_argument("--seed", type=int, default=1, help="detector seed")
    ap.add_argument("--work", default="/tmp/peer_stages")
    ap.add_argument("--photongate", default=ps.PG)
    a = ap.parse_args()
    pg = os.path.abspath(a.photongate)
    os.makedirs(a.work, exist_ok=True)
    det = ps.detector(a.discriminator, "shot")  # the figures in docs/performance.md were measured with it
    det["seed"] = a.seed
    tag = f"{os.path.basename(pg)}_s{a.seed}"
    det_json = os.path.join(a.work, f"det_{tag}.json")
    json.dump(det, open(det_json, "w"))
    for tilt in (0.0, 20.0):
        cube = os.path.join(a.work, f"cube_{a.seconds:g}s_{tilt:g}deg.h5")
        if not os.path.exists(cube):
            scene = os.path.join(a.work, f"scene_{a.seconds:g}s_{tilt:g}deg.json")
            json.dump(ps.scene(tilt, a.seconds), open(scene, "w"))
            timed([pg, "simulate", scene, "-o", cube, "--threads", str(a.threads), "--quiet"], a.work)
        n = int(h5py.File(cube, "r").attrs["n_pulses"])
        out_det = os.path.join(a.work, f"det_{tag}_{tilt:g}deg.h5")
        out_las = os.path.join(a.work, f"points_{tag}_{tilt:g}deg.las")
        rows = {"detect": [], "points": []}
        for _ in range(a.reps):
            rows["detect"].append(timed([pg, "detect", cube, "--detector", det_json, "-o", out_det, "--threads",
                                         str(a.threads), "--quiet", "--overwrite"], a.work))
            rows["points"].append(timed([pg, "points", out_det, "-o", out_las, "--quiet", "--overwrite"], a.work))
        er, _, _ = ps.range_errors(out_det, tilt)
        rec = {"bench": "peer_survey_stages", "photongate": pg, "tilt_deg": tilt, "pulses": n, "threads": a.threads,
               "detector_seed": a.seed}
        for k, v in rows.items():
            rec[k + "_wall_us_per_pulse"] = [round(w / n * 1e6, 2) for w, _ in v]
            rec[k + "_cpu_us_per_pulse"] = [round(c / n * 1e6, 2) for _, c in v]
        rec["range_error_mm"] = {"mean": round(float(er.mean() * 1e3), 3), "std": round(float(er.std() * 1e3), 3),
                                 "nmad": round(float(1.4826 * np.median(np.abs(er - np.median(er))) * 1e3), 3),
                                 "beyond_50mm": int((np.abs(er) > 0.05).sum()), "points": int(len(er))}
        print(json.dumps(rec))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
