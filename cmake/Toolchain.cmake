# Compiler, linker and cache settings shared by every target.

find_program(LEGTRACK_CCACHE ccache)
if(LEGTRACK_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${LEGTRACK_CCACHE}")
endif()
# ccache caches translation units that use a precompiled header (LEGTRACK_PCH) only with this
# sloppiness (its manual, "Precompiled headers"); without it they are compiled every time.
if(CMAKE_CXX_COMPILER_LAUNCHER MATCHES "ccache$")
  set(CMAKE_CXX_COMPILER_LAUNCHER
      "${CMAKE_COMMAND};-E;env;CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime;${CMAKE_CXX_COMPILER_LAUNCHER}")
endif()

# lld links 4-5x faster than bfd here.
find_program(LEGTRACK_LLD ld.lld)
if(LEGTRACK_LLD)
  add_link_options(-fuse-ld=lld)
endif()

# Link only the shared libraries an executable really uses: keeps OpenCV's imgcodecs (about 200
# shared libraries, 0.2-0.3 s per process start) out of test executables that never decode an image.
add_link_options("LINKER:--as-needed")

add_compile_options(-Wall -Wextra -Wpedantic -Wno-sign-compare)
if(LEGTRACK_WERROR)
  add_compile_options(-Werror)
endif()
# Never -march=native: Eigen's alignment must agree with the prebuilt PCL.

if(LEGTRACK_SANITIZE)
  # -O1 (it comes after the build type's -O3, so it wins): instrumented -O3 of the Eigen-heavy code
  # compiles several times slower on 2 cores, and -O1 is what the sanitizer manuals recommend.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Without this, ASan reports a false heap overflow inside Eigen's aligned free.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
