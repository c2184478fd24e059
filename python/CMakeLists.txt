# The Python module `bomhe` (pybind11): python/src/*.cpp build the extension `bomhe._bomhe`,
# python/bomhe/ is the thin pure-Python layer. The package is assembled in <build>/python/bomhe so
# that PYTHONPATH=<build>/python imports it from the build tree; `cmake --install` puts it in the
# interpreter's site directory relative to the install prefix (BOMHE_PYTHON_INSTALL_DIR).
file(GLOB BOMHE_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(_bomhe MODULE NO_EXTRAS ${BOMHE_PY_SOURCES})
target_include_directories(_bomhe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(_bomhe PRIVATE bomhe bomhe_io Python::NumPy)
target_compile_options(_bomhe PRIVATE ${BOMHE_WARNINGS})
target_compile_definitions(_bomhe PRIVATE BOMHE_VERSION="${PROJECT_VERSION}")
set_target_properties(_bomhe PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bomhe)

file(GLOB BOMHE_PY_PACKAGE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bomhe/*.py)
set(BOMHE_PY_COPIES)
foreach(f ${BOMHE_PY_PACKAGE})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/bomhe/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${CMAKE_CURRENT_BINARY_DIR}/bomhe/${name}
                     DEPENDS ${f})
  list(APPEND BOMHE_PY_COPIES ${CMAKE_CURRENT_BINARY_DIR}/bomhe/${name})
endforeach()
add_custom_target(bomhe_python ALL DEPENDS _bomhe ${BOMHE_PY_COPIES})

# Site directory relative to the prefix, from the interpreter itself (Debian: lib/python3/dist-packages).
if(NOT BOMHE_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
            "import os, sys, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib', vars={'platbase': sys.base_prefix}), sys.base_prefix))"
    OUTPUT_VARIABLE BOMHE_PY_REL OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REGEX REPLACE "^local/" "" BOMHE_PY_REL "${BOMHE_PY_REL}")
  set(BOMHE_PYTHON_INSTALL_DIR ${BOMHE_PY_REL} CACHE STRING "Python package directory, relative to the prefix")
endif()
install(TARGETS _bomhe LIBRARY DESTINATION ${BOMHE_PYTHON_INSTALL_DIR}/bomhe)
install(FILES ${BOMHE_PY_PACKAGE} DESTINATION ${BOMHE_PYTHON_INSTALL_DIR}/bomhe)

if(BOMHE_BUILD_TESTS)
  set(BOMHE_PY_ENV "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}" "BOMHE_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                   "PYTHONDONTWRITEBYTECODE=1")
  if(TARGET bomhe_cli)
    list(APPEND BOMHE_PY_ENV "BOMHE_CLI_PATH=$<TARGET_FILE:bomhe_cli>")
  endif()
  add_test(NAME python_bindings
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -m "not accuracy"
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_bindings PROPERTIES LABELS "integration" TIMEOUT 300 ENVIRONMENT "${BOMHE_PY_ENV}")
  # The comparisons with the classical toolchain on real records (python/tests/test_objectives_real.py).
  add_test(NAME python_accuracy
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -m accuracy ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_accuracy PROPERTIES LABELS "accuracy" TIMEOUT 600 ENVIRONMENT "${BOMHE_PY_ENV}")
endif()
