# The bomhe command: apps/*.cpp (parsing, progress, one file per subcommand) on top of bomhe_io
# (io/: file formats and figures). No numerics here; everything is the library's.

if(BOMHE_MPI)
  add_library(bomhe_mpi STATIC ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_world.cpp)
  target_include_directories(bomhe_mpi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bomhe_mpi PUBLIC bomhe PRIVATE MPI::MPI_CXX Threads::Threads)
  target_compile_options(bomhe_mpi PRIVATE ${BOMHE_WARNINGS})
endif()

file(GLOB BOMHE_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(BOMHE_APP_SOURCES)
  find_package(CLI11 REQUIRED)
  add_executable(bomhe_cli ${BOMHE_APP_SOURCES})
  set_target_properties(bomhe_cli PROPERTIES OUTPUT_NAME bomhe)
  target_include_directories(bomhe_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bomhe_cli PRIVATE BOMHE_VERSION="${PROJECT_VERSION}")
  target_link_libraries(bomhe_cli PRIVATE bomhe_io bomhe nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
  target_compile_options(bomhe_cli PRIVATE ${BOMHE_WARNINGS})
  # MPI (apps/mpi/, docs/scale-out.md): `mpirun -n K bomhe learn|fleet` shares the work over the
  # ranks. On by default when an MPI is found (Debian: libopenmpi-dev); without it the command is the
  # same and runs in one process.
  if(TARGET bomhe_mpi)
    target_link_libraries(bomhe_cli PRIVATE bomhe_mpi)
    target_compile_definitions(bomhe_cli PRIVATE BOMHE_HAVE_MPI=1)
  endif()
  install(TARGETS bomhe_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
