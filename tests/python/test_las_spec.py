"""photongate's LAS files against the independent specification check
(tests/support/las_spec_check.py): LAS 1.2 point formats 1 and 3 and LAS 1.4 formats 6, 7 and 8,
from a small detections file, with and without the truth-label extra bytes' description.

  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/python/test_las_spec.py -v
"""
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
sys.path.insert(0, os.path.join(ROOT, "tests", "support"))
import las_spec_check  # noqa: E402


def pg(*args):
    r = subprocess.run([BINARY, *args, "-q"], capture_output=True, text=True)
    if r.returncode:
        raise AssertionError(f"photongate {' '.join(args)}: {r.stderr}")


class LasSpec(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="photongate_las_spec_")
        d = cls.tmp.name
        cls.det = os.path.join(d, "det.h5")
        pg("simulate", os.path.join(ROOT, "examples", "flat_plane", "scene.json"), "--photons", "2000",
           "--set", "tasks[0].pulses=3", "-o", os.path.join(d, "cube.h5"))
        pg("detect", os.path.join(d, "cube.h5"), "--detector", os.path.join(ROOT, "examples", "detectors", "gmapd_32x32.json"),
           "-o", cls.det)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def check(self, name, *options):
        out = os.path.join(self.tmp.name, name)
        pg("points", self.det, "-o", out, *options)
        problems = las_spec_check.check(out)
        self.assertEqual(problems, [], "\n".join(problems))

    def test_las12_format1(self):
        self.check("f1.las", "--las-version", "1.2", "--point-format", "1")

    def test_las12_format3(self):
        self.check("f3.las", "--las-version", "1.2", "--point-format", "3")

    def test_las14_format6(self):
        self.check("f6.las")

    def test_las14_format7(self):
        self.check("f7.las", "--point-format", "7")

    def test_las14_format8(self):
        self.check("f8.las", "--point-format", "8")

    def test_the_check_has_teeth(self):
        # A file with one header field broken per case must be refused, naming that field.
        out = os.path.join(self.tmp.name, "good.las")
        pg("points", self.det, "-o", out)
        with open(out, "rb") as f:
            good = f.read()
        import struct
        cases = {"legacy_number_of_point_records": (107, "<I", 5), "header_size": (94, "<H", 227),
                 "x_scale_factor": (131, "<d", 0.0), "global_encoding": (6, "<H", 0),
                 "number_of_points_by_return": (255, "<Q", 1), "min/max_X": (179, "<d", 1e9)}
        for field, (off, fmt, value) in cases.items():
            b = bytearray(good)
            struct.pack_into(fmt, b, off, value)
            path = os.path.join(self.tmp.name, f"broken_{off}.las")
            with open(path, "wb") as f:
                f.write(b)
            problems = las_spec_check.check(path)
            self.assertTrue(any(field in p for p in problems), f"{field}: {problems}")


if __name__ == "__main__":
    unittest.main()
