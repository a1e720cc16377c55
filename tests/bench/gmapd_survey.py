#!/usr/bin/python3
"""The reference Geiger-mode survey of issue 11, item 6(b): 1000 m altitude, 32x32 GmAPD of
50 urad pixels (examples/detectors/gmapd_32x32.json), 0.1 ns bins over a 100 ns range-tracking
gate, a 0.5 mrad Gaussian beam, over a synthetic hills DEM (z = 20 sin(x/50) cos(y/70) m,
1 m cells) loaded whole (~1 M triangles; view_margin_m covers it), flown straight and level
with a +-10 deg sinusoidal scan, through `photongate survey` with the default direct + indirect
estimator (its pilot decides per pulse whether to shoot the indirect photons).

Prints one JSON line: pulses/s of the whole chain (simulate + detect + points, wall, 2
threads), also without the set-up (reading the DEM, building the BVH over it), the simulate log's cost figures (rays by kind, pulses whose indirect pass the pilot
skipped and its bound on the share left out) and the files written.

  /usr/bin/python3 tests/bench/gmapd_survey.py [--pulses 2000] [--threads 2] [--cells 710]

Not part of the test run (a benchmark: it reports, it does not judge).
"""
import argparse, json, math, os, re, subprocess, tempfile, time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PG = os.path.join(ROOT, "build", "release", "apps", "photongate")


def write_hills(path, cells):
    """cells x cells of 1 m in EPSG:32617 around the UTM coordinates of (43.0, -81.0)."""
    from osgeo import gdal, osr
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32617)
    wgs = osr.SpatialReference()
    wgs.ImportFromEPSG(4326)
    wgs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    e0, n0, _ = osr.CoordinateTransformation(wgs, srs).TransformPoint(-81.0, 43.0)
    x = (np.arange(cells) - cells / 2 + 0.5)
    xx, yy = np.meshgrid(x, -x)
    z = (300.0 + 20 * np.sin(xx / 50) * np.cos(yy / 70)).astype(np.float32)
    ds = gdal.GetDriverByName("GTiff").Create(path, cells, cells, 1, gdal.GDT_Float32)
    ds.SetGeoTransform((e0 - cells / 2, 1.0, 0, n0 + cells / 2, 0, -1.0))
    ds.SetProjection(srs.ExportToWkt())
    ds.GetRasterBand(1).WriteArray(z)
    ds = None


def scene(dem, pulses, cells):
    prf = 1000.0
    return {
        "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
                  "geometry": [{"type": "dem", "path": dem, "material": "soil"}],
                  "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}}},
        "instrument": {"source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian",
                                  "pulse_fwhm_ns": 1.0, "beam_profile": "gaussian", "divergence_mrad": 0.5,
                                  "prf_hz": prf},
                       "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                                    "focal_plane": {"rows": 32, "cols": 32, "ifov_urad": 50}},
                       "gate": {"mode": "range_tracking", "window_ns": 100, "delta_ns": 0.1}},
        "platform": {"flight_lines": [{"start_enu_m": [-100, 0, 1000], "heading_deg": 90, "speed_mps": 50,
                                       "length_m": 50 * pulses / prf + 1}],
                     "mount": {"type": "sinusoidal", "amplitude_deg": 10, "scan_rate_hz": 5}},
        "tasks": [{"start_s": 0.0, "pulses": pulses}],
        "simulation": {"photons_per_pulse": 20000, "seed": 1, "view_margin_m": float(cells),
                       "terrain_min_m": -50.0, "terrain_max_m": 50.0},
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pulses", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cells", type=int, default=710)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        dem = os.path.join(tmp, "hills.tif")
        write_hills(dem, a.cells)
        json.dump(scene(dem, a.pulses, a.cells), open(os.path.join(tmp, "scene.json"), "w"))
        det = os.path.join(ROOT, "examples", "detectors", "gmapd_32x32.json")
        t0 = time.monotonic()
        out = subprocess.run([PG, "survey", "scene.json", "--detector", det, "-o", "points.las", "--threads",
                              str(a.threads), "--overwrite"], cwd=tmp, capture_output=True, text=True, check=True)
        wall = time.monotonic() - t0
        log = out.stdout + out.stderr
        tri = re.search(r"(\d+) triangles", log)
        sim_wall = re.search(r"wall ([0-9.]+) s \(setup ([0-9.]+) s", log)
        setup = float(sim_wall.group(2)) if sim_wall else 0.0
        skip = re.search(r"indirect pass skipped on (\d+) of (\d+) pulses \(pilot upper bound on the indirect "
                         r"share: largest ([0-9.e+-]+), mean ([0-9.e+-]+)", log)
        rays = re.search(r"([0-9.e+]+) rays/s \((\d+) photon, (\d+) pixel-sample, (\d+) shadow\)", log)
        sizes = {f: os.path.getsize(os.path.join(tmp, f)) for f in ("points.las", "points.las.json")}
        print(json.dumps({"bench": "gmapd_survey", "pulses": a.pulses, "threads": a.threads,
                          "triangles_loaded": int(tri.group(1)) if tri else None,
                          "wall_s": wall, "pulses_per_s": a.pulses / wall, "setup_s": setup,
                          "pulses_per_s_after_setup": a.pulses / max(1e-9, wall - setup),
                          "indirect_skipped": [int(skip.group(1)), int(skip.group(2))] if skip else None,
                          "indirect_bound_max": float(skip.group(3)) if skip else None,
                          "indirect_bound_mean": float(skip.group(4)) if skip else None,
                          "rays": {"photon": int(rays.group(2)), "pixel_sample": int(rays.group(3)),
                                   "shadow": int(rays.group(4))} if rays else None,
                          "bytes": sizes}))


if __name__ == "__main__":
    main()
