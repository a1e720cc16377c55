# The orchestration library: run (the stage pipeline, its keys, manifest and cache), study,
# replicate, survey, the error budget, MPI. The CLI's commands (apps/cmd_*.cpp) and the Python
# module (apps/python) both call it.
find_package(OpenSSL REQUIRED)
add_library(photongate_pipeline STATIC pipeline.cpp hash.cpp error_budget.cpp study.cpp replicate.cpp report_page.cpp survey.cpp mpi_world.cpp
  file_summary.cpp distributed_simulate.cpp)
target_link_libraries(photongate_pipeline
  PUBLIC photongate_sim photongate_detect photongate_products nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto MPI::MPI_C)
