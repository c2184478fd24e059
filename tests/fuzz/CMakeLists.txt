# libFuzzer targets for the file readers (-DBOMHE_FUZZ=ON, clang only). Included from the top-level
# CMakeLists.txt. scripts/fuzz.sh builds and runs them (see tests/fuzz/README.md).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BOMHE_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
endif()
find_package(ZLIB REQUIRED)
foreach(name fuzz_record_csv fuzz_json fuzz_learn_spec fuzz_record_mat fuzz_record_mat73)
  # The readers are compiled into the target itself so that libFuzzer's coverage sees them.
  add_executable(${name} ${CMAKE_CURRENT_LIST_DIR}/${name}.cpp ${BOMHE_IO_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE bomhe nlohmann_json::nlohmann_json ZLIB::ZLIB)
  if(TARGET PkgConfig::HDF5)
    target_link_libraries(${name} PRIVATE PkgConfig::HDF5)
    target_compile_definitions(${name} PRIVATE BOMHE_HAVE_HDF5)
  endif()
  target_compile_options(${name} PRIVATE ${BOMHE_WARNINGS} -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# The learner's checkpoint reader (engine/checkpoint.cpp, compiled in for coverage).
add_executable(fuzz_checkpoint ${CMAKE_CURRENT_LIST_DIR}/fuzz_checkpoint.cpp ${PROJECT_SOURCE_DIR}/engine/checkpoint.cpp)
target_link_libraries(fuzz_checkpoint PRIVATE bomhe nlohmann_json::nlohmann_json)
target_compile_options(fuzz_checkpoint PRIVATE ${BOMHE_WARNINGS} -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_checkpoint PRIVATE -fsanitize=fuzzer,address,undefined)
