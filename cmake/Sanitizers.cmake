# PROBEFORGE_SANITIZE: every target of this build with ASan + UBSan, failing on the first
# report. PROBEFORGE_FUZZ: also instrument for libFuzzer's coverage (clang only); the fuzz
# targets themselves link -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
if(PROBEFORGE_SANITIZE OR PROBEFORGE_FUZZ)
  # Line tables only: reports still name file and line, and the build is faster than -g.
  set(probeforge_sanitize_flags -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
      $<IF:$<CXX_COMPILER_ID:Clang>,-gline-tables-only,-g1>)
  if(PROBEFORGE_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      message(FATAL_ERROR "PROBEFORGE_FUZZ needs clang (CXX=clang++)")
    endif()
    list(APPEND probeforge_sanitize_flags -fsanitize=fuzzer-no-link)
  endif()
  add_compile_options(${probeforge_sanitize_flags})
  add_link_options(-fsanitize=address,undefined)
endif()
