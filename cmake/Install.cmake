# cmake --install: the CLI, the libraries, public headers and a CMake package, so that an
# outside project can find_package(probeforge) and link probeforge::runtime (which needs
# nothing beyond the standard library). probeforge::bake is in the optional component
# "bake", which finds bake's own dependencies.
include(CMakePackageConfigHelpers)
set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/probeforge)

install(TARGETS probeforge RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS probeforge_formats probeforge_runtime EXPORT probeforgeTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS probeforge_bake EXPORT probeforgeBakeTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY formats/include/ libruntime/include/ libbake/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/formats/generated/probeforge/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/probeforge)
install(EXPORT probeforgeTargets NAMESPACE probeforge:: DESTINATION ${config_dir})
install(EXPORT probeforgeBakeTargets NAMESPACE probeforge:: DESTINATION ${config_dir})

configure_package_config_file(cmake/probeforgeConfig.cmake.in ${PROJECT_BINARY_DIR}/probeforgeConfig.cmake
                              INSTALL_DESTINATION ${config_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/probeforgeConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/probeforgeConfig.cmake ${PROJECT_BINARY_DIR}/probeforgeConfigVersion.cmake
        DESTINATION ${config_dir})
