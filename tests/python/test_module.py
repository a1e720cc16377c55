"""The Python module (apps/python; docs/python.md): the stages and a pipeline run from dicts,
their files read back into numpy arrays, and errors raised with the CLI's own messages.

Run by ctest (label python) with PYTHONPATH at build/release/python:
  PYTHONPATH=build/release/python /usr/bin/python3 tests/python/test_module.py -v
"""
import json
import os
import re
import subprocess
import tempfile
import unittest

import numpy as np

import photongate as pg

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
LINEAR = os.path.join(ROOT, "examples", "detectors", "linear_waveform.json")


def small_scene():
    """The study example's flat survey (examples/study/scene.json) made small: 4x4 pixels at
    100 Hz, 1500 photons a pulse (a few hundred pulses over the two lines, 500 m up)."""
    study = os.path.join(ROOT, "examples", "study")
    with open(os.path.join(study, "scene.json")) as f:
        scene = json.loads(re.sub(r"^\s*//.*$", "", f.read(), flags=re.M))
    scene["scene"]["geometry"][0]["path"] = os.path.join(study, "flat_dem.tif")
    scene["instrument"]["source"]["prf_hz"] = 100
    scene["instrument"]["receiver"]["focal_plane"].update({"rows": 4, "cols": 4, "ifov_urad": 150})
    scene["simulation"]["photons_per_pulse"] = 1500
    return scene


ALTITUDE_M = 500.0  # the study example's flight lines (above the plane)


class Module(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="photongate_python_")
        cls.dir = cls.tmp.name

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.dir, name)

    def test_stages_from_dicts_and_their_files_as_arrays(self):
        cube_path = pg.simulate(small_scene(), self.path("cube.h5"))
        cube = pg.read_cube(cube_path)
        h = cube["header"]
        self.assertEqual((h["rows"], h["cols"]), (4, 4))
        n = h["n_pulses"]
        self.assertGreater(n, 100)
        self.assertEqual(cube["pulses"]["emission_time_s"].shape, (n,))
        self.assertEqual(cube["pulses"]["platform_position_enu_m"].shape, (n, 3))
        spans, values = cube["spans"], cube["values"]
        self.assertEqual(values.dtype, np.float32)
        self.assertEqual(int(spans["length"].sum()), values.size)
        # Each pulse's total is the sum of its values (the file's own record of it).
        per_pulse = np.zeros(n)
        for p, off, length in zip(spans["pulse"], spans["offset"], spans["length"]):
            per_pulse[p] += values[off:off + length].sum(dtype=np.float64)
        np.testing.assert_allclose(per_pulse, cube["pulses"]["total_counts"], rtol=1e-6)
        # The config as it was resolved, with the dict's values.
        self.assertEqual(h["config"]["instrument"]["source"]["prf_hz"], 100)

        det_path = pg.detect(cube_path, LINEAR, self.path("det.h5"))
        det = pg.read_detections(det_path)
        self.assertEqual(det["mode"], "linear")
        t = det["detections"]
        self.assertGreater(t["time_s"].size, n // 2)
        for k in ("pulse", "row", "col", "amplitude", "return_number", "label"):
            self.assertEqual(t[k].size, t["time_s"].size, k)
        # Times are the round trip from the altitude, calibrated, within the scan's slant range
        # (±12 degrees: at most 2.2 % longer) and the noise.
        nadir = 2 * ALTITUDE_M / 299792458.0
        self.assertTrue(np.all((t["time_s"] > nadir - 1e-8) & (t["time_s"] < 1.03 * nadir)), t["time_s"][:5])
        self.assertIn("method", det["calibration"])

        side = pg.points(det_path, self.path("points.las"))
        self.assertEqual(side["points"], t["time_s"].size)
        self.assertTrue(os.path.exists(self.path("points.las")))
        # The dict given is kept beside the output as the record of the run.
        self.assertTrue(os.path.exists(self.path("cube.h5.scene.json")))

    def test_a_pipeline_from_a_dict_returns_its_report(self):
        out = self.path("run")
        result = pg.run({"scene": small_scene(), "detector": LINEAR,
                         "dem": {"resolution_m": 2.0, "method": "tin", "all_points": True}}, out)
        report, manifest = result["report"], result["manifest"]
        self.assertEqual(report, pg.read_report(out))
        self.assertEqual(manifest, pg.read_json(os.path.join(out, "manifest.json")))
        self.assertTrue(manifest["complete"])
        self.assertGreater(report["rmse_m"], 0.0)
        self.assertLess(report["rmse_m"], 0.2)
        self.assertGreater(manifest["error_budget"]["predicted_rmse_m"], 0.0)
        with open(result["page"], encoding="utf-8") as f:  # the run's report page
            self.assertIn('data-json="report/report.json#/rmse_m"', f.read())
        # A second call re-uses every stage, as photongate run does.
        pg.run(pg.read_json(out + ".pipeline.json"), out)
        stages = pg.read_json(os.path.join(out, "manifest.json"))["stages"]
        self.assertEqual({s["status"] for s in stages.values()}, {"reused"})

    def test_each_call_starts_from_the_defaults(self):
        cube = pg.simulate(small_scene(), self.path("d_cube.h5"))
        det = pg.detect(cube, LINEAR, self.path("d_det.h5"))
        first = pg.points(det, self.path("d1.las"), signal_only=True)
        second = pg.points(det, self.path("d2.las"))
        self.assertTrue(first["signal_only"])
        self.assertFalse(second["signal_only"], "an option left out must not be the previous call's")

    def test_a_study_from_a_dict_runs_its_points_with_the_binary(self):
        pipeline = {"scene": small_scene(), "detector": LINEAR, "dem": {"resolution_m": 2.0, "method": "tin", "all_points": True}}
        pipeline_path = self.path("study_pipeline.json")
        with open(pipeline_path, "w") as f:
            json.dump(pipeline, f)
        rows = pg.study({"pipeline": os.path.relpath(pipeline_path), "parameters": {"detector.threshold_sigma": [6, 8]}},
                        self.path("study"))
        self.assertEqual(len(rows), 2)
        self.assertEqual({r["status"] for r in rows}, {"ok"}, rows)
        self.assertTrue(all(r["rmse_m"] > 0 for r in rows))

    def test_errors_are_the_clis_own(self):
        scene = small_scene()
        scene["instrument"]["source"]["divergence_mrad"] = -1
        with self.assertRaises(pg.ConfigError) as caught:
            pg.validate(scene)
        message = str(caught.exception)
        self.assertIn("instrument.source.divergence_mrad = -1", message)
        cli = subprocess.run([BINARY, "validate", os.path.abspath("validate.scene.json"), "-q"],
                             capture_output=True, text=True)
        self.assertEqual(cli.returncode, 1)
        self.assertEqual(cli.stderr.strip(), message)
        os.remove("validate.scene.json")

        with open(self.path("text.h5"), "w") as f:
            f.write("not hdf5")
        with self.assertRaises(pg.InputError) as caught:
            pg.read_cube(self.path("text.h5"))
        self.assertIn(self.path("text.h5"), str(caught.exception))
        with self.assertRaises(pg.InputError):
            pg.read_detections(self.path("missing.h5"))
        with self.assertRaises(pg.UsageError):
            pg.command("simulate")
        self.assertTrue(issubclass(pg.ConfigError, pg.PhotongateError))


if __name__ == "__main__":
    unittest.main()
