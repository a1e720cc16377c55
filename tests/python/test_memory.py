"""Peak memory of simulate and detect against the number of pulses (issue 13, item 6): a single-
pixel survey of 40 000 and of 400 000 pulses (10x). A stage that kept a per-pulse record in
memory would grow by at least the pulse table, 312 bytes a pulse (sizeof(PulseRecord)), 112 MB
here; the streamed stages must grow by less than a third of that. What growth remains (HDF5's
chunk caches filling to their 1 MiB per dataset, glibc's arenas) is bounded, but it is not zero at
these sizes, so this checks "no per-pulse state", not a constant resident set. The peak is the
child's own maximum resident set (os.wait4).

Also peak memory against the gate's length: a 10 ms gate of 1 ns bins (1e7 bins, the cap) on
two workers, against a 20 us one. The node grid of such a gate is ~48 bytes a bin a worker, 0.9 GB
on two; it is zero-paged (sim/core/zero_pages.h), so only what the returns reach is resident.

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


    def test_a_long_gate_costs_what_its_returns_reach(self):
        def gated(stop_ns):
            s = scene(4)
            s["instrument"]["receiver"]["focal_plane"] = {"rows": 4, "cols": 4, "ifov_urad": 200}
            s["instrument"]["gate"] = {"mode": "fixed", "start_ns": 0, "stop_ns": stop_ns,
                                       "delta_ns": 1}
            s["platform"]["static"]["position_enu_m"] = [0, 0, 1000]
            s["simulation"]["photons_per_pulse"] = 20000
            return s
        with tempfile.TemporaryDirectory() as tmp:
            peaks = {}
            for stop_ns in (2e4, 1e7):
                with open(os.path.join(tmp, "g.json"), "w") as f:
                    json.dump(gated(stop_ns), f)
                peaks[stop_ns] = peak_mib([BINARY, "simulate", "g.json", "-o", "g.h5", "-q",
                                           "--overwrite", "--threads", "2"], tmp)
            # Committed, the two workers' node grids and bins would add 2 x 48 B x 1e7 = 915 MiB.
            growth = peaks[1e7] - peaks[2e4]
            print(f"simulate: peak {peaks[2e4]:.1f} MiB with a 20 us gate, {peaks[1e7]:.1f} MiB "
                  f"with a 10 ms one (+{growth:.1f} MiB; committed grids: +915 MiB)")
            self.assertLess(growth, 100.0)


if __name__ == "__main__":
    unittest.main()
