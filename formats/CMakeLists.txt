# probeforge::formats: the on-disk format. Standard library and the OS only.
add_library(probeforge_formats STATIC
  src/chunk_reader.cpp
  src/chunk_writer.cpp
  src/container.cpp
  src/crc32.cpp
  src/file_io.cpp
  src/manifest.cpp
  src/status.cpp
  src/validate.cpp)
add_library(probeforge::formats ALIAS probeforge_formats)
set_target_properties(probeforge_formats PROPERTIES EXPORT_NAME formats OUTPUT_NAME probeforge_formats
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(probeforge_formats PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(probeforge_formats PUBLIC cxx_std_20)
target_link_libraries(probeforge_formats PRIVATE $<BUILD_INTERFACE:probeforge_warnings>)
# Engines build with exceptions off; so does this layer, which proves it never throws.
target_compile_options(probeforge_formats PRIVATE -fno-exceptions)

# probeforge/version.h: the tool version, for reports and --version.
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/probeforge/version.h @ONLY)
target_include_directories(probeforge_formats PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
