#!/usr/bin/python3
"""A notebook-style sweep from Python: the study example's flat-terrain pipeline flown at several
altitudes, each run through photongate.run with a config dict, its report read back, and RMSEz
(measured and the error budget's prediction) plotted against altitude with matplotlib.

  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/sweep_altitude.py [-o out/py_sweep]

About 1 minute on 2 cores (four runs of ~800 pulses). Writes OUT/rmse_vs_altitude.png and prints
one line per run.
"""
import argparse
import json
import os
import re

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import photongate as pg  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.dirname(HERE)


def load_commented_json(path):
    """The examples' JSON files carry // comments, which photongate allows and json does not."""
    with open(path) as f:
        return json.loads(re.sub(r"^\s*//.*$", "", f.read(), flags=re.M))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--output", default="out/py_sweep")
    ap.add_argument("--altitudes", type=float, nargs="+", default=[300, 500, 800, 1200])
    a = ap.parse_args()

    study = os.path.join(EXAMPLES, "study")
    scene = load_commented_json(os.path.join(study, "scene.json"))
    scene["scene"]["geometry"][0]["path"] = os.path.join(study, "flat_dem.tif")
    pipeline = load_commented_json(os.path.join(study, "pipeline.json"))
    pipeline["detector"] = os.path.join(EXAMPLES, "detectors", "linear_waveform.json")

    rows = []
    for h in a.altitudes:
        scene["platform"]["flight_lines"][0]["start_enu_m"][2] = h
        pipeline["scene"] = scene
        out = os.path.join(a.output, f"alt_{int(h)}")
        result = pg.run(pipeline, out)
        report, budget = result["report"], result["manifest"]["error_budget"]
        rows.append((h, report["rmse_m"], budget["predicted_rmse_m"]))
        print(f"altitude {h:6.0f} m: RMSEz {report['rmse_m']:.4f} m (error budget {budget['predicted_rmse_m']:.4f} m), "
              f"bias {report['bias_m']:+.4f} m -> {out}")

    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.plot([r[0] for r in rows], [r[1] for r in rows], "o-", label="measured RMSEz")
    ax.plot([r[0] for r in rows], [r[2] for r in rows], "s--", label="error budget")
    ax.set_xlabel("altitude above the plane (m)")
    ax.set_ylabel("DEM RMSEz (m)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png = os.path.join(a.output, "rmse_vs_altitude.png")
    fig.savefig(png)
    print("wrote", png)


if __name__ == "__main__":
    main()
