# photongate_detect: linear-mode and Geiger-mode focal-plane detector models and the
# detections file. Uses only sim/core and sim/sim_records.h of the simulator.
add_library(photongate_detect STATIC
  apd_geiger.cpp apd_linear.cpp detector.cpp detect_records.cpp detect_stage.cpp)
target_link_libraries(photongate_detect
  PUBLIC photongate_records photongate_core
  PRIVATE TBB::tbb)
