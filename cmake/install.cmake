# cmake --install BUILD [--prefix DIR]: the program (bin/cnnslam), the model cards (share/cnnslam/models; the
# program finds them there), the library (the static modules and their headers) with a CMake package, so that
# another project does
#   find_package(cnnslam REQUIRED)
#   target_link_libraries(app PRIVATE cnnslam::cnnslam)        # or one module, e.g. cnnslam::cnnslam_geometry
# and the Python module (lib/python3/dist-packages/cnnslam*.so). The networks' weights are not installed: see
# docs/models.md (cnnslam models fetch).
include(CMakePackageConfigHelpers)
get_property(cnnslam_installed_modules GLOBAL PROPERTY CNNSLAM_MODULES)
install(TARGETS ${cnnslam_installed_modules} cnnslam EXPORT cnnslamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/cnnslam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
set(cnnslam_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/cnnslam)
install(EXPORT cnnslamTargets NAMESPACE cnnslam:: DESTINATION ${cnnslam_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/cnnslamConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/cnnslamConfig.cmake INSTALL_DESTINATION ${cnnslam_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cnnslamConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cnnslamConfig.cmake ${PROJECT_BINARY_DIR}/cnnslamConfigVersion.cmake
        DESTINATION ${cnnslam_cmake_dir})
install(TARGETS cnnslam_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cnnslam/models
        FILES_MATCHING PATTERN "*.yaml")
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
if(TARGET cnnslam_python)
  install(TARGETS cnnslam_python LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages)
endif()
