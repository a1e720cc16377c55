# photongate_products: georeferencing, LAS I/O, PCL filters, GDAL DEMs, accuracy (issue 5).
# LAS reading/writing (las_io), the GDAL/OSR wrapper (raster_io*), georeferencing (georef), the
# points stage, PCL filters (point_cloud, ground), DEMs and accuracy. products/ may use only
# sim/core and the record headers (STYLE §1); GDAL and PCL stay private.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree filters segmentation)
# Figures (figure.cpp): Cairo's PNG, SVG and PDF surfaces, text through fontconfig/FreeType.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo>=1.16)
add_library(photongate_products STATIC
  accuracy.cpp compare_stage.cpp crs_patch.cpp denoise_auto.cpp error_plots.cpp figure.cpp first_photon.cpp georef.cpp ground.cpp las_extra_bytes.cpp las_header.cpp las_point.cpp las_reader.cpp las_writer.cpp laz_io.cpp noise_model.cpp
  point_cloud.cpp points_stage.cpp
  plot.cpp raster_io.cpp raster_io_grid.cpp raster_io_raster.cpp raster_io_transform.cpp)
target_link_libraries(photongate_products
  PUBLIC photongate_detect_records photongate_records photongate_core photongate_gdal
  PRIVATE GDAL::GDAL TBB::tbb PkgConfig::CAIRO nlohmann_json::nlohmann_json pcl_common pcl_kdtree pcl_filters pcl_segmentation)
# PCL headers are included only by point_cloud.cpp and ground.cpp (STYLE §1).
target_include_directories(photongate_products SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(photongate_products PRIVATE ${PCL_DEFINITIONS})
# LAZ input: the converter script and its laz-perf are found at run time in the source tree
# (scripts/install-deps.sh installs products/laz/node_modules); environment variables override.
set_source_files_properties(laz_io.cpp PROPERTIES COMPILE_DEFINITIONS
  "PHOTONGATE_LAZ_CONVERTER_SCRIPT=\"${CMAKE_CURRENT_SOURCE_DIR}/laz/laz_to_las.mjs\";PHOTONGATE_LAZ_NODE_MODULES_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/laz/node_modules\"")
