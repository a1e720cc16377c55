"""The hills DEM (examples/hills/hills_dem.tif) in the examples' ENU frame, for the scripts that
build scenes on it (make_demo_buildings.py, make_forest_stand.py, make_fog_bank.py). The DEM's
centre is the ENU origin at height h0 (300 m); ENU east/north map to the DEM's UTM coordinates
by the central meridian's scale k0 (the examples sit on it). Debian's python3-gdal."""
from osgeo import gdal


class HillsDem:
    def __init__(self, path, h0=300.0, k0=0.9996):
        self.ds = gdal.Open(path)
        self.gt = self.ds.GetGeoTransform()
        self.z = self.ds.GetRasterBand(1).ReadAsArray().astype(float)
        self.h0, self.k0 = h0, k0
        self.e0 = self.gt[0] + self.gt[1] * self.ds.RasterXSize / 2
        self.n0 = self.gt[3] + self.gt[5] * self.ds.RasterYSize / 2
        self.projection = self.ds.GetProjection()

    def window(self, x0, x1, y0, y1):
        """The DEM's heights (m, as stored) over an ENU rectangle."""
        gt, k0 = self.gt, self.k0
        c0, c1 = int((self.e0 + k0 * x0 - gt[0]) / gt[1]), int((self.e0 + k0 * x1 - gt[0]) / gt[1]) + 1
        r0, r1 = int((self.n0 + k0 * y1 - gt[3]) / gt[5]), int((self.n0 + k0 * y0 - gt[3]) / gt[5]) + 1
        return self.z[max(r0, 0):r1, max(c0, 0):c1]
