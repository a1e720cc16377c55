#!/usr/bin/python3
"""Run time against error for both estimators (issue 11, item 6(a)), on the flat plane of
examples/flat_plane (32x32 pixels of 50 urad at 1000 m, 0.5 mrad Gaussian beam, rho 0.3):

  photon_map       photons per pulse 1e3 ... 1e6 (samples 2x2)
  direct_indirect  direct samples per pixel side 1, 2, 3, 4, 8 (no photons: the plane is planar)

For each setting, over PULSES pulses: the simulator's time per pulse (its own wall time less
set-up, 2 threads; and the serial cube writer's share of it), the per-pulse total count's relative error against the range equation,
the mean arrival time's error against 2R/c plus the footprint's extra path (as range, mm), and the per-pixel relative error
of every bright pixel (expected count >= 20 % of the brightest) against the beam's exact
per-pixel fraction, as RMS over pixels and pulses and as the worst pixel. One JSON line per
setting on stdout; with --plot FILE.png, error against time per pulse for both estimators.

  /usr/bin/python3 tests/bench/error_vs_time.py [--pulses 8] [--plot docs/img/error_vs_time.png]

Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, math, os, re, subprocess, sys, tempfile

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PG = os.path.join(ROOT, "build", "release", "apps", "photongate")
C = 299792458.0
H = 6.62607015e-34


def scene(estimator, pulses, photons=1000, n=2):
    sim = {"photons_per_pulse": photons, "seed": 1, "estimator": estimator}
    if estimator == "direct_indirect":
        sim["direct"] = {"samples_per_pixel_side": n}
    return {
        "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
                  "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1],
                                "half_size_m": 200, "material": "soil"}],
                  "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}}},
        "instrument": {"source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian",
                                  "pulse_fwhm_ns": 1.0, "beam_profile": "gaussian", "divergence_mrad": 0.5,
                                  "prf_hz": 20000},
                       "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                                    "focal_plane": {"rows": 32, "cols": 32, "ifov_urad": 50}},
                       "gate": {"start_ns": 6600, "stop_ns": 6750, "delta_ns": 0.1}},
        "platform": {"static": {"position_enu_m": [0, 0, 1000]}},
        "tasks": [{"start_s": 0.0, "pulses": pulses}],
        "simulation": sim,
    }


def expected_pixels():
    """Per-pixel expected counts: N0 T (rho/pi) A / R^2 x the Gaussian beam's fraction in the pixel
    (axis angles N(0, theta_d/2) in tangent coordinates; O(theta^2) ~ 1e-6 geometry left out)."""
    n0 = 10e-6 * 1064e-9 / (H * C)
    area = math.pi * 0.05 ** 2
    k = n0 * 0.8 * (0.3 / math.pi) * area / 1000.0 ** 2
    s = 0.5 * 0.5e-3 * math.sqrt(2)
    edges = (np.arange(33) - 16) * 50e-6
    cdf = np.array([0.5 * math.erf(math.atan(e) / s) for e in edges])
    frac = np.diff(cdf)
    return k * np.outer(frac, frac)


def measure(cfg, tmp):
    path = os.path.join(tmp, "s.json")
    json.dump(cfg, open(path, "w"))
    out = subprocess.run([PG, "simulate", path, "-o", os.path.join(tmp, "c.h5"), "--threads", "2", "--overwrite"],
                         capture_output=True, text=True, check=True)
    log = out.stdout + out.stderr
    m = re.search(r"wall ([0-9.]+) s \(setup ([0-9.]+) s, write ([0-9.]+) s\)", log)
    pulses = cfg["tasks"][0]["pulses"]
    per_pulse = (float(m.group(1)) - float(m.group(2))) / pulses
    write_per_pulse = float(m.group(3)) / pulses
    f = h5py.File(os.path.join(tmp, "c.h5"), "r")
    c = f["cube"]
    sp, row, col = c["span_pulse"][:], c["span_row"][:], c["span_col"][:]
    first, length, off = c["span_first_bin"][:], c["span_length"][:], c["span_offset"][:]
    values = c["values"][:]
    delta = f.attrs["gate_delta_s"]
    t0 = f.attrs["gate_start_s"]
    img = np.zeros((pulses, 32, 32))
    tsum = np.zeros(pulses)
    for i in range(len(sp)):
        v = values[off[i]:off[i] + length[i]].astype(float)
        img[sp[i], row[i], col[i]] += v.sum()
        tsum[sp[i]] += (v * (t0 + (first[i] + np.arange(length[i]) + 0.5) * delta)).sum()
    exp = expected_pixels()
    tot = img.sum(axis=(1, 2))
    bright = exp >= 0.2 * exp.max()
    rel = img[:, bright] / exp[bright] - 1
    mean_t = tsum / tot
    # The footprint's own extra path: range R(1 + θ²/2), E[θx² + θy²] of the beam cut by the
    # field of view (±3.2σ per axis): R·σ²·(1 − 2aφ(a)/(2Φ(a) − 1)), a = 0.8 mrad / σ.
    sig = 0.25e-3
    a = 0.8e-3 / sig
    phi = math.exp(-0.5 * a * a) / math.sqrt(2 * math.pi)
    trunc = 1 - 2 * a * phi / math.erf(a / math.sqrt(2))
    geometric_range = 1000.0 * sig * sig * trunc
    range_err = (mean_t * C / 2 - 1000.0 - geometric_range) * 1e3
    return {"s_per_pulse": per_pulse, "writer_s_per_pulse": write_per_pulse,
            "total_rel_error_rms": float(np.sqrt(((tot / exp.sum() - 1) ** 2).mean())),
            "range_error_mm_rms": float(np.sqrt((range_err ** 2).mean())),
            "bright_pixels": int(bright.sum()),
            "pixel_rel_error_rms": float(np.sqrt((rel ** 2).mean())),
            "pixel_rel_error_worst": float(np.abs(rel).max())}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pulses", type=int, default=8)
    ap.add_argument("--plot", default="")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for photons in (1000, 10000, 100000, 1000000):
            r = {"bench": "error_vs_time", "estimator": "photon_map", "photons_per_pulse": photons,
                 **measure(scene("photon_map", a.pulses, photons=photons), tmp)}
            rows.append(r)
            print(json.dumps(r)), sys.stdout.flush()
        for n in (1, 2, 3, 4, 8):
            r = {"bench": "error_vs_time", "estimator": "direct_indirect", "direct_samples_per_pixel_side": n,
                 **measure(scene("direct_indirect", a.pulses, n=n), tmp)}
            rows.append(r)
            print(json.dumps(r)), sys.stdout.flush()
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 3, figsize=(13, 4))
        for ax, key, label in zip(axes, ("pixel_rel_error_rms", "total_rel_error_rms", "range_error_mm_rms"),
                                  ("bright-pixel count, relative error (RMS)", "pulse total, relative error (RMS)",
                                   "mean range error, mm (RMS)")):
            for est, mark in (("photon_map", "o-"), ("direct_indirect", "s-")):
                pts = [(r["s_per_pulse"], max(r[key], 1e-9)) for r in rows if r["estimator"] == est]
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], mark, label=est)
            ax.set_xlabel("simulator time per pulse, s (2 threads)")
            ax.set_title(label, fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
        axes[0].axhline(0.01, color="grey", lw=0.8, ls="--")
        axes[0].legend()
        fig.suptitle("flat plane, 32x32 x 50 urad, 1000 m: photon map (1e3-1e6 photons) vs direct + indirect "
                     "(1-8 samples per pixel side)", fontsize=9)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)


if __name__ == "__main__":
    main()
