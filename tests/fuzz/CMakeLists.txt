# libFuzzer targets for the file readers (-DBOMHE_FUZZ=ON, clang only). Included from the top-level
# CMakeLists.txt. scripts/fuzz.sh builds and runs them (see tests/fuzz/README.md).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BOMHE_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
endif()
find_package(ZLIB REQUIRED)
# The readers (io/ and the learner's checkpoint reader) compiled once with libFuzzer's coverage
# instrumentation, so that every target's search sees their branches.
add_library(bomhe_fuzz_readers STATIC ${BOMHE_IO_SOURCES} ${PROJECT_SOURCE_DIR}/engine/checkpoint.cpp)
target_include_directories(bomhe_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(bomhe_fuzz_readers PUBLIC bomhe nlohmann_json::nlohmann_json ZLIB::ZLIB)
if(TARGET PkgConfig::HDF5)  # MATLAB v7.3 records (io/record_mat.cpp)
  target_link_libraries(bomhe_fuzz_readers PUBLIC PkgConfig::HDF5)
  target_compile_definitions(bomhe_fuzz_readers PRIVATE BOMHE_HAVE_HDF5)
endif()
target_compile_options(bomhe_fuzz_readers PRIVATE ${BOMHE_WARNINGS} -fsanitize=fuzzer-no-link,address,undefined)
foreach(name fuzz_record_csv fuzz_json fuzz_learn_spec fuzz_checkpoint fuzz_record_mat fuzz_record_mat73)
  add_executable(${name} ${CMAKE_CURRENT_LIST_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE bomhe_fuzz_readers)
  target_compile_options(${name} PRIVATE ${BOMHE_WARNINGS} -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
