cmake_minimum_required(VERSION 3.25)
project(bomhe VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Data-driven moving horizon estimation by Bayesian optimisation")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BOMHE_WERROR "Treat compiler warnings as errors" OFF)
option(BOMHE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BOMHE_BUILD_TESTS "Build the test suite" ON)
option(BOMHE_BUILD_APPS "Build the bomhe command" ON)
option(BOMHE_BUILD_BENCH "Build the benchmarks" ON)
# MPI for `mpirun -n K bomhe learn|fleet` (docs/scale-out.md): ON by default when an MPI (Debian's
# OpenMPI, libopenmpi-dev) is found; the library never needs it.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  option(BOMHE_MPI "Build the MPI executor and the MPI fleet into the bomhe command" ON)
else()
  option(BOMHE_MPI "Build the MPI executor and the MPI fleet into the bomhe command" OFF)
endif()
if(BOMHE_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "BOMHE_MPI=ON but no MPI was found (Debian: libopenmpi-dev)")
endif()

set(BOMHE_WARNINGS -Wall -Wextra)
if(BOMHE_WERROR)
  list(APPEND BOMHE_WARNINGS -Werror)
endif()
if(BOMHE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(BomheDependencies)
find_package(nlohmann_json 3.11 REQUIRED)

# One library, three layers: models -> solvers -> engine (tests/test_layering checks the direction).
file(GLOB BOMHE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/models/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/solvers/*/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/engine/*.cpp)
add_library(bomhe ${BOMHE_SOURCES})
add_library(bomhe::bomhe ALIAS bomhe)
set_target_properties(bomhe PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME bomhe)
target_compile_options(bomhe PRIVATE ${BOMHE_WARNINGS})
target_include_directories(bomhe
  PUBLIC  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bomhe
  PUBLIC  Eigen3::Eigen
  PRIVATE bomhe_ipopt bomhe_cholmod bomhe_slicot NLopt::nlopt_cxx nlohmann_json::nlohmann_json Threads::Threads)

# io/: the file formats (CSV/MATLAB records, JSON model, learn-spec and result files, atomic
# writes, figures) that the command and the Python module share; a layer below both.
add_subdirectory(io)
# libFuzzer targets for the readers (clang only): -DBOMHE_FUZZ=ON, run by scripts/fuzz.sh.
option(BOMHE_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(BOMHE_FUZZ)
  include(${PROJECT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
endif()
if(BOMHE_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(BOMHE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(BOMHE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The Python module (python/): AUTO (the default) builds it whenever the interpreter, NumPy and
# pybind11 are found — decided at every configure, so a tree first configured before they were
# installed (scripts/demo.sh installs only what the command needs) picks them up later. Never in
# the sanitizer build: an ASan-instrumented extension cannot load into a plain python3.
set(BOMHE_BUILD_PYTHON AUTO CACHE STRING "Build the Python module bomhe (pybind11): AUTO, ON or OFF")
set_property(CACHE BOMHE_BUILD_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(bomhe_python OFF)
if(NOT BOMHE_BUILD_PYTHON STREQUAL "OFF" AND NOT BOMHE_SANITIZE)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's, which has NumPy; PATH may hold another one
  endif()
  find_package(Python 3.8 COMPONENTS Interpreter Development.Module NumPy)
  if(Python_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    set(bomhe_python ON)
  elseif(BOMHE_BUILD_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "BOMHE_BUILD_PYTHON=ON but python3 with NumPy and pybind11 was not found")
  endif()
endif()
if(bomhe_python)
  add_subdirectory(python)
endif()

include(BomheInstall)
