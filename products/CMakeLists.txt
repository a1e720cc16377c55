# photongate_products: georeferencing, LAS I/O, PCL filters, GDAL DEMs, accuracy (issue 5).
# So far: LAS reading/writing (las_io) and the GDAL/OSR wrapper it uses for CRSs (raster_io).
# products/ may use only sim/core and the record headers (STYLE §1); GDAL stays private.
add_library(photongate_products STATIC las_io.cpp raster_io.cpp)
target_link_libraries(photongate_products
  PUBLIC photongate_core
  PRIVATE GDAL::GDAL)
