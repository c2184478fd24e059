find_package(GTest REQUIRED)
include(GoogleTest)

# Convention: tests/test_*.cpp are unit tests (label "unit"), tests/accuracy_*.cpp are seeded
# accuracy studies (label "accuracy"). One executable per file; tests/support/ is shared code.
file(GLOB BOMHE_TEST_SUPPORT CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(bomhe_test_support STATIC ${BOMHE_TEST_SUPPORT})
target_include_directories(bomhe_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(bomhe_test_support PUBLIC bomhe GTest::gtest bomhe_ipopt bomhe_cholmod NLopt::nlopt_cxx)
target_compile_options(bomhe_test_support PRIVATE ${BOMHE_WARNINGS})

function(bomhe_add_test_files label)
  foreach(src ${ARGN})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE bomhe_test_support GTest::gtest_main Threads::Threads)
    target_compile_options(${name} PRIVATE ${BOMHE_WARNINGS})
    target_compile_definitions(${name} PRIVATE
      BOMHE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BOMHE_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

file(GLOB BOMHE_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
file(GLOB BOMHE_ACCURACY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/accuracy_*.cpp)
bomhe_add_test_files(unit ${BOMHE_UNIT_TESTS})
bomhe_add_test_files(accuracy ${BOMHE_ACCURACY_TESTS})

# Shell-level tests (install + consumer project, the CLI end to end) live in tests/scripts.
file(GLOB BOMHE_SCRIPT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_*.sh)
foreach(script ${BOMHE_SCRIPT_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${script} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "integration" TIMEOUT 600)
endforeach()

# The file formats: tests/test_io_*.cpp and tests/test_cli_*.cpp link bomhe_io (io/).
file(GLOB BOMHE_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_io_*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_*.cpp)
foreach(src ${BOMHE_IO_TESTS})
  get_filename_component(name ${src} NAME_WE)
  target_link_libraries(${name} PRIVATE bomhe_io)
  if(TARGET bomhe_cli)
    target_compile_definitions(${name} PRIVATE BOMHE_CLI_PATH="$<TARGET_FILE:bomhe_cli>")
  endif()
endforeach()
# MATLAB records: the test writes v5 / v7.3 files with libmatio itself.
if(TARGET PkgConfig::MATIO)
  foreach(name test_io_mat test_cli_mat)
    target_link_libraries(${name} PRIVATE PkgConfig::MATIO)
    target_compile_definitions(${name} PRIVATE BOMHE_TEST_HAVE_MATIO)
  endforeach()
endif()


# The symbolic reactor reads the shipped model file (docs/examples/reactor.json) with io/.
if(TARGET accuracy_symbolic_reactor)
  target_link_libraries(accuracy_symbolic_reactor PRIVATE bomhe_io)
endif()

# The real-data acceptance test and the heat study from the identified model drive the bomhe
# command (identify → learn → validate; simulate → learn → estimate).
foreach(name accuracy_real_data accuracy_heat_subspace)
  if(TARGET bomhe_cli AND TARGET ${name})
    target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json)
    target_compile_definitions(${name} PRIVATE BOMHE_CLI_PATH="$<TARGET_FILE:bomhe_cli>")
    add_dependencies(${name} bomhe_cli)
  endif()
endforeach()
