#!/usr/bin/python3
"""Writes examples/forest/scene.json: the demo (examples/demo/scene.json: hills, buildings, two
flight lines) with a forest stand and the sun up. The stand is 35 tree crowns in a 5 x 7 grid
(12 m spacing) west of the buildings, each crown an 8 m x 8 m box of leaves (a turbid medium:
leaf area density 0.3 m2/m3, spherical leaf angles, near-infrared leaf reflectance 0.45 and
transmittance 0.40) whose base stands 4 m above the highest ground under it and whose depth
runs from 5 to 9 m (a fixed pattern). Trunks are not modelled. Heights come from the hills DEM
(examples/hills/hills_dem.tif) as in scripts/make_demo_buildings.py. Run with Debian's
/usr/bin/python3 (python3-gdal)."""
import json
import sys
from osgeo import gdal

dem_path = sys.argv[1] if len(sys.argv) > 1 else "examples/hills/hills_dem.tif"
out = sys.argv[2] if len(sys.argv) > 2 else "examples/forest/scene.json"
h0, k0 = 300.0, 0.9996
ds = gdal.Open(dem_path)
gt = ds.GetGeoTransform()
z = ds.GetRasterBand(1).ReadAsArray().astype(float)
e0 = gt[0] + gt[1] * ds.RasterXSize / 2
n0 = gt[3] + gt[5] * ds.RasterYSize / 2


def dem_max(x0, x1, y0, y1):
    """Highest DEM height (m) over an ENU rectangle."""
    c0, c1 = int((e0 + k0 * x0 - gt[0]) / gt[1]), int((e0 + k0 * x1 - gt[0]) / gt[1]) + 1
    r0, r1 = int((n0 + k0 * y1 - gt[3]) / gt[5]), int((n0 + k0 * y0 - gt[3]) / gt[5]) + 1
    return z[max(r0, 0):r1, max(c0, 0):c1].max()


media = []
depths = [5.0, 7.0, 9.0, 6.0, 8.0]
for i in range(5):
    for j in range(7):
        cx, cy = -140.0 + 12.0 * i, 52.0 + 12.0 * j
        x0, x1, y0, y1 = cx - 4.0, cx + 4.0, cy - 4.0, cy + 4.0
        base = round(dem_max(x0, x1, y0, y1) - h0 + 4.0, 2)
        media.append({"type": "box", "min_enu_m": [x0, y0, base],
                      "max_enu_m": [x1, y1, round(base + depths[(i + 2 * j) % 5], 2)],
                      "leaf_area_density_m2_m3": 0.3, "leaf_angle_distribution": "spherical",
                      "leaf_reflectance": 0.45, "leaf_transmittance": 0.40})

scene = {
    "scene": {
        "origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
        "geometry": [{"type": "dem", "path": "../hills/hills_dem.tif", "material": "grass"},
                     {"type": "obj", "path": "../demo/buildings.obj", "material": "wall"}],
        "materials": {"grass": {"brdf": "lambertian", "reflectance": 0.45},
                      "roof": {"brdf": "lambertian", "reflectance": 0.25},
                      "wall": {"brdf": "lambertian", "reflectance": 0.35}},
        "atmosphere": {"extinction_per_m": 5e-5},
        "sun": {"zenith_deg": 40, "azimuth_deg": 150, "irradiance_w_m2_nm": 0.64, "transmission": 0.8},
        "media": media,
    },
    "instrument": {
        "source": {"wavelength_nm": 1064, "pulse_energy_uj": 20, "pulse_shape": "gaussian", "pulse_fwhm_ns": 1.5,
                   "beam_profile": "gaussian", "divergence_mrad": 0.5, "prf_hz": 400},
        "receiver": {"aperture_diameter_m": 0.08, "optics_transmission": 0.7, "filter_bandwidth_nm": 1.0,
                     "focal_plane": {"rows": 8, "cols": 8, "ifov_urad": 100}},
        "gate": {"mode": "range_tracking", "window_ns": 200, "delta_ns": 0.5},
    },
    "platform": {
        "flight_lines": [{"start_enu_m": [-150, 60, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 300,
                          "count": 2, "spacing_m": 120, "turn_s": 20}],
        "mount": {"type": "sinusoidal", "amplitude_deg": 15, "scan_rate_hz": 5, "phase_deg": 0},
        "lever_arm_body_m": [0.5, 0.0, 0.3], "boresight_deg": [0.0, 0.0, 0.0],
        "jitter": {"attitude_sigma_deg": [0.01, 0.01, 0.02], "model": "band_limited", "band_hz": [0.5, 5]},
        "navigation_error": {"position_sigma_m": [0.02, 0.02, 0.04], "attitude_sigma_deg": [0.002, 0.002, 0.005],
                             "drift": {"position_sigma_m": [0.03, 0.03, 0.05], "correlation_s": 30}},
    },
    "simulation": {"photons_per_pulse": 5000, "seed": 1, "max_bounces": 2},
}
with open(out, "w") as f:
    f.write("// The demo with a forest stand and the sun up (scripts/make_forest_stand.py writes this file):\n"
            "// 35 tree crowns as boxes of leaves (turbid medium) west of the buildings, 40 deg solar zenith,\n"
            "// a 1 nm receiver filter. photongate run examples/forest/pipeline_linear.json -o out/forest/linear\n")
    text = json.dumps(scene, indent=2)
    # One crown per line.
    text = text.replace(json.dumps(media, indent=2).replace("\n", "\n    "),
                        "[\n      " + ",\n      ".join(json.dumps(m) for m in media) + "\n    ]")
    f.write(text + "\n")
print(f"wrote {out}: {len(media)} crowns")
