add_executable(photongate main.cpp cmd_simulate.cpp cmd_detect.cpp cmd_points.cpp cmd_dem.cpp cmd_compare.cpp cmd_validate.cpp cmd_info.cpp scene_file.cpp)
target_link_libraries(photongate PRIVATE photongate_sim photongate_detect photongate_products glm::glm CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(photongate PRIVATE PHOTONGATE_VERSION="${PROJECT_VERSION}+${PHOTONGATE_GIT_COMMIT}")
