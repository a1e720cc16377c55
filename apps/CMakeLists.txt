add_subdirectory(pipeline)

# The command line (command specs, the CLI11 parser): a library so the binary and the Python
# module run the same code.
add_library(photongate_cli STATIC cli.cpp key_flags.cpp cmd_simulate.cpp cmd_detect.cpp cmd_points.cpp cmd_dem.cpp cmd_compare.cpp
  cmd_run.cpp cmd_survey.cpp cmd_study.cpp cmd_replicate.cpp cmd_validate.cpp cmd_info.cpp scene_file.cpp)
target_link_libraries(photongate_cli PUBLIC photongate_pipeline photongate_sim photongate_detect photongate_products
  PRIVATE glm::glm CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(photongate_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(photongate main.cpp)
target_link_libraries(photongate PRIVATE photongate_cli)

add_subdirectory(python)
