#!/usr/bin/python3
"""Writes examples/fog_bank/scene.json and examples/fog_bank/plume.h5: a fog bank in the hills'
southern valley, a smoke plume drifting north from a chimney, and a lone tree, under a morning
sun, seen by a static scanning lidar (the haze example's instrument, examples/haze).

- Fog bank: a box of matter 120 m x 90 m over the hills' lower southern slopes, from below the
  lowest ground under it to 30 m above the scene origin (about 20 m over the ground on the scan
  line); sigma_s = 1e-2 /m, sigma_a = 2e-4 /m (about 400 m visibility), Henyey-Greenstein
  g = 0.7 (droplets scatter forward; HG has no glory, so its backscatter is on the low side).
- Smoke plume: a voxel grid of density (HDF5, 2 m cells, [layer][north][east]) times
  sigma_s = 0.02 /m, sigma_a = 0.01 /m (isotropic), a Gaussian plume from a source at
  (0, 12, 18) m ENU drifting north: density exp(-(x^2/2 s^2) - (z - zc)^2/(2 s^2)) with
  s = 2 + 0.12 (y - 12) m and the centre line rising 0.1 m per m, zero south of the source and
  below 1e-3.
- Lone tree: a 6 m x 6 m x 6 m box of leaves (LAD 0.5, erectophile) standing 3 m above the
  highest ground under it, at the scan's northern end.
- A second tree: its crown a closed OBJ (crown.obj, an ellipsoid 8 m wide and 6 m deep as a
  UV sphere of 12 x 24 facets) of leaves (LAD 0.4, spherical), taken at 0.5 m voxels, at the
  scan's southern end.
Heights come from examples/hills/hills_dem.tif (as scripts/make_forest_stand.py does). Run with
Debian's /usr/bin/python3 (python3-gdal, python3-h5py, numpy)."""
import json
import math
import os
import sys

import h5py
import numpy as np

from hills_dem import HillsDem

dem_path = sys.argv[1] if len(sys.argv) > 1 else "examples/hills/hills_dem.tif"
out = sys.argv[2] if len(sys.argv) > 2 else "examples/fog_bank/scene.json"
dem = HillsDem(dem_path)


def dem_range(x0, x1, y0, y1):
    """Lowest and highest DEM height (m, ENU up) over an ENU rectangle."""
    w = dem.window(x0, x1, y0, y1)
    return w.min() - dem.h0, w.max() - dem.h0


fog_lo, _ = dem_range(-60, 60, -95, -5)
fog = {"type": "box", "min_enu_m": [-60, -95, round(fog_lo - 1.0, 2)], "max_enu_m": [60, -5, 30],
       "scattering_per_m": 1e-2, "absorption_per_m": 2e-4, "phase": {"type": "henyey_greenstein", "g": 0.7}}

# The plume grid: x [-24, 24], y [12, 92], z [10, 50] in 2 m cells.
cell = 2.0
x0, y0, z0 = -24.0, 12.0, 10.0
nx, ny, nz = 24, 40, 20
xs = x0 + cell * (np.arange(nx) + 0.5)
ys = y0 + cell * (np.arange(ny) + 0.5)
zs = z0 + cell * (np.arange(nz) + 0.5)
Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
s = 2.0 + 0.12 * (Y - 12.0)
zc = 18.0 + 0.1 * (Y - 12.0)
density = np.exp(-X ** 2 / (2 * s ** 2) - (Z - zc) ** 2 / (2 * s ** 2)) * (4.0 / s)
density[density < 1e-3] = 0.0
plume_path = os.path.join(os.path.dirname(out), "plume.h5")
with h5py.File(plume_path, "w") as f:
    d = f.create_dataset("density", data=density.astype(np.float32), compression="gzip", compression_opts=4)
    d.attrs["layout"] = "[layer][north][east], 2 m cells from (-24, 12, 10) m ENU; see scripts/make_fog_bank.py"
plume = {"type": "voxels", "density": "plume.h5", "voxel_m": cell, "cell_m": cell, "min_enu_m": [x0, y0, z0],
         "scattering_per_m": 0.02, "absorption_per_m": 0.01, "phase": {"type": "isotropic"}}

_, tree_top_ground = dem_range(-3, 3, 94, 100)
tree_base = round(tree_top_ground + 3.0, 2)
tree = {"type": "box", "min_enu_m": [-3, 94, tree_base], "max_enu_m": [3, 100, tree_base + 6.0],
        "leaf_area_density_m2_m3": 0.5, "leaf_angle_distribution": "erectophile",
        "leaf_reflectance": 0.45, "leaf_transmittance": 0.4}

# The second tree's crown: a closed UV-sphere ellipsoid, written as an OBJ in ENU metres.
crown_c = (0.0, -101.0)
_, crown_ground = dem_range(crown_c[0] - 4, crown_c[0] + 4, crown_c[1] - 4, crown_c[1] + 4)
crown_z = round(crown_ground + 2.5 + 3.0, 2)
n_lat, n_lon = 12, 24
lines = [f"v 0 0 3"]
for i in range(1, n_lat):
    for j in range(n_lon):
        th, ph = math.pi * i / n_lat, 2 * math.pi * j / n_lon
        lines.append(f"v {4 * math.sin(th) * math.cos(ph):.4f} {4 * math.sin(th) * math.sin(ph):.4f} {3 * math.cos(th):.4f}")
lines.append("v 0 0 -3")
ring = lambda i, j: 2 + (i - 1) * n_lon + (j % n_lon)
for j in range(n_lon):
    lines.append(f"f 1 {ring(1, j)} {ring(1, j + 1)}")
for i in range(1, n_lat - 1):
    for j in range(n_lon):
        lines.append(f"f {ring(i, j)} {ring(i + 1, j)} {ring(i + 1, j + 1)} {ring(i, j + 1)}")
south = 2 + (n_lat - 1) * n_lon
for j in range(n_lon):
    lines.append(f"f {south} {ring(n_lat - 1, j + 1)} {ring(n_lat - 1, j)}")
crown_path = os.path.join(os.path.dirname(out), "crown.obj")
with open(crown_path, "w") as f:
    f.write("# A tree crown: an ellipsoid 8 m wide, 6 m deep (scripts/make_fog_bank.py)\n" + "\n".join(lines) + "\n")
crown = {"type": "obj", "path": "crown.obj", "offset_enu_m": [crown_c[0], crown_c[1], crown_z], "voxel_m": 0.5,
         "leaf_area_density_m2_m3": 0.4, "leaf_angle_distribution": "spherical",
         "leaf_reflectance": 0.45, "leaf_transmittance": 0.4}

scene = {
    "scene": {
        "origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
        "geometry": [{"type": "dem", "path": "../hills/hills_dem.tif", "material": "grass"}],
        "materials": {"grass": {"brdf": "oren_nayar", "reflectance": 0.45, "roughness": 0.5}},
        "atmosphere": {"extinction_per_m": 3e-5},
        "sun": {"zenith_deg": 55, "azimuth_deg": 120, "irradiance_w_m2_nm": 0.64, "transmission": 0.6},
        "media": [fog, plume, tree, crown],
    },
    "instrument": {
        "source": {"wavelength_nm": 1064, "pulse_energy_uj": 5, "pulse_shape": "gaussian", "pulse_fwhm_ns": 2.0,
                   "beam_profile": "gaussian", "divergence_mrad": 0.8, "prf_hz": 2000},
        "receiver": {"aperture_diameter_m": 0.08, "optics_transmission": 0.7, "filter_bandwidth_nm": 1.0,
                     "focal_plane": {"rows": 16, "cols": 16, "ifov_urad": 100}},
        "gate": {"start_ns": 3100, "stop_ns": 3600, "delta_ns": 0.5},
    },
    "platform": {
        "static": {"position_enu_m": [0, 0, 500], "heading_deg": 90},
        "mount": {"type": "sinusoidal", "amplitude_deg": 12, "scan_rate_hz": 10},
    },
    "tasks": [{"start_s": 0.0, "stop_s": 0.1}],
    "simulation": {"photons_per_pulse": 10000, "seed": 1, "max_bounces": 3},
}
with open(out, "w") as f:
    f.write("// A fog bank (a box of matter), a smoke plume (a voxel grid of density, plume.h5), a lone tree\n"
            "// (a box of leaves) and a crown (a closed OBJ of leaves, crown.obj) over the hills under a morning\n"
            "// sun; scripts/make_fog_bank.py writes this file.\n"
            "// photongate simulate examples/fog_bank/scene.json -o fog.h5 && photongate info fog.h5\n")
    f.write(json.dumps(scene, indent=2) + "\n")
print(f"wrote {out} and {plume_path}: plume {nx} x {ny} x {nz} cells, {int((density > 0).sum())} non-empty")
