// Internal to the products stage's GDAL wrapper (raster_io*.cpp only): driver registration, a
// scope that silences GDAL's stderr handler while keeping its last message for our errors (the
// scene readers' sim/scene/gdal_support.h, shared), and the one Cloud-Optimized GeoTIFF writer.
#pragma once

#include <string>

#include "sim/scene/gdal_support.h"

namespace photongate::products::gdal {

inline void ensure_registered() {
    sim::gdal::init();
}

using DatasetPtr = sim::gdal::DatasetPtr;

class QuietGdal : public sim::gdal::ErrorScope {
  public:
    static std::string last_message() {
        const char* m = CPLGetLastErrorMsg();
        return m && *m ? std::string(m) : std::string("no message");
    }
};

// Writes `src` (a MEM dataset) as a Cloud-Optimized GeoTIFF at `path`: GDAL's COG driver, 512 ×
// 512 tiles, DEFLATE with the floating-point predictor, overviews by averaging. Written to
// `path`.partial and renamed; any GDAL failure up to the close (a full disk) removes it and
// throws ExternalError naming `path`.
void write_cog(GDALDataset& src, const std::string& path);

}  // namespace photongate::products::gdal
