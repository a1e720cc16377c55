# sim/core: units, frames, geodesy, RNG, config, errors, logging, progress, HDF5 — shared by all stages.
add_library(photongate_core STATIC
  core/config.cpp core/file_lock.cpp core/geodesy.cpp core/h5.cpp core/journal.cpp core/log.cpp core/interrupt.cpp core/progress.cpp core/sampling.cpp
  core/text_file.cpp core/version.cpp core/zero_pages.cpp)
target_include_directories(photongate_core PUBLIC ${PHOTONGATE_INCLUDE_ROOT})
target_link_libraries(photongate_core
  PUBLIC glm::glm fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE photongate::geographiclib spdlog::spdlog HDF5::HDF5 ZLIB::ZLIB ${CMAKE_DL_LIBS})

# The records other stages may read: the per-pulse table, cube schema and reader.
add_library(photongate_records STATIC sim_records.cpp chunked_column.cpp)
target_link_libraries(photongate_records PUBLIC photongate_core TBB::tbb PRIVATE HDF5::HDF5)

# GDAL/OSR helpers shared by the scene's raster readers and the products stage.
add_library(photongate_gdal STATIC scene/gdal_support.cpp)
target_link_libraries(photongate_gdal PUBLIC photongate_core GDAL::GDAL)

# sim: scene, tracing, photon mapping, capture, platform, cube writer.
add_library(photongate_sim STATIC
  capture/atmosphere_solver.cpp capture/capture.cpp capture/direct_solver.cpp capture/focal_plane.cpp capture/gate.cpp
  capture/media_solver.cpp capture/photon_map_solver.cpp capture/pixel_sampling.cpp
  capture/time_binning.cpp
  photon/atmosphere.cpp photon/photon_map.cpp photon/scatter.cpp
  platform/attitude.cpp platform/noise.cpp platform/platform.cpp platform/trajectory.cpp
  scanner/beam.cpp scanner/pulse.cpp scanner/scan_pattern.cpp
  scene/brdf.cpp scene/crs.cpp scene/dem_loader.cpp scene/voxel_grid.cpp scene/material.cpp scene/medium.cpp scene/obj_loader.cpp scene/scene.cpp scene/sun.cpp
  trace/embree_scene.cpp
  cube_writer.cpp pulse_spool.cpp resume_journal.cpp sim_config.cpp sim_stage.cpp)
target_link_libraries(photongate_sim
  PUBLIC photongate_records photongate_core photongate_gdal
  PRIVATE embree GDAL::GDAL TBB::tbb nanoflann::nanoflann)
# The version string lives in one file (sim/core/version.h): a new commit recompiles it alone.
set_source_files_properties(core/version.cpp PROPERTIES COMPILE_DEFINITIONS
                            PHOTONGATE_VERSION="${PROJECT_VERSION}+${PHOTONGATE_GIT_COMMIT}")
