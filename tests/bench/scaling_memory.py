#!/usr/bin/python3
"""Thread scaling and peak memory (issue 11, items 6(d) and 6(e)).

Thread scaling 1 -> 2: `photongate survey` (simulate + detect + points in memory) and
`photongate simulate` (to a cube) on the reference Geiger-mode survey (gmapd_survey.py: 32x32
pixels, hills DEM of ~1 M triangles) and on the peer survey's flat plane (peer_survey.py, single
pixel, 100 kHz): wall time with --threads 1 and 2 and the ratio.

Peak memory (the process's maximum resident set, /usr/bin/time %M): against the number of
pulses (`photongate survey` of the peer flat plane, 10^4 ... 10^6 pulses) and against the DEM
size (`photongate simulate` of the reference survey, 100 pulses, DEMs of 250^2 ... 1414^2 cells
of 1 m loaded whole, 2 triangles a cell).

  /usr/bin/python3 tests/bench/scaling_memory.py [--part threads|memory|both] [--max-pulses 1000000]

One JSON line per measurement. Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, os, subprocess, sys, tempfile, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gmapd_survey  # noqa: E402
import peer_survey  # noqa: E402

PG = gmapd_survey.PG
ROOT = gmapd_survey.ROOT


def run(cmd, cwd):
    """Wall seconds and peak resident MiB of one command."""
    t0 = time.monotonic()
    out = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr}")
    return wall, int(out.stderr.strip().splitlines()[-1]) / 1024.0


def gmapd_detector():
    return os.path.join(ROOT, "examples", "detectors", "gmapd_32x32.json")


def peer_files(tmp, seconds):
    json.dump(peer_survey.scene(0.0, seconds), open(os.path.join(tmp, "scene.json"), "w"))
    json.dump(peer_survey.detector("peak"), open(os.path.join(tmp, "det.json"), "w"))
    return "scene.json", "det.json"


def threads_part(a):
    with tempfile.TemporaryDirectory() as tmp:
        dem = os.path.join(tmp, "hills.tif")
        gmapd_survey.write_hills(dem, 710)
        json.dump(gmapd_survey.scene(dem, a.gmapd_pulses, 710), open(os.path.join(tmp, "scene.json"), "w"))
        for chain in ("survey", "simulate"):
            res = {}
            for t in (1, 2):
                cmd = ([PG, "survey", "scene.json", "--detector", gmapd_detector(), "-o", "p.las"] if chain == "survey"
                       else [PG, "simulate", "scene.json", "-o", "c.h5"]) + ["--threads", str(t), "--overwrite", "-q"]
                res[t] = run(cmd, tmp)[0]
            print(json.dumps({"bench": "thread_scaling", "scene": "gmapd", "chain": chain, "pulses": a.gmapd_pulses,
                              "wall_s": {"1": res[1], "2": res[2]}, "speedup_1_to_2": res[1] / res[2]}), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        sc, det = peer_files(tmp, a.peer_seconds)
        pulses = int(round(a.peer_seconds * 100000))
        for chain in ("survey", "simulate"):
            res = {}
            for t in (1, 2):
                cmd = ([PG, "survey", sc, "--detector", det, "-o", "p.las"] if chain == "survey"
                       else [PG, "simulate", sc, "-o", "c.h5"]) + ["--threads", str(t), "--overwrite", "-q"]
                res[t] = run(cmd, tmp)[0]
            print(json.dumps({"bench": "thread_scaling", "scene": "peer_flat", "chain": chain, "pulses": pulses,
                              "wall_s": {"1": res[1], "2": res[2]}, "speedup_1_to_2": res[1] / res[2]}), flush=True)


def memory_part(a):
    with tempfile.TemporaryDirectory() as tmp:
        pulses = 10000
        while pulses <= a.max_pulses:
            sc, det = peer_files(tmp, pulses / 100000.0)
            wall, mib = run([PG, "survey", sc, "--detector", det, "-o", "p.las", "--overwrite", "-q"], tmp)
            print(json.dumps({"bench": "peak_memory", "vs": "pulses", "chain": "survey", "scene": "peer_flat",
                              "pulses": pulses, "peak_mib": mib, "wall_s": wall,
                              "las_mb": os.path.getsize(os.path.join(tmp, "p.las")) / 1e6}), flush=True)
            pulses *= 10
    for cells in (250, 500, 1000, 1414):
        with tempfile.TemporaryDirectory() as tmp:
            dem = os.path.join(tmp, "hills.tif")
            gmapd_survey.write_hills(dem, cells)
            json.dump(gmapd_survey.scene(dem, 100, cells), open(os.path.join(tmp, "scene.json"), "w"))
            wall, mib = run([PG, "simulate", "scene.json", "-o", "c.h5", "--overwrite", "-q"], tmp)
            print(json.dumps({"bench": "peak_memory", "vs": "dem", "chain": "simulate", "scene": "gmapd",
                              "dem_cells": cells * cells, "triangles": 2 * (cells - 1) ** 2, "pulses": 100,
                              "peak_mib": mib, "wall_s": wall}), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=("threads", "memory", "both"), default="both")
    ap.add_argument("--gmapd-pulses", type=int, default=500)
    ap.add_argument("--peer-seconds", type=float, default=2.0)
    ap.add_argument("--max-pulses", type=int, default=1000000)
    a = ap.parse_args()
    if a.part in ("threads", "both"):
        threads_part(a)
    if a.part in ("memory", "both"):
        memory_part(a)


if __name__ == "__main__":
    main()
