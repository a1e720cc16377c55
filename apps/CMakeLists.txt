find_package(OpenSSL REQUIRED)
# The pipeline layer (run, study, error budget): a library so tests can link it.
add_library(photongate_pipeline STATIC pipeline.cpp hash.cpp error_budget.cpp study.cpp replicate.cpp survey.cpp mpi_world.cpp)
target_link_libraries(photongate_pipeline
  PUBLIC photongate_sim photongate_detect photongate_products nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto MPI::MPI_C)
target_compile_definitions(photongate_pipeline PRIVATE PHOTONGATE_VERSION="${PROJECT_VERSION}+${PHOTONGATE_GIT_COMMIT}")

add_executable(photongate main.cpp cmd_simulate.cpp cmd_detect.cpp cmd_points.cpp cmd_dem.cpp cmd_compare.cpp
  cmd_run.cpp cmd_survey.cpp cmd_study.cpp cmd_replicate.cpp cmd_validate.cpp cmd_info.cpp scene_file.cpp)
target_link_libraries(photongate PRIVATE photongate_pipeline photongate_sim photongate_detect photongate_products
  glm::glm CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(photongate PRIVATE PHOTONGATE_VERSION="${PROJECT_VERSION}+${PHOTONGATE_GIT_COMMIT}")
