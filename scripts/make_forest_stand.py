#!/usr/bin/python3
"""Writes examples/forest/scene.json and examples/forest/crowns_lad.tif: the demo
(examples/demo/scene.json: hills, buildings, two flight lines) with a forest stand and the sun
up. The stand is one voxel canopy (a turbid medium of leaves: spherical leaf angles,
near-infrared leaf reflectance 0.45 and transmittance 0.40) of 35 tree crowns in a 5 x 7 grid
(12 m spacing) west of the buildings, each crown an ellipsoid of 5 m radius holding a leaf area
density of 0.4 m2/m3, whose base stands 4 m above the highest ground under it and whose depth
runs from 5 to 9 m (a fixed pattern). The grid is a GeoTIFF in the hills DEM's CRS, 1 m cells,
one band per 1 m layer (band 1 at the bottom), DEFLATE-compressed. Trunks are not modelled.
Heights come from the hills DEM (examples/hills/hills_dem.tif) as in
scripts/make_demo_buildings.py. Run with Debian's /usr/bin/python3 (python3-gdal, numpy)."""
import json
import math
import os
import sys

import numpy as np
from osgeo import gdal

from hills_dem import HillsDem

dem_path = sys.argv[1] if len(sys.argv) > 1 else "examples/hills/hills_dem.tif"
out = sys.argv[2] if len(sys.argv) > 2 else "examples/forest/scene.json"
dem = HillsDem(dem_path)
h0, k0, e0, n0 = dem.h0, dem.k0, dem.e0, dem.n0


def dem_max(x0, x1, y0, y1):
    """Highest DEM height (m) over an ENU rectangle."""
    return dem.window(x0, x1, y0, y1).max()


crowns = []
depths = [5.0, 7.0, 9.0, 6.0, 8.0]
radius, lad = 5.0, 0.4
for i in range(5):
    for j in range(7):
        cx, cy = -140.0 + 12.0 * i, 52.0 + 12.0 * j
        base = dem_max(cx - radius, cx + radius, cy - radius, cy + radius) - h0 + 4.0
        crowns.append((cx, cy, base, base + depths[(i + 2 * j) % 5]))

# The grid: 1 m cells over the stand, 1 m layers from below the lowest base to above the highest top.
x_lo, x_hi = min(c[0] for c in crowns) - radius - 1, max(c[0] for c in crowns) + radius + 1
y_lo, y_hi = min(c[1] for c in crowns) - radius - 1, max(c[1] for c in crowns) + radius + 1
z_lo, z_hi = math.floor(min(c[2] for c in crowns)), math.ceil(max(c[3] for c in crowns))
nx, ny, nz = int(x_hi - x_lo), int(y_hi - y_lo), int(z_hi - z_lo)
xs = x_lo + np.arange(nx) + 0.5              # ENU east of column centres
ys = y_hi - np.arange(ny) - 0.5              # ENU north of row centres (row 0 north)
zs = z_lo + np.arange(nz) + 0.5              # ENU up of layer centres
X, Y = np.meshgrid(xs, ys)
bands = np.zeros((nz, ny, nx), dtype=np.float32)
for cx, cy, b, t in crowns:
    zc, a = 0.5 * (b + t), 0.5 * (t - b)
    for k, z in enumerate(zs):
        inside = ((X - cx) ** 2 + (Y - cy) ** 2) / radius ** 2 + ((z - zc) / a) ** 2 <= 1.0
        bands[k][inside] = lad
tif = os.path.join(os.path.dirname(out), "crowns_lad.tif")
drv = gdal.GetDriverByName("GTiff")
g = drv.Create(tif, nx, ny, nz, gdal.GDT_Float32, ["COMPRESS=DEFLATE", "PREDICTOR=3", "INTERLEAVE=BAND"])
# CRS coordinates of the ENU grid (the DEM's centre is the ENU origin, scale k0 at the central meridian).
g.SetGeoTransform((e0 + k0 * x_lo, k0, 0.0, n0 + k0 * y_hi, 0.0, -k0))
g.SetProjection(dem.projection)
for k in range(nz):
    g.GetRasterBand(k + 1).WriteArray(bands[k])
g = None
media = [{"type": "voxels", "leaf_area_density_m2_m3": "crowns_lad.tif", "voxel_m": 1.0, "bottom_m": z_lo + h0,
          "leaf_angle_distribution": "spherical", "leaf_reflectance": 0.45, "leaf_transmittance": 0.40}]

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
            "// 35 tree crowns as a voxel canopy (crowns_lad.tif: leaf area density, one band per 1 m layer)\n"
            "// west of the buildings, 40 deg solar zenith,\n"
            "// a 1 nm receiver filter. photongate run examples/forest/pipeline_linear.json -o out/forest/linear\n")
    f.write(json.dumps(scene, indent=2) + "\n")
print(f"wrote {out} and {tif}: {len(crowns)} crowns, {nx} x {ny} x {nz} voxels, "
      f"leaf area {float(bands.sum()):.0f} m2")
