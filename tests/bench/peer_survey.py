#!/usr/bin/python3
"""The peer survey of issue 11, item 6(f): single-pixel linear mode, 500 m above a flat plane and
a plane tilted 20 degrees across track (rho = 0.5), oscillating mirror +-20 deg at 50 Hz, 100 kHz
PRF at 50 m/s, 0.3 mrad divergence, 4 ns pulse, 1064 nm, 0.15 m aperture, noise-free detector
(--detector-noise none: the detector's expected-value mode, no Poisson, gain or amplifier noise,
as the ray-casting peer has none; --detector-noise shot: Poisson photoelectrons, APD gain with
excess noise and 10 e- of amplifier noise, single-photoelectron sensitive at 8 sigma).

Runs simulate -> detect -> points with the calibrated receiver (the default) for each plane and
prints one JSON line per plane: wall time per stage, file sizes, and the range and height error
of every pulse's strongest return against the known plane (mean, std, RMSE, and by incidence).

  /usr/bin/python3 tests/bench/peer_survey.py [--seconds 10] [--threads 2] [--discriminator peak]
                                              [--detector-noise none|shot] [--chain survey|stages]

--chain survey (default) runs `photongate survey` (one pass, no cube and no detections file:
the LAS file and its sidecar are the only files) and takes the errors from the LAS points;
--chain stages runs simulate -> detect -> points through their files and takes the errors from
the detections file.

Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, math, os, subprocess, sys, tempfile, time

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PG = os.path.join(ROOT, "build", "release", "apps", "photongate")
C = 299792458.0


def scene(tilt_deg, seconds):
    t = math.radians(tilt_deg)
    return {
        "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
                  "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, math.sin(t), math.cos(t)],
                                "half_size_m": 1200, "material": "ground"}],
                  "materials": {"ground": {"brdf": "lambertian", "reflectance": 0.5}}},
        "instrument": {"source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian",
                                  "pulse_fwhm_ns": 4.0, "beam_profile": "gaussian", "divergence_mrad": 0.3,
                                  "prf_hz": 100000},
                       "receiver": {"aperture_diameter_m": 0.15, "optics_transmission": 0.8,
                                    "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 600}},
                       "gate": {"mode": "range_tracking", "window_ns": 400, "delta_ns": 0.25}},
        "platform": {"flight_lines": [{"start_enu_m": [-250, 0, 500], "heading_deg": 90, "speed_mps": 50,
                                       "length_m": 50 * seconds + 1}],
                     "mount": {"type": "triangle", "amplitude_deg": 20, "scan_rate_hz": 50, "phase_deg": 0}},
        "tasks": [{"start_s": 0.0, "stop_s": seconds}],
        "simulation": {"photons_per_pulse": 100, "seed": 1},
    }


def detector(discriminator, noise="none"):
    d = {"mode": "linear", "quantum_efficiency": 0.38, "dark_count_rate_hz": 0, "gain": 100, "excess_noise_k": 0.02,
            "impulse_response_fwhm_ns": 2.0, "thermal_noise_electrons": 10, "sample_period_ns": 1.0, "adc_bits": 0,
            "threshold_sigma": 8, "discriminator": discriminator, "max_returns": 1, "seed": 1}
    if noise == "none":
        d["expected_value"] = True
    return d


def run(args, cwd):
    t0 = time.monotonic()
    subprocess.run([PG] + args, cwd=cwd, check=True, stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


def las_points(path):
    """x, y, z (CRS units) and scan angle (rad) of a LAS 1.4 file of point format 6-8."""
    b = open(path, "rb").read()
    off = int.from_bytes(b[96:100], "little")
    rec = int.from_bytes(b[105:107], "little")
    n = int.from_bytes(b[247:255], "little")
    scale = np.frombuffer(b[131:155], "<f8")
    offset = np.frombuffer(b[155:179], "<f8")
    raw = np.frombuffer(b[off:off + n * rec], np.uint8).reshape(n, rec)
    xyz = raw[:, 0:12].copy().view("<i4").reshape(n, 3) * scale + offset
    scan = raw[:, 18:20].copy().view("<i2").reshape(n) * 0.006 * math.pi / 180
    return xyz, scan


def enu_of_utm(xyz, epsg, lat0, lon0, h0):
    """ENU (m) at the scene origin of UTM points with ellipsoidal heights (WGS84)."""
    from osgeo import osr
    src, dst = osr.SpatialReference(), osr.SpatialReference()
    src.ImportFromEPSG(epsg)
    dst.ImportFromEPSG(4979)
    for r in (src, dst):
        r.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    tr = osr.CoordinateTransformation(src, dst)
    g = np.array(tr.TransformPoints(xyz))
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    def ecef(lon, lat, h):
        lon, lat = np.radians(lon), np.radians(lat)
        nn = a / np.sqrt(1 - e2 * np.sin(lat) ** 2)
        return np.stack([(nn + h) * np.cos(lat) * np.cos(lon), (nn + h) * np.cos(lat) * np.sin(lon),
                         (nn * (1 - e2) + h) * np.sin(lat)], axis=-1)
    p = ecef(g[:, 0], g[:, 1], g[:, 2]) - ecef(np.array([lon0]), np.array([lat0]), np.array([h0]))
    la, lo = math.radians(lat0), math.radians(lon0)
    e = np.array([-math.sin(lo), math.cos(lo), 0])
    nv = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    u = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    return np.stack([p @ e, p @ nv, p @ u], axis=-1)


def las_errors(las_path, tilt_deg):
    """Height error along the plane normal and range error of every LAS point. Level flight
    heading east: a scan angle phi (positive right, i.e. south) looks along (0, -sin phi,
    -cos phi), so the incidence on the plane of normal (0, sin t, cos t) is |phi - t|."""
    xyz, scan = las_points(las_path)
    enu = enu_of_utm(xyz, 32617, 43.0, -81.0, 300.0)
    t = math.radians(tilt_deg)
    n = np.array([0.0, math.sin(t), math.cos(t)])
    e_height = enu @ n
    cos_inc = np.cos(scan - t)
    e_range = -e_height / cos_inc
    return e_range, e_height, np.degrees(np.abs(scan - t))


def range_errors(det_path, tilt_deg):
    f = h5py.File(det_path, "r")
    d, p = f["detections"], f["pulses"]
    t, amp, pulse = d["time_s"][:], d["amplitude"][:].astype(float), d["pulse"][:]
    cal = f["calibration"]
    corr = np.full_like(t, cal.attrs["t0_s"])
    if "walk_amplitude" in cal:
        wa, ws = cal["walk_amplitude"][:], cal["walk_s"][:]
        corr += np.interp(np.log(np.clip(amp, wa[0], wa[-1])), np.log(wa), ws)
    tof = t - corr
    los = f["focal_plane/los_rx"][:].reshape(-1, 3)[0]
    rx = p["receiver_position_enu_m"][:][pulse]
    q = p["receiver_q_enu_from_rx"][:][pulse]
    w, u = q[:, 0], q[:, 1:4]
    tt = 2 * np.cross(u, np.broadcast_to(los, u.shape))
    ray = los + w[:, None] * tt + np.cross(u, tt)
    n = np.array([0.0, math.sin(math.radians(tilt_deg)), math.cos(math.radians(tilt_deg))])
    r_true = -(rx @ n) / (ray @ n)
    r_meas = 0.5 * C * tof
    e_range = r_meas - r_true
    e_height = e_range * (ray @ n)  # along the plane normal (ray . n < 0): a long range puts the point below
    incidence = np.degrees(np.arccos(np.abs(ray @ n)))
    return e_range, e_height, incidence


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--discriminator", default="peak")
    ap.add_argument("--detector-noise", choices=("none", "shot"), default="none")
    ap.add_argument("--chain", choices=("survey", "stages"), default="survey")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        json.dump(detector(a.discriminator, a.detector_noise), open(os.path.join(tmp, "det.json"), "w"))
        for tilt in (0.0, 20.0):
            json.dump(scene(tilt, a.seconds), open(os.path.join(tmp, "scene.json"), "w"))
            if a.chain == "survey":
                tw = run(["survey", "scene.json", "--detector", "det.json", "-o", "points.las", "--threads",
                          str(a.threads), "--quiet", "--overwrite"], tmp)
                er, eh, inc = las_errors(os.path.join(tmp, "points.las"), tilt)
                files = ("points.las", "points.las.json")
                wall = {"survey": tw, "total": tw}
            else:
                ts = run(["simulate", "scene.json", "-o", "cube.h5", "--threads", str(a.threads), "--quiet",
                          "--overwrite"], tmp)
                td = run(["detect", "cube.h5", "--detector", "det.json", "-o", "det.h5", "--threads",
                          str(a.threads), "--quiet", "--overwrite"], tmp)
                tp = run(["points", "det.h5", "-o", "points.las", "--quiet", "--overwrite"], tmp)
                er, eh, inc = range_errors(os.path.join(tmp, "det.h5"), tilt)
                files = ("cube.h5", "det.h5", "points.las", "points.las.json")
                wall = {"simulate": ts, "detect": td, "points": tp, "total": ts + td + tp}
            sizes = {k: os.path.getsize(os.path.join(tmp, k)) for k in files}
            by_inc = []
            for lo in range(0, 45, 5):
                m = (inc >= lo) & (inc < lo + 5)
                if m.sum() > 10:
                    by_inc.append({"incidence_deg": [lo, lo + 5], "n": int(m.sum()), "mean_range_error_m": float(er[m].mean()),
                                   "std_range_error_m": float(er[m].std())})
            print(json.dumps({"bench": "peer_survey", "tilt_deg": tilt, "discriminator": a.discriminator, "detector_noise": a.detector_noise,
                              "pulses": int(a.seconds * 100000), "points": int(len(er)), "threads": a.threads,
                              "chain": a.chain, "wall_s": wall,
                              "bytes": sizes, "bytes_total": sum(sizes.values()),
                              "range_error_m": {"mean": float(er.mean()), "std": float(er.std()),
                                                "rmse": float(np.sqrt((er ** 2).mean()))},
                              "height_error_m": {"mean": float(eh.mean()), "std": float(eh.std()),
                                                 "rmse": float(np.sqrt((eh ** 2).mean()))},
                              "by_incidence": by_inc}))
            sys.stdout.flush()


if __name__ == "__main__":
    main()
