#!/usr/bin/python3
"""Writes examples/demo/buildings.obj: a few flat-roofed box buildings standing on the hills DEM
(examples/hills/hills_dem.tif), in ENU metres about the demo scene's origin (43.0 N, 81.0 W,
h 300 m). Each box's base is sunk 1 m below the lowest DEM height under it, so no gap shows
between wall and ground. The origin lies on UTM 17N's central meridian, so ENU east/north are
UTM easting/northing offsets times 1/0.9996 (grid convergence 0 there); over the 400 m DEM the
Earth's curvature moves ENU up from the ellipsoidal height by under 3 mm. Run with Debian's
/usr/bin/python3 (python3-gdal)."""
import sys
import numpy as np
from hills_dem import HillsDem

dem_path = sys.argv[1] if len(sys.argv) > 1 else "examples/hills/hills_dem.tif"
out = sys.argv[2] if len(sys.argv) > 2 else "examples/demo/buildings.obj"
dem = HillsDem(dem_path)
h0 = dem.h0


def dem_min(x0, x1, y0, y1):
    """Lowest DEM height (m) over an ENU rectangle."""
    return dem.window(x0, x1, y0, y1).min()

# (east, north) of the centre, size east, size north, height above the lowest ground (m)
buildings = [(-60, 20, 16, 10, 8.0), (30, 40, 12, 12, 6.0), (90, -20, 20, 9, 10.0),
             (0, -40, 10, 14, 5.0), (-110, -30, 14, 14, 12.0), (60, 100, 18, 8, 7.0)]
lines = ["# Box buildings on the hills DEM (scripts/make_demo_buildings.py); ENU metres."]
nv = 0
for i, (cx, cy, sx, sy, h) in enumerate(buildings):
    x0, x1, y0, y1 = cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2
    base = dem_min(x0, x1, y0, y1) - h0 - 1.0
    top = dem_min(x0, x1, y0, y1) - h0 + h
    lines.append(f"g building_{i}")
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for zz in (base, top):
        for x, y in corners:
            lines.append(f"v {x:.3f} {y:.3f} {zz:.3f}")
    b = nv + 1  # OBJ indices are 1-based: b..b+3 bottom ring, b+4..b+7 top ring
    lines.append("usemtl roof")
    lines += [f"f {b + 4} {b + 5} {b + 6}", f"f {b + 4} {b + 6} {b + 7}"]
    lines.append("usemtl wall")
    for k in range(4):
        a, c = b + k, b + (k + 1) % 4
        lines += [f"f {a} {c} {c + 4}", f"f {a} {c + 4} {a + 4}"]
    nv += 8
open(out, "w").write("\n".join(lines) + "\n")
print(f"{out}: {len(buildings)} buildings, {nv} vertices")
