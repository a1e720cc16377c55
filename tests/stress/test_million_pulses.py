"""A run of a million pulses (issue 13, item 1), spaceborne so that the sums are hard: each
return arrives 3.34 ms after emission with a 20 ps spread. `photongate info --json` must pool
the million pulses' counts and arrival moments to what exact arithmetic gives from the
per-pulse values it prints (math.fsum, and a two-pass spread), and hold memory that does not
grow with the pulses (it streams the table and the JSON). Label `slow` (about 20 s).

  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/stress/test_million_pulses.py -v
"""
import json
import math
import os
import resource
import subprocess
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
PULSES = 1_000_000

SCENE = {
    "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
              "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1],
                            "half_size_m": 200, "material": "m"}],
              "materials": {"m": {"brdf": "lambertian", "reflectance": 0.3}}},
    "instrument": {"source": {"pulse_energy_uj": 50, "pulse_fwhm_ns": 0.05, "divergence_mrad": 0.0175,
                              "prf_hz": 10000},
                   "receiver": {"aperture_diameter_m": 0.8,
                                "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 60}},
                   "gate": {"start_ns": 3335635, "stop_ns": 3335645, "delta_ns": 0.001}},
    "platform": {"static": {"position_enu_m": [0, 0, 500000]}},
    "tasks": [{"start_s": 0.0, "pulses": PULSES}],
    "simulation": {"photons_per_pulse": 1000, "seed": 3},
}


class MillionPulses(unittest.TestCase):
    def test_info_pools_a_million_spaceborne_pulses_exactly_in_bounded_memory(self):
        with tempfile.TemporaryDirectory(prefix="photongate_million_") as d:
            scene = os.path.join(d, "scene.json")
            with open(scene, "w") as f:
                json.dump(SCENE, f)
            cube = os.path.join(d, "cube.h5")
            r = subprocess.run([BINARY, "simulate", scene, "-o", cube, "-q", "--no-journal"],
                               capture_output=True, text=True, timeout=1200)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            out = os.path.join(d, "info.json")
            with open(out, "w") as f:
                r = subprocess.run([BINARY, "info", "--json", cube], stdout=f, stderr=subprocess.PIPE,
                                   text=True, timeout=1200)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
            # The pulses, one a line, read one at a time; then the rest of the object.
            totals, means, stds = [], [], []
            rest = []
            with open(out) as f:
                self.assertEqual(f.readline().strip(), "{")
                self.assertEqual(f.readline().strip(), '"pulses": [')
                for line in f:
                    s = line.strip()
                    if s.startswith("],"):
                        break
                    p = json.loads(s.rstrip(","))
                    totals.append(p["total_counts"])
                    means.append(p["mean_arrival_s"])
                    stds.append(p["arrival_std_s"])
                rest = json.loads("{" + f.read())
        self.assertEqual(len(totals), PULSES)
        self.assertEqual(rest["n_pulses"], PULSES)
        w = math.fsum(totals)
        self.assertAlmostEqual(rest["total_counts"] / w, 1.0, delta=1e-12)
        self.assertAlmostEqual(rest["mean_counts_per_pulse"] / (w / PULSES), 1.0, delta=1e-12)
        # Exact pooled moments: the mean by fsum, the spread about it in two passes.
        mean = math.fsum(t * m for t, m in zip(totals, means)) / w
        m2 = math.fsum(t * (s * s + (m - mean) ** 2) for t, m, s in zip(totals, means, stds))
        sd = math.sqrt(m2 / w)
        self.assertGreater(sd, 1e-11)
        self.assertLess(sd, 1e-10)
        self.assertAlmostEqual(rest["mean_arrival_s"], mean, delta=1e-15)
        self.assertAlmostEqual(rest["arrival_std_s"] / sd, 1.0, delta=1e-6)
        # What the textbook formula makes of it (the case is a hard one): far off.
        naive_mean = sum(t * m for t, m in zip(totals, means)) / w
        naive_var = sum(t * (s * s + m * m) for t, m, s in zip(totals, means, stds)) / w - naive_mean ** 2
        self.assertGreater(abs(math.sqrt(max(0.0, naive_var)) / sd - 1.0), 0.05)
        # Memory: a pulse table in memory would be 312 MB, the JSON of a million pulses 2 GB; the
        # largest child (simulate or info) held at most 300 MiB (measured: ~150 and ~110 MiB).
        self.assertLess(peak_mib, 300.0)


if __name__ == "__main__":
    unittest.main()
