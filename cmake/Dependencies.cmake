# Every third-party dependency, with the minimum version we build against (Debian 12).
# libbake links them PRIVATE; formats and libruntime link none of them.
find_package(embree 3.13 REQUIRED)
find_package(OpenMesh REQUIRED)  # 9.0; its config file carries no version
# OpenSubdiv: only the tessellation benchmark's peer (Bfr::Tessellation), as the issue asks.
# Found by hand: Debian 12's OpenSubdivTargets.cmake names a static libosdCPU.a that
# libosd-dev does not ship, so find_package(OpenSubdiv) fails on a stock machine.
find_path(OPENSUBDIV_INCLUDE_DIR opensubdiv/bfr/tessellation.h REQUIRED)
find_library(OPENSUBDIV_CPU_LIBRARY osdCPU REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(TinyGLTF 2.7 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(TBB 2021 REQUIRED)
# libpng writes the PNG pictures of `inspect --image`: a well-kept encoder beats our own.
find_package(PNG 1.6 REQUIRED)
find_package(Threads REQUIRED)
if(PROBEFORGE_BUILD_TESTS)
  find_package(GTest 1.12 REQUIRED)
endif()
if(PROBEFORGE_BUILD_BENCHMARKS)
  find_package(benchmark 1.7 REQUIRED)
endif()
