find_package(GTest REQUIRED)
include(GoogleTest)

# One gtest binary per layer, built from the files of its folder, so that adding a test is adding a
# file. Labels: "unit" (models, solvers, engine, io, no_allocation; fast, run again under the
# sanitizers), "cli" (drive the built `bomhe` command), "accuracy" (seeded studies),
# "integration" (tests/scripts/*.sh and the Python suite). tests/support/ is shared code.
file(GLOB BOMHE_TEST_SUPPORT CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(bomhe_test_support STATIC ${BOMHE_TEST_SUPPORT})
target_include_directories(bomhe_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(bomhe_test_support PUBLIC bomhe GTest::gtest bomhe_ipopt bomhe_cholmod NLopt::nlopt_cxx)
target_compile_options(bomhe_test_support PRIVATE ${BOMHE_WARNINGS})

# Test code is compiled in unity batches (the Eigen and GoogleTest instantiations the files share
# are then compiled once per batch, not once per file: most of a test file's compile time) and, for
# the fast labels, at -O1: the numerics under test are the library's, built with the project's own
# flags. The accuracy studies (header-only models such as the reactor are instantiated in the test
# code) and the allocation counts (-O1 elides a plain new/delete pair) keep the project's flags.
set(BOMHE_TEST_UNITY_BATCH 8 CACHE STRING "Test files per unity translation unit (1: no unity build)")

function(bomhe_add_test_binary name label optimize)
  set(srcs ${ARGN})
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE bomhe_test_support GTest::gtest_main Threads::Threads)
  target_compile_options(${name} PRIVATE ${BOMHE_WARNINGS})
  if(NOT optimize)
    # GCC 12 at -O1 reports Eigen's DenseStorage moves as maybe-uninitialized (false positives).
    target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1 -Wno-maybe-uninitialized>)
  endif()
  target_compile_definitions(${name} PRIVATE
    BOMHE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BOMHE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  list(LENGTH srcs count)
  if(BOMHE_TEST_UNITY_BATCH GREATER 1 AND count GREATER 1)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${BOMHE_TEST_UNITY_BATCH})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60)
endfunction()

function(bomhe_test_folder name label folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(label STREQUAL "accuracy" OR folder STREQUAL "no_allocation")
    bomhe_add_test_binary(${name} ${label} TRUE ${srcs})
  else()
    bomhe_add_test_binary(${name} ${label} FALSE ${srcs})
  endif()
endfunction()

bomhe_test_folder(unit_models unit models)
bomhe_test_folder(unit_solvers unit solvers)
bomhe_test_folder(unit_engine unit engine)
# Counts heap allocations by replacing the global operator new: a binary of its own.
bomhe_test_folder(unit_no_allocation unit no_allocation)
bomhe_test_folder(unit_io unit io)
target_link_libraries(unit_io PRIVATE bomhe_io)

# A test file left at the top of tests/ still builds and runs (label unit) until it finds its folder.
file(GLOB BOMHE_LOOSE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(BOMHE_LOOSE_TESTS)
  message(WARNING "tests/: move these files into the folder of their layer: ${BOMHE_LOOSE_TESTS}")
  bomhe_add_test_binary(unit_loose unit FALSE ${BOMHE_LOOSE_TESTS})
  target_link_libraries(unit_loose PRIVATE bomhe_io nlohmann_json::nlohmann_json)
endif()

# The command's tests and the accuracy studies (some drive the command: identify → learn → validate)
# need the built `bomhe`; they are not part of the sanitizer configuration, which builds no apps.
if(TARGET bomhe_cli)
  bomhe_test_folder(cli_tests cli cli)
  bomhe_test_folder(accuracy_tests accuracy accuracy)
  foreach(name cli_tests accuracy_tests)
    target_link_libraries(${name} PRIVATE bomhe_io nlohmann_json::nlohmann_json)
    target_compile_definitions(${name} PRIVATE BOMHE_CLI_PATH="$<TARGET_FILE:bomhe_cli>")
    add_dependencies(${name} bomhe_cli)
  endforeach()
endif()

# MATLAB records: the tests write v5 / v7.3 files with libmatio itself.
if(TARGET PkgConfig::MATIO)
  foreach(name unit_io cli_tests)
    if(TARGET ${name})
      target_link_libraries(${name} PRIVATE PkgConfig::MATIO)
      target_compile_definitions(${name} PRIVATE BOMHE_TEST_HAVE_MATIO)
    endif()
  endforeach()
endif()

# Shell-level tests (install + consumer project, the CLI end to end, layering, format) live in
# tests/scripts.
file(GLOB BOMHE_SCRIPT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_*.sh)
foreach(script ${BOMHE_SCRIPT_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${script} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "integration" TIMEOUT 600)
endforeach()
