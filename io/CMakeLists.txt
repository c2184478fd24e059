# bomhe_io: the file formats the bomhe command and the Python module share (CSV and MATLAB records,
# JSON model / learn-spec / result files, atomic writes, record checks) and the gnuplot figures.
find_package(nlohmann_json 3.11 REQUIRED)
file(GLOB BOMHE_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(BOMHE_IO_SOURCES ${BOMHE_IO_SOURCES} PARENT_SCOPE)  # the fuzz targets compile them in
add_library(bomhe_io STATIC ${BOMHE_IO_SOURCES})
set_target_properties(bomhe_io PROPERTIES POSITION_INDEPENDENT_CODE ON)  # linked into the Python module
# Headers are included as "io/xxx.hpp".
target_include_directories(bomhe_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bomhe_io PUBLIC bomhe nlohmann_json::nlohmann_json)
target_compile_options(bomhe_io PRIVATE ${BOMHE_WARNINGS})
# MATLAB records (record_mat.cpp) when libmatio is installed (Debian libmatio-dev, with HDF5: v7.3).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO IMPORTED_TARGET GLOBAL matio)
if(TARGET PkgConfig::MATIO)
  target_link_libraries(bomhe_io PRIVATE PkgConfig::MATIO)
  target_compile_definitions(bomhe_io PRIVATE BOMHE_HAVE_MATIO)
endif()
