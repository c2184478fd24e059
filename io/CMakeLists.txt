# bomhe_io: the file formats the bomhe command and the Python module share (CSV and MATLAB records,
# JSON model / learn-spec / result files, the output rule, record checks) and the gnuplot figures.
find_package(nlohmann_json 3.11 REQUIRED)
find_package(ZLIB REQUIRED)  # MATLAB v5/v7 compressed data elements (io/record_mat.cpp)
file(GLOB BOMHE_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(BOMHE_IO_SOURCES ${BOMHE_IO_SOURCES} PARENT_SCOPE)  # the fuzz targets compile them in
add_library(bomhe_io STATIC ${BOMHE_IO_SOURCES})
set_target_properties(bomhe_io PROPERTIES POSITION_INDEPENDENT_CODE ON)  # linked into the Python module
# Headers are included as "io/xxx.hpp".
target_include_directories(bomhe_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bomhe_io PUBLIC bomhe nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_options(bomhe_io PRIVATE ${BOMHE_WARNINGS})
# MATLAB v7.3 records (HDF5) when libhdf5 is installed (Debian libhdf5-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 IMPORTED_TARGET GLOBAL hdf5)
if(TARGET PkgConfig::HDF5)
  target_link_libraries(bomhe_io PUBLIC PkgConfig::HDF5)
  target_compile_definitions(bomhe_io PRIVATE BOMHE_HAVE_HDF5)
  set(BOMHE_IO_HDF5 ON PARENT_SCOPE)
endif()
# libmatio writes the test suite's MATLAB files (an implementation independent of the reader).
pkg_check_modules(MATIO IMPORTED_TARGET GLOBAL matio)
