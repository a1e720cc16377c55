# photongate_products: georeferencing, LAS I/O, PCL filters, GDAL DEMs, accuracy (issue 5).
# So far: LAS reading/writing (las_io), the GDAL/OSR wrapper for CRSs (raster_io*),
# georeferencing (georef) and the points stage. products/ may use only sim/core and the record
# headers (STYLE §1); GDAL stays private.
add_library(photongate_products STATIC
  georef.cpp las_io.cpp points_stage.cpp raster_io.cpp raster_io_grid.cpp raster_io_transform.cpp
  accuracy.cpp error_plots.cpp raster_io_raster.cpp)
target_link_libraries(photongate_products
  PUBLIC photongate_detect_records photongate_records photongate_core
  PRIVATE GDAL::GDAL nlohmann_json::nlohmann_json)
