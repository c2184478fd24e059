include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The private helper targets carry no usage requirements users need beyond the link line.
install(TARGETS bomhe bomhe_ipopt bomhe_cholmod bomhe_slicot EXPORT bomheTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/bomhe DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT bomheTargets NAMESPACE bomhe:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bomhe)
configure_package_config_file(cmake/bomheConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/bomheConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bomhe)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bomheConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bomheConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/bomheConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bomhe)
