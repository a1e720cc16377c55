"""The report pages (apps/pipeline/report_page.h) in a real browser: a run, a compare, a study and
a replicate each write report.html, and headless Chromium opens every one without errors,
decodes every image and shows the same numbers as the JSON files the page names
(check_report_page.py). Damaged copies of a page must fail the same check, so the check can fail.

Run by ctest (label integration) with PHOTONGATE_BINARY set:
  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/report/test_report_pages.py -v
"""
import base64
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import check_report_page as crp  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
STUDY_PIPELINE = os.path.join(ROOT, "examples", "study", "pipeline.json")
AUTZEN = os.path.join(ROOT, "tests", "data", "real", "autzen_trim.las")

# What every page of a kind must show (FILE#POINTER), beyond "every shown value is right".
RUN_REQUIRED = ["report/report.json#/" + k for k in
                ("rmse_m", "nmad_m", "bias_m", "p90_abs_m", "coverage", "density_pts_m2", "quality_level",
                 "slope_classes/0/rmse_m")] + \
               ["manifest.json#/error_budget/predicted_rmse_m", "manifest.json#/error_budget/this_run/predicted_rmse_m",
                "manifest.json#/error_budget/terms/0/sigma_z_m", "manifest.json#/stages/simulate/wall_s",
                "manifest.json#/stages/compare/status", "manifest.json#/inputs/0/path"]
COMPARE_REQUIRED = ["report.json#/" + k for k in ("rmse_m", "nmad_m", "bias_m", "p90_abs_m", "coverage", "quality_level",
                                                  "slope_classes/0/rmse_m")]


def photongate(*args):
    res = subprocess.run([BINARY, *args, "-q"], capture_output=True, text=True, timeout=900)
    if res.returncode != 0:
        raise AssertionError(f"photongate {' '.join(args)} failed ({res.returncode}):\n{res.stderr[-2000:]}")
    return res.stdout


def require_browser():
    if crp.chromium():
        return
    if os.environ.get("CI"):
        raise AssertionError("chromium is not installed (scripts/install-deps.sh installs it)")
    raise unittest.SkipTest("chromium is not installed (scripts/install-deps.sh installs it)")


class ReportPages(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        require_browser()
        cls.tmp = tempfile.TemporaryDirectory(prefix="photongate_report_")
        cls.dir = cls.tmp.name
        cls.run_dir = os.path.join(cls.dir, "run")
        photongate("run", STUDY_PIPELINE, "-o", cls.run_dir, "--figures", "svg,pdf")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def assertPagePasses(self, page, require=(), min_images=0):
        problems, found = crp.check(page, require, min_images)
        self.assertEqual(problems, [], f"{page}: {len(found['values'])} values, {len(found['images'])} images")
        return found

    def test_run_page(self):
        found = self.assertPagePasses(os.path.join(self.run_dir, "report.html"), RUN_REQUIRED, min_images=2)
        self.assertGreater(len(found["values"]), 80)
        # The pictures are the run's own PNGs, at their size.
        widths = sorted(im["w"] for im in found["images"])
        self.assertEqual(len(widths), 2)
        self.assertIn(720, widths)  # the histogram's; the map's follows the grid's shape

    def test_vector_figures_open_in_the_browser(self):
        # --figures svg,pdf: each figure also as SVG (which a browser draws) and PDF.
        rep = os.path.join(self.run_dir, "report")
        for stem in ("error_map", "error_histogram"):
            with open(os.path.join(rep, stem + ".pdf"), "rb") as f:
                self.assertEqual(f.read(5), b"%PDF-")
        with open(os.path.join(rep, "error_histogram.svg"), "rb") as f:
            svg = base64.b64encode(f.read()).decode()
        page = os.path.join(self.dir, "svg.html")
        with open(page, "w") as f:
            f.write(f'<!DOCTYPE html><html><head><title>svg</title></head><body>'
                    f'<img alt="histogram" src="data:image/svg+xml;base64,{svg}"></body></html>')
        found = self.assertPagePasses(page, min_images=1)
        self.assertEqual(found["images"][0]["w"], 720)

    def test_compare_page(self):
        out = os.path.join(self.dir, "compare")
        truth = os.path.join(ROOT, "examples", "study", "flat_dem.tif")
        photongate("compare", os.path.join(self.run_dir, "dem.tif"), "--truth", truth, "-o", out)
        self.assertPagePasses(os.path.join(out, "report.html"), COMPARE_REQUIRED + ["report.json#/dem"], min_images=2)

    def test_study_page(self):
        out = os.path.join(self.dir, "study")
        study = os.path.join(self.dir, "study.json")
        with open(study, "w") as f:
            json.dump({"pipeline": STUDY_PIPELINE, "parameters": {"scene.instrument.gate.delta_ns": [0.5, 1.0]}}, f)
        photongate("study", study, "-o", out)
        need = ["study.json#/points/1/parameters/scene.instrument.gate.delta_ns",
                "runs/000/report/report.json#/rmse_m", "runs/001/report/report.json#/rmse_m",
                "runs/001/manifest.json#/error_budget/predicted_rmse_m"]
        # The sweep plot and the run-time/Pareto plot.
        self.assertPagePasses(os.path.join(out, "report.html"), need, min_images=2)
        self.assertPagePasses(os.path.join(out, "runs", "001", "report.html"), RUN_REQUIRED, min_images=2)

    @unittest.skipUnless(os.path.exists(AUTZEN), AUTZEN + " absent")
    def test_replicate_page(self):
        out = os.path.join(self.dir, "replicate")
        photongate("replicate", AUTZEN, "-o", out, "--density-scale", "0.1")
        need = ["replicate_report.json#/" + k for k in
                ("density_pts_m2/real", "density_pts_m2/simulated", "return_number_fractions/0/simulated",
                 "cloud_to_cloud/real_to_simulated/median_m", "dem_difference/rmse_m", "dem_difference_open_ground/rmse_m")]
        # Returns, cloud-to-cloud, and the simulated DTM's error map.
        self.assertPagePasses(os.path.join(out, "report.html"), need, min_images=3)

    def test_damaged_pages_fail_the_check(self):
        with open(os.path.join(self.run_dir, "report.html"), encoding="utf-8") as f:
            good = f.read()
        with open(os.path.join(self.run_dir, "report", "report.json")) as f:
            rmse = json.load(f)["rmse_m"]
        shown = f"{rmse:.4f}"
        wrong = f"{rmse + 0.0002:.4f}"
        cases = {
            # One figure off by two in the last decimal shown.
            "number": (good.replace(f'data-json="report/report.json#/rmse_m" data-decimals="4">{shown}<',
                                    f'data-json="report/report.json#/rmse_m" data-decimals="4">{wrong}<', 1),
                       "report/report.json#/rmse_m: shown"),
            # A picture whose bytes are cut short.
            "image": (re.sub(r'(src="data:image/png;base64,)([A-Za-z0-9+/]{400})[^"]*"', r'\1\2"', good, count=1),
                      "image does not decode"),
            # Something fetched from outside the page (it must be readable offline).
            "fetch": (good.replace("</body>", '<img alt="remote" src="file:///nonexistent/remote.png"></body>'),
                      "image does not decode: 'remote'"),
            # A value the source does not have.
            "absent": (good.replace('data-json="report/report.json#/nmad_m"', 'data-json="report/report.json#/no_such_key"', 1),
                       "report/report.json#/no_such_key: shown"),
            # A script error.
            "script": (good.replace("</body>", "<script>undefined_function()</script></body>"), "page error"),
            # A stylesheet from outside the page (no image fails: only the policy sees it).
            "stylesheet": (good.replace("</head>", '<link rel="stylesheet" href="file:///etc/hostname"></head>'),
                           "must be self-contained"),
            # A required value shown as n/a (as if report.json had lost it).
            "required_na": (good.replace(f'data-json="report/report.json#/rmse_m" data-decimals="4">{shown}<',
                                         'data-json="report/report.json#/rmse_m_gone" data-decimals="4" '
                                         'data-null>n/a<'),
                            "report/report.json#/rmse_m: required on the page, not shown"),
            # A value whose source file is missing.
            "no_file": (good.replace('data-json="report/report.json#/nmad_m"',
                                     'data-json="report/no_such.json#/nmad_m"', 1),
                        "cannot be read"),
        }
        for name, (html, expect) in cases.items():
            self.assertNotEqual(html, good, name)
            page = os.path.join(self.run_dir, f"damaged_{name}.html")
            with open(page, "w", encoding="utf-8") as f:
                f.write(html)
            try:
                problems, _ = crp.check(page, RUN_REQUIRED if name != "absent" else ())
                self.assertTrue(any(expect in p for p in problems), f"{name}: {problems}")
            finally:
                os.remove(page)


if __name__ == "__main__":
    unittest.main()
