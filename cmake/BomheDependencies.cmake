# Every dependency comes from Debian 12's archive; docs/dependencies.md says why each is here.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Ipopt 3.11 ships only a pkg-config file.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
add_library(bomhe_ipopt INTERFACE)
target_link_libraries(bomhe_ipopt INTERFACE PkgConfig::IPOPT)
# Ipopt's headers use the deprecated register keyword etc.; treat them as system headers.
target_include_directories(bomhe_ipopt SYSTEM INTERFACE ${IPOPT_INCLUDE_DIRS})

# SuiteSparse 5.12 has neither CMake config nor .pc files.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(bomhe_cholmod INTERFACE)
target_include_directories(bomhe_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(bomhe_cholmod INTERFACE ${CHOLMOD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})

# The C++ build of NLopt: the plain C library lacks some algorithms.
find_package(NLopt REQUIRED CONFIG NAMES NLopt
             PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx NO_DEFAULT_PATH)
if(NOT TARGET NLopt::nlopt_cxx)
  message(FATAL_ERROR "NLopt's C++ build (libnlopt-cxx-dev) is required: target NLopt::nlopt_cxx not found")
endif()

# SLICOT (Fortran, no header, no CMake config or .pc file): subspace identification. Linked with
# the reference LAPACK/BLAS it was built against. Full library paths (not imported targets) so the
# installed export needs nothing beyond these find_library calls.
find_library(SLICOT_LIBRARY slicot REQUIRED)
find_package(LAPACK REQUIRED)
add_library(bomhe_slicot INTERFACE)
target_link_libraries(bomhe_slicot INTERFACE ${SLICOT_LIBRARY} ${LAPACK_LIBRARIES})
