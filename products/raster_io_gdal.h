// Internal to the products stage's GDAL wrapper (raster_io*.cpp only): driver registration and
// a scope that silences GDAL's stderr handler while keeping its last message for our errors.
#pragma once

#include <cpl_error.h>
#include <gdal.h>

#include <mutex>
#include <string>

namespace photongate::products::gdal {

inline void ensure_registered() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

class QuietGdal {
public:
    QuietGdal() {
        CPLPushErrorHandler(CPLQuietErrorHandler);
        CPLErrorReset();
    }
    ~QuietGdal() { CPLPopErrorHandler(); }
    QuietGdal(const QuietGdal&) = delete;
    QuietGdal& operator=(const QuietGdal&) = delete;
    static std::string last_message() {
        const char* m = CPLGetLastErrorMsg();
        return m && *m ? std::string(m) : std::string("no message");
    }
};

}  // namespace photongate::products::gdal
