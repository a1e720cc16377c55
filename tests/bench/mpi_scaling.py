#!/usr/bin/python3
"""MPI scaling of `photongate simulate` (issue 11, item 7): the same scene simulated by one
process with one thread, by one process with every core's thread, and by `mpirun -np N` with one
thread per rank; checks that every cube is the same bytes and prints one JSON line per scene
with the wall times and the throughput ratios.

  /usr/bin/python3 tests/bench/mpi_scaling.py [--scene gmapd|peer|both] [--ranks 2]
      [--pulses 2000] [--peer-seconds 2]

gmapd: the reference Geiger-mode survey of gmapd_survey.py (32x32 pixels, hills DEM of ~1 M
triangles, each rank reads the DEM and builds its BVH), `--pulses` pulses. peer: the peer
survey's flat plane (peer_survey.py), `--peer-seconds` s at 100 kHz. The ratio the target names
is `mpi_vs_one_rank` (N ranks of one thread against one rank of one thread); `mpi_vs_threads`
compares N ranks with one process using N threads on the same cores. Wall times include each
run's set-up; `*_after_setup` subtract the set-up logged by rank 0.

Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, os, re, subprocess, sys, tempfile, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gmapd_survey  # noqa: E402
import peer_survey  # noqa: E402

PG = gmapd_survey.PG
MPIRUN = ["mpirun", "--allow-run-as-root", "--oversubscribe"]


def timed(cmd, cwd):
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr}")
    m = re.search(r"wall ([0-9.]+) s \(setup ([0-9.]+) s", out.stdout + out.stderr)
    return wall, float(m.group(2)) if m else 0.0


def measure(name, scene, pulses, ranks, tmp):
    json.dump(scene, open(os.path.join(tmp, "scene.json"), "w"))
    base = [PG, "simulate", "scene.json", "--overwrite"]
    runs = {
        "one_rank_one_thread": base + ["-o", "a.h5", "--threads", "1"],
        "one_rank_threads": base + ["-o", "b.h5", "--threads", str(ranks)],
        "mpi": MPIRUN + ["-np", str(ranks)] + base + ["-o", "c.h5", "--threads", "1"],
    }
    res = {k: timed(cmd, tmp) for k, cmd in runs.items()}
    same = all(open(os.path.join(tmp, f), "rb").read() == open(os.path.join(tmp, "a.h5"), "rb").read()
               for f in ("b.h5", "c.h5"))
    wall = {k: v[0] for k, v in res.items()}
    after = {k: v[0] - v[1] for k, v in res.items()}
    return {"bench": "mpi_scaling", "scene": name, "pulses": pulses, "ranks": ranks, "cores": os.cpu_count(),
            "wall_s": wall, "wall_after_setup_s": after,
            "pulses_per_s": {k: pulses / v for k, v in wall.items()},
            "mpi_vs_one_rank": wall["one_rank_one_thread"] / wall["mpi"],
            "mpi_vs_one_rank_after_setup": after["one_rank_one_thread"] / max(1e-9, after["mpi"]),
            "mpi_vs_threads": wall["one_rank_threads"] / wall["mpi"],
            "byte_identical": same}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", choices=("gmapd", "peer", "both"), default="both")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--pulses", type=int, default=2000)
    ap.add_argument("--cells", type=int, default=710)
    ap.add_argument("--peer-seconds", type=float, default=2.0)
    a = ap.parse_args()
    if a.scene in ("gmapd", "both"):
        with tempfile.TemporaryDirectory() as tmp:
            dem = os.path.join(tmp, "hills.tif")
            gmapd_survey.write_hills(dem, a.cells)
            print(json.dumps(measure("gmapd", gmapd_survey.scene(dem, a.pulses, a.cells), a.pulses, a.ranks, tmp)),
                  flush=True)
    if a.scene in ("peer", "both"):
        with tempfile.TemporaryDirectory() as tmp:
            pulses = int(round(a.peer_seconds * 100000))
            print(json.dumps(measure("peer_flat", peer_survey.scene(0.0, a.peer_seconds), pulses, a.ranks, tmp)),
                  flush=True)


if __name__ == "__main__":
    main()
