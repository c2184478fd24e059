# The bomhe command: apps/*.cpp (parsing, progress, one file per subcommand) on top of bomhe_io
# (io/: file formats and figures). No numerics here; everything is the library's.

file(GLOB BOMHE_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(BOMHE_APP_SOURCES)
  find_package(CLI11 REQUIRED)
  add_executable(bomhe_cli ${BOMHE_APP_SOURCES})
  set_target_properties(bomhe_cli PROPERTIES OUTPUT_NAME bomhe)
  target_include_directories(bomhe_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bomhe_cli PRIVATE BOMHE_VERSION="${PROJECT_VERSION}")
  target_link_libraries(bomhe_cli PRIVATE bomhe_io bomhe nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
  target_compile_options(bomhe_cli PRIVATE ${BOMHE_WARNINGS})
  install(TARGETS bomhe_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
