# photongate_detect: linear-mode and Geiger-mode focal-plane detector models and the
# detections file. Uses only sim/core and sim/sim_records.h of the simulator.
# The detections file on its own, for products/ (which may read it but not run detectors).
add_library(photongate_detect_records STATIC detect_records.cpp range_calibration.cpp)
target_link_libraries(photongate_detect_records PUBLIC photongate_records photongate_core PRIVATE nlohmann_json::nlohmann_json)

add_library(photongate_detect STATIC
  apd_geiger.cpp apd_linear.cpp detector.cpp detect_stage.cpp receiver_calibration.cpp
  return_timing.cpp)
target_link_libraries(photongate_detect
  PUBLIC photongate_detect_records photongate_records photongate_core
  PRIVATE TBB::tbb)
