include(GoogleTest)

# Unit tests: one executable per source folder, each test < 1 s.
function(photongate_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main GTest::gmock)
  target_include_directories(${name} PRIVATE ${PHOTONGATE_INCLUDE_ROOT})
  target_compile_definitions(${name} PRIVATE
    PHOTONGATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PHOTONGATE_BINARY="$<TARGET_FILE:photongate>")
  if(PHOTONGATE_SANITIZE)
    target_compile_definitions(${name} PRIVATE PHOTONGATE_SANITIZED=1)
  endif()
  add_dependencies(${name} photongate)
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

# A test written as a Python script run against the photongate binary (PHOTONGATE_BINARY).
function(photongate_script_test name script)
  cmake_parse_arguments(T "" "" "LABELS" ${ARGN})
  add_test(NAME ${name} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/${script} -v)
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}"
    ENVIRONMENT "PHOTONGATE_BINARY=$<TARGET_FILE:photongate>")
endfunction()

photongate_test(unit_core_tests
  SOURCES unit/sim/core/config_test.cpp unit/sim/core/rng_test.cpp unit/sim/core/frames_test.cpp unit/sim/core/h5_test.cpp unit/sim/core/sampling_test.cpp
          unit/sim/core/interrupt_test.cpp unit/sim/core/moments_test.cpp unit/sim/core/journal_test.cpp
          unit/sim/core/zero_pages_test.cpp
  LIBS photongate_core LABELS unit)
photongate_test(unit_scene_tests
  SOURCES unit/sim/scene/obj_loader_test.cpp unit/sim/scene/dem_loader_test.cpp unit/sim/scene/occlusion_test.cpp
          unit/sim/scene/crs_test.cpp unit/sim/scene/voxel_grid_test.cpp
  LIBS photongate_sim GDAL::GDAL LABELS unit)
photongate_test(unit_sim_tests
  SOURCES unit/sim/scanner/pulse_test.cpp unit/sim/capture/time_binning_test.cpp unit/sim/capture/pixel_sampling_test.cpp
          unit/sim/scene/material_test.cpp unit/sim/scene/brdf_test.cpp unit/sim/scene/medium_test.cpp unit/sim/photon/atmosphere_test.cpp unit/sim/sim_config_test.cpp
          unit/sim/platform/trajectory_test.cpp unit/sim/platform/platform_test.cpp
  LIBS photongate_sim LABELS unit)
photongate_test(unit_detect_tests
  SOURCES unit/detect/apd_geiger_test.cpp unit/detect/apd_linear_test.cpp unit/detect/range_calibration_test.cpp
  LIBS photongate_detect LABELS unit)
# The pipeline library (apps/pipeline) without the command line.
photongate_test(unit_pipeline_tests
  SOURCES unit/apps/pipeline_library_test.cpp
  LIBS photongate_pipeline LABELS unit)
photongate_test(unit_products_tests
  SOURCES unit/products/las_io_test.cpp unit/products/laz_io_test.cpp unit/products/georef_test.cpp unit/products/dem_test.cpp unit/products/filters_test.cpp
          unit/products/accuracy_test.cpp unit/products/plot_test.cpp
  LIBS photongate_products photongate_sim GDAL::GDAL LABELS unit)
# Real public LAS files: tests/support/test_support.h, real_data() (tests/data/real/README.md).
# The Geiger noise model and the automatic density filter (issue 5).
photongate_test(unit_products_noise_tests
  SOURCES unit/products/noise_model_test.cpp unit/products/denoise_auto_test.cpp unit/products/first_photon_test.cpp
  LIBS photongate_products photongate_detect LABELS unit)
photongate_test(integration_points_denoise_tests
  SOURCES integration/points_denoise_geiger_test.cpp
  LIBS photongate_core nlohmann_json::nlohmann_json LABELS integration)
photongate_test(physics_tests
  SOURCES physics/range_equation_test.cpp physics/brdf_return_test.cpp physics/sun_test.cpp physics/atmosphere_test.cpp physics/multibounce_test.cpp physics/geometry_test.cpp physics/media_test.cpp physics/support.cpp
  LIBS photongate_sim TBB::tbb LABELS physics)
photongate_test(integration_tests
  SOURCES integration/cli_test.cpp integration/detect_cli_test.cpp integration/las_independent_test.cpp integration/laz_input_test.cpp integration/real_las_test.cpp
          integration/spaceborne_test.cpp
  LIBS photongate_sim photongate_detect photongate_products LABELS integration)
photongate_test(integration_calibration_tests
  SOURCES integration/calibration_planes_test.cpp integration/demo_calibration_test.cpp
  LIBS photongate_products nlohmann_json::nlohmann_json LABELS integration)
photongate_test(integration_pipeline_tests
  SOURCES integration/pipeline_test.cpp integration/survey_test.cpp integration/file_summary_test.cpp
           integration/distributed_simulate_test.cpp
  LIBS photongate_pipeline nlohmann_json::nlohmann_json LABELS integration)
photongate_test(integration_budget_tests
  SOURCES integration/budget_replicate_test.cpp
  LIBS photongate_products nlohmann_json::nlohmann_json LABELS integration)

# The numerical stress suite (issue 13): the simulator at the edges of its range against closed
# forms. Label `stress`; every case is fast enough for the default run.
photongate_test(stress_tests
  SOURCES stress/numerical_stress_test.cpp physics/support.cpp
  LIBS photongate_sim TBB::tbb GDAL::GDAL LABELS stress)
# A million spaceborne pulses pooled by `info` (about 20 s): label slow, outside the default run
# (ctest --preset slow runs it).
photongate_script_test(StressRun.MillionPulsesPooledExactlyInBoundedMemory stress/test_million_pulses.py
                       LABELS "stress;slow")

# The bad-input catalogue (issue 13): every case a non-zero exit with a message naming the problem.
photongate_test(bad_inputs_tests
  SOURCES bad_inputs/bad_inputs_test.cpp bad_inputs/catalogue_test.cpp
  LIBS nlohmann_json::nlohmann_json LABELS integration)

# photongate under mpirun (2 and 3 ranks, oversubscribed on small machines).
photongate_test(integration_mpi_tests
  SOURCES integration/mpi_test.cpp
  LIBS nlohmann_json::nlohmann_json LABELS integration)
target_compile_definitions(integration_mpi_tests PRIVATE PHOTONGATE_MPIEXEC="${MPIEXEC_EXECUTABLE}")

if(PHOTONGATE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The Python module (apps/python): its tests run with the module the build just made.
if(PHOTONGATE_BUILD_PYTHON)
  add_test(NAME Python.Module COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_module.py -v)
  set_tests_properties(Python.Module PROPERTIES LABELS "integration;python"
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PHOTONGATE_BINARY=$<TARGET_FILE:photongate>"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()

# The report pages in headless Chromium: they load without errors, every image decodes, every
# number equals the JSON it names (tests/report/check_report_page.py).
photongate_script_test(ReportPages.OpenInABrowserAndMatchTheirJson report/test_report_pages.py
                       LABELS "integration;report")
set_tests_properties(ReportPages.OpenInABrowserAndMatchTheirJson PROPERTIES
                     SKIP_REGULAR_EXPRESSION "skipped=")
if(PHOTONGATE_SANITIZE)
  # Writing SVG, Cairo 1.16 leaves ~18 KB (its recording of the figure, pixman images) reachable
  # only from fontconfig's caches at exit; PNG and PDF leave nothing (docs/reliability.md). The
  # leak check is off for this test alone; ASan and UBSan stay on.
  set_property(TEST ReportPages.OpenInABrowserAndMatchTheirJson APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=alloc_dealloc_mismatch=0:detect_leaks=0")
endif()

# Interrupted runs (SIGINT, SIGTERM) remove their partial files and die by the signal.
photongate_script_test(Interrupt.RemovesPartialFilesAndDiesByTheSignal python/test_interrupt.py LABELS "integration")
photongate_script_test(Resume.InterruptedSimulateResumesByteIdentical python/test_resume.py LABELS "integration")

# Peak memory of simulate and detect does not follow the number of pulses (streaming).
photongate_script_test(Memory.SimulateAndDetectHoldNoPerPulseState python/test_memory.py LABELS "integration")
if(PHOTONGATE_SANITIZE)
  # ASan keeps freed memory in its quarantine (256 MB): the peak then follows what was freed.
  set_property(TEST Memory.SimulateAndDetectHoldNoPerPulseState APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=alloc_dealloc_mismatch=0:quarantine_size_mb=0")
endif()

# The generated key tables in docs/ are current and list every key the readers read.
photongate_script_test(DocsKeys.TablesAreGeneratedAndListEveryKey python/test_docs_keys.py LABELS "integration")

# photongate's LAS files against an independent check of the specification's header rules.
photongate_script_test(LasSpec.PhotongateFilesFollowTheSpecification python/test_las_spec.py LABELS "integration")
