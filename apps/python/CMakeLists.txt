# The Python module: `import photongate` (docs/python.md). A pybind11 extension
# (photongate._native) over the CLI's own command runner and the file readers, and a small
# pure-Python package around it; both land in ${CMAKE_BINARY_DIR}/python.
if(NOT PHOTONGATE_BUILD_PYTHON)
  return()
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)
set(PHOTONGATE_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
pybind11_add_module(photongate_native MODULE native.cpp)
set_target_properties(photongate_native PROPERTIES OUTPUT_NAME _native
  LIBRARY_OUTPUT_DIRECTORY ${PHOTONGATE_PYTHON_DIR}/photongate)
target_link_libraries(photongate_native PRIVATE photongate_cli photongate_pipeline nlohmann_json::nlohmann_json)
target_include_directories(photongate_native PRIVATE ${PHOTONGATE_INCLUDE_ROOT})
target_compile_definitions(photongate_native PRIVATE
  PHOTONGATE_BINARY_PATH="$<TARGET_FILE:photongate>")
add_dependencies(photongate_native photongate)
# The pure-Python part, copied whenever it changes.
add_custom_command(OUTPUT ${PHOTONGATE_PYTHON_DIR}/photongate/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/photongate/__init__.py ${PHOTONGATE_PYTHON_DIR}/photongate/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/photongate/__init__.py)
add_custom_target(photongate_python ALL DEPENDS photongate_native ${PHOTONGATE_PYTHON_DIR}/photongate/__init__.py)
