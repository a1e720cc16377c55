#!/usr/bin/python3
"""Writes examples/hills/hills_dem.tif: a synthetic 400 m x 400 m terrain (1 m cells) in
WGS 84 / UTM zone 17N, centred on 43.0 N, 81.0 W, with smooth hills on a gentle slope; with
--flat, examples/study/flat_dem.tif: a level 600 m x 600 m plane at 300 m.
Heights are ellipsoidal metres (~300 m). Run with Debian's /usr/bin/python3 (python3-gdal)."""
import sys
import numpy as np
from osgeo import gdal, osr

flat = "--flat" in sys.argv  # a level plane (examples/study/flat_dem.tif, 600 m x 600 m)
args = [a for a in sys.argv[1:] if a != "--flat"]
out = args[0] if args else ("examples/study/flat_dem.tif" if flat else "examples/hills/hills_dem.tif")
lat0, lon0 = 43.0, -81.0
utm = osr.SpatialReference(); utm.ImportFromEPSG(32617)
geo = osr.SpatialReference(); geo.ImportFromEPSG(4326)
for s in (utm, geo):
    s.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
e0, n0, _ = osr.CoordinateTransformation(geo, utm).TransformPoint(lon0, lat0)
n, cell = (600, 1.0) if flat else (400, 1.0)
x = e0 + (np.arange(n) + 0.5 - n / 2) * cell
y = n0 - (np.arange(n) + 0.5 - n / 2) * cell
X, Y = np.meshgrid(x - e0, y - n0)
z = 300.0 + (0.0 if flat else 1.0) * (0.02 * X + 0.01 * Y)
for cx, cy, h, r in [(-80, 60, 18, 55), (90, -40, 24, 70), (20, 120, 10, 35), (-120, -110, 14, 60), (60, 90, 8, 25)] * (not flat):
    z += h * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * r * r))
drv = gdal.GetDriverByName("GTiff")
ds = drv.Create(out, n, n, 1, gdal.GDT_Float32, ["COMPRESS=DEFLATE", "PREDICTOR=3", "TILED=YES"])
ds.SetGeoTransform((e0 - n / 2 * cell, cell, 0, n0 + n / 2 * cell, 0, -cell))
ds.SetProjection(utm.ExportToWkt())
b = ds.GetRasterBand(1)
b.SetNoDataValue(-9999.0)
b.WriteArray(z.astype(np.float32))
ds = None
print(f"{out}: {n}x{n} cells, z {z.min():.1f}..{z.max():.1f} m")
