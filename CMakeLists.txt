cmake_minimum_required(VERSION 3.25)
project(lenslet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# ccache, where a developer has it, shares objects between build trees.
find_program(LENSLET_CCACHE ccache)
if(LENSLET_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${LENSLET_CCACHE})
endif()

option(LENSLET_WERROR "Treat compiler warnings as errors" ON)
option(LENSLET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LENSLET_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
set(LENSLET_SANITIZE "" CACHE STRING "Sanitizer build: '', 'address' (ASan+UBSan) or 'thread' (TSan)")
set_property(CACHE LENSLET_SANITIZE PROPERTY STRINGS "" address thread)
# The libFuzzer targets of tests/fuzz (scripts/fuzz.sh): clang only, and every
# project target is then built with coverage for libFuzzer, ASan and UBSan.
option(LENSLET_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

# Warning and sanitizer flags live on INTERFACE targets that every project
# target links, so that third-party code is never built with -Werror.
add_library(lenslet_warnings INTERFACE)
target_compile_options(lenslet_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
  -Wcast-align -Woverloaded-virtual -Wimplicit-fallthrough)
if(LENSLET_WERROR)
  target_compile_options(lenslet_warnings INTERFACE -Werror)
endif()

add_library(lenslet_options INTERFACE)
if(LENSLET_SANITIZE STREQUAL "address")
  target_compile_options(lenslet_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(lenslet_options INTERFACE -fsanitize=address,undefined)
elseif(LENSLET_SANITIZE STREQUAL "thread")
  target_compile_options(lenslet_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(lenslet_options INTERFACE -fsanitize=thread)
elseif(NOT LENSLET_SANITIZE STREQUAL "")
  message(FATAL_ERROR "LENSLET_SANITIZE must be '', 'address' or 'thread', not '${LENSLET_SANITIZE}'")
endif()
if(LENSLET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LENSLET_FUZZ needs clang (libFuzzer), e.g. CXX=clang++; found ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT LENSLET_SANITIZE STREQUAL "")
    message(FATAL_ERROR "LENSLET_FUZZ brings its own sanitizers; leave LENSLET_SANITIZE empty")
  endif()
  # -UNDEBUG keeps assert() on in every build type: toml++'s TOML_UNREACHABLE
  # is an assertion then (in NDEBUG builds an assumption that no sanitizer
  # sees), and so are the libraries' own checks.
  target_compile_options(lenslet_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -UNDEBUG)
  target_link_options(lenslet_options INTERFACE -fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(LensletIncludeRoots)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PNG REQUIRED)
pkg_check_modules(LIBTURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
find_package(tomlplusplus REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(pipeline)
add_subdirectory(config)
add_subdirectory(hal)
add_subdirectory(sim)
add_subdirectory(firmware)
add_subdirectory(tools/lenslet)
add_subdirectory(systemd)

if(LENSLET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(LENSLET_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

if(LENSLET_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The default configuration, and the camera files it and the simulator use.
install(FILES config/lenslet.toml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/lenslet)
install(FILES config/paper.toml DESTINATION ${CMAKE_INSTALL_DATADIR}/lenslet)
install(DIRECTORY config/cameras DESTINATION ${CMAKE_INSTALL_DATADIR}/lenslet)
install(DIRECTORY sim/scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/lenslet)
# The real frames, with their licences: `lenslet bench` renders
# kinect2-overhead, `lenslet eval` measures silhouettes on all three.
install(DIRECTORY tests/data/rgbd/kinect2-overhead tests/data/rgbd/pcl-milk-carton
  tests/data/rgbd/tum-fr3-office DESTINATION ${CMAKE_INSTALL_DATADIR}/lenslet/rgbd)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
