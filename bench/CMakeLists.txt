file(GLOB BOMHE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
if(BOMHE_BENCH_SOURCES)
  find_package(benchmark REQUIRED)
  foreach(src ${BOMHE_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE bomhe bomhe_ipopt bomhe_cholmod NLopt::nlopt_cxx
                                          benchmark::benchmark Threads::Threads)
    target_compile_options(${name} PRIVATE ${BOMHE_WARNINGS})
  endforeach()
  # The hand-written block-tridiagonal floor that bench_mhe holds the CHOLMOD path to.
  if(TARGET bench_mhe)
    target_sources(bench_mhe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/block_tridiagonal_reference.cpp)
    # The symbolic reactor is read from docs/examples/reactor.json through io/.
    target_link_libraries(bench_mhe PRIVATE bomhe_io)
    target_compile_definitions(bench_mhe PRIVATE BOMHE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()
