"""Peak memory of simulate and detect against the number of pulses (issue 13, item 6): a single-
pixel survey of 40 000 and of 400 000 pulses (10x). A stage that kept a per-pulse record in
memory would grow by at least the pulse table, 312 bytes a pulse (sizeof(PulseRecord)), 112 MB
here; the streamed stages must grow by less than a third of that. What growth remains (HDF5's
chunk caches filling to their 1 MiB per dataset, glibc's arenas) is bounded, but it is not zero at
these sizes, so this checks "no per-pulse state", not a constant resident set. The peak is the
child's own maximum resident set (os.wait4).

Run by ctest with PHOTONGATE_BINARY set:
  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/python/test_memory.py -v
"""
import json
import os
import subprocess
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
DETECTOR = os.path.join(ROOT, "examples", "detectors", "linear_waveform.json")
RECORD_BYTES = 312


def scene(pulses):
    return {
        "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
                  "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1],
                                "half_size_m": 100, "material": "soil"}],
                  "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}}},
        "instrument": {"source": {"wavelength_nm": 1064, "pulse_energy_uj": 1, "pulse_fwhm_ns": 2,
                                  "divergence_mrad": 0.5, "prf_hz": 100000},
                       "receiver": {"aperture_diameter_m": 0.1,
                                    "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 200}},
                       "gate": {"mode": "range_tracking", "window_ns": 20, "delta_ns": 0.5}},
        "platform": {"static": {"position_enu_m": [0, 0, 100]}},
        "tasks": [{"start_s": 0.0, "pulses": pulses}],
        "simulation": {"photons_per_pulse": 100, "seed": 1}}


def peak_mib(cmd, cwd):
    """Runs cmd; its exit code and its own peak resident set in MiB."""
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(p.pid, 0)
    err = p.stderr.read().decode()
    p.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({code}): {err[-2000:]}")
    return usage.ru_maxrss / 1024.0


class BoundedMemory(unittest.TestCase):
    def test_simulate_and_detect_hold_no_per_pulse_state(self):
        with tempfile.TemporaryDirectory() as tmp:
            peaks = {}
            for n in (40000, 400000):
                with open(os.path.join(tmp, f"s{n}.json"), "w") as f:
                    json.dump(scene(n), f)
                peaks[n] = {
                    "simulate": peak_mib([BINARY, "simulate", f"s{n}.json", "-o", f"c{n}.h5", "-q",
                                          "--threads", "2"], tmp),
                    "detect": peak_mib([BINARY, "detect", f"c{n}.h5", "--detector", DETECTOR, "-o",
                                        f"d{n}.h5", "-q", "--threads", "2"], tmp)}
            table_mib = (400000 - 40000) * RECORD_BYTES / 2**20
            for stage in ("simulate", "detect"):
                growth = peaks[400000][stage] - peaks[40000][stage]
                print(f"{stage}: peak {peaks[40000][stage]:.1f} MiB at 40 000 pulses, "
                      f"{peaks[400000][stage]:.1f} MiB at 400 000 (+{growth:.1f} MiB; a pulse table "
                      f"in memory: +{table_mib:.0f} MiB)")
                self.assertLess(growth, table_mib / 3, stage)


if __name__ == "__main__":
    unittest.main()
