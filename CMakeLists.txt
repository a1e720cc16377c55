cmake_minimum_required(VERSION 3.25)
# C is required: PCL's VTK config (products/) looks for MPI::MPI_C.
project(photongate VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(PHOTONGATE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PHOTONGATE_BUILD_BENCH "Build the Google Benchmark programs in tests/bench" OFF)
option(PHOTONGATE_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(PHOTONGATE_FUZZ "Build the libFuzzer harnesses in tests/fuzz (clang; ASan + UBSan)" OFF)
option(PHOTONGATE_BUILD_PYTHON "Build the Python module (pybind11)" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

if(PHOTONGATE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Eigen turns off its "malloc is 16-byte aligned" assumption under ASan, so our instrumented
  # code would hand offset pointers to the uninstrumented PCL, which frees them with free().
  # Keep the release build's allocation path (glibc malloc is 16-byte aligned on x86-64).
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1 PHOTONGATE_LEAK_CHECK=1)
endif()
# libFuzzer (tests/fuzz, scripts/fuzz.sh): every library instrumented for coverage and checked
# by ASan + UBSan; the harnesses link libFuzzer's main.
if(PHOTONGATE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PHOTONGATE_FUZZ needs clang (libFuzzer): use the fuzz preset")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1 PHOTONGATE_LEAK_CHECK=1)
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Every library is position independent, so the Python module (apps/python, a shared object)
# links the same static libraries the binary does. -fno-semantic-interposition keeps GCC
# inlining and binding our own functions as it does without -fPIC (nothing interposes them).
option(PHOTONGATE_PIC "position-independent code (needed by the Python module)" ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ${PHOTONGATE_PIC})
if(PHOTONGATE_PIC)
  add_compile_options(-fno-semantic-interposition)
endif()

find_package(embree 3 REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
# zlib: the cube writer deflates chunks itself, in parallel (sim/core/h5.h compress_chunk).
find_package(ZLIB REQUIRED)
# Open MPI, C API only (apps/mpi_world.cpp): ranks split simulate's pulses and study's points.
find_package(MPI REQUIRED COMPONENTS C)
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
if(NOT TARGET photongate::geographiclib)
  add_library(photongate::geographiclib INTERFACE IMPORTED)
  set_target_properties(photongate::geographiclib PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${GeographicLib_LIBRARIES}")
endif()

# The repository root is the include root: #include "sim/core/units.h".
set(PHOTONGATE_INCLUDE_ROOT ${CMAKE_CURRENT_SOURCE_DIR})
execute_process(COMMAND git rev-parse --short HEAD
                WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE PHOTONGATE_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT PHOTONGATE_GIT_COMMIT)
  set(PHOTONGATE_GIT_COMMIT "unknown")
endif()

add_subdirectory(sim)
add_subdirectory(detect)
add_subdirectory(products)
add_subdirectory(apps)

if(PHOTONGATE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(PHOTONGATE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
# tests/CMakeLists.txt adds tests/bench itself; without the test suite, add the benchmarks here.
if(PHOTONGATE_BUILD_BENCH AND NOT PHOTONGATE_BUILD_TESTS)
  add_subdirectory(tests/bench)
endif()
