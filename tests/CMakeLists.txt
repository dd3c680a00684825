find_package(GTest REQUIRED)
include(GoogleTest)

# The unit tests mirror the source tree: tests/<module>/ holds the tests of
# <module>/ (pipeline/render, hal/kms, sim/world, firmware, config, ...),
# tests/hal/ the conformance suites every backend of an interface passes,
# tests/across/ what crosses modules (real frames end to end, parser bounds).
file(GLOB_RECURSE LENSLET_UNIT_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/across/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/config/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/firmware/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hal/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp)
file(GLOB LENSLET_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
list(APPEND LENSLET_UNIT_TEST_SOURCES ${LENSLET_TEST_SUPPORT_SOURCES})
add_executable(lenslet_unit_tests ${LENSLET_UNIT_TEST_SOURCES})
lenslet_include_root(lenslet_unit_tests PRIVATE tests/support)
target_link_libraries(lenslet_unit_tests PRIVATE lenslet_pipeline lenslet_config
  lenslet_hal lenslet_hal_backends lenslet_firmware lenslet_sim_world lenslet_sim_hal
  lenslet_sim_kinect2_usb_double GTest::gtest GTest::gtest_main opencv_imgcodecs lenslet_warnings
  lenslet_options)
# Tests find the repository's test data (tests/data) and our camera files
# through these; nothing outside the repository is read.
target_compile_definitions(lenslet_unit_tests PRIVATE
  LENSLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  LENSLET_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(lenslet_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The renderer, ray-scene and service tests again under every Embree kernel
# family, pinned through LENSLET_EMBREE_ISA (skipped where the CPU lacks
# one); RayScene.EveryIsaRendersTheSameEia compares their EIAs directly. The
# *Tracers suites render with Embree beside the height-field tracer.
foreach(isa sse4.2 avx avx2 avx512)
  add_test(NAME embree_isa_${isa} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/under_embree_isa.sh
    ${isa} $<TARGET_FILE:lenslet_unit_tests>
    --gtest_filter=RayScene.*:PolygonEia*:*RealFrames*:SimWorldGroundTruth*:FirmwareService*:-*PresetButtonsMoveTheSharpestPlane*)
  set_tests_properties(embree_isa_${isa} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

# End-to-end tests of the lenslet command line (tests/cli/lenslet_cli_test.sh).
add_test(NAME lenslet_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/lenslet_cli_test.sh
  $<TARGET_FILE:lenslet> ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/data)
set_tests_properties(lenslet_cli PROPERTIES TIMEOUT 900)

# The paper's evaluation on the simulated Kinect v2, reduced for CI.
add_test(NAME lenslet_eval_quick COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_quick_test.sh
  $<TARGET_FILE:lenslet>)
set_tests_properties(lenslet_eval_quick PROPERTIES TIMEOUT 1800)

# lensletd on the simulated HAL: scripted run, dumps, exit codes, signals.
add_test(NAME lensletd_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/lensletd_test.sh
  $<TARGET_FILE:lensletd> ${PROJECT_SOURCE_DIR} $<TARGET_FILE:lenslet>)
set_tests_properties(lensletd_cli PROPERTIES TIMEOUT 300)

# lensletd's runtime closure stays small and free of imgcodecs
# (docs/runtime-closure.md has the figures).
add_test(NAME lensletd_runtime_closure COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/runtime_closure_test.sh
  $<TARGET_FILE:lensletd> 44)
set_tests_properties(lensletd_runtime_closure PROPERTIES TIMEOUT 60)

# The staged install (DESTDIR) finds its shipped files under its own prefix.
add_test(NAME install_staged COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/install_test.sh
  ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR})
set_tests_properties(install_staged PROPERTIES TIMEOUT 300)

# The systemd unit as systemd reads it.
add_test(NAME systemd_unit COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/systemd_unit_test.sh
  ${PROJECT_BINARY_DIR}/systemd/lenslet.service $<TARGET_FILE:lensletd>)
set_tests_properties(systemd_unit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# The VM tier (docs/vm-tier.md): the real lensletd against the kernel's KMS,
# V4L2 and GPIO drivers and under real systemd, in qemu. Label "vm": the
# plain and sanitizer suites leave it out (scripts/test.sh runs ctest -LE vm);
# CI runs it once, through scripts/vm-test.sh. Skips (77) where qemu and the
# rest cannot be installed. Its budget is 10 minutes of CI time; the timeout
# leaves room for a loaded machine (TCG guests slow down with the host).
add_test(NAME vm_tier COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/vm/vmtest.py
  --build ${PROJECT_BINARY_DIR})
set_tests_properties(vm_tier PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800 LABELS vm
  RUN_SERIAL TRUE)

# A real Kinect v2 over our libusb driver: brings it up and grabs a few
# frames; skipped (exit 77) when none is attached.
if(TARGET lenslet_hal_kinect2)
  add_executable(lenslet_kinect2_hardware_test hardware/kinect2_hardware_test.cpp)
  target_link_libraries(lenslet_kinect2_hardware_test PRIVATE lenslet_hal_kinect2
    lenslet_warnings lenslet_options)
  add_test(NAME kinect2_hardware COMMAND lenslet_kinect2_hardware_test)
  set_tests_properties(kinect2_hardware PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()

# The Kinect v1 backend against libfreenect's replay library (fakenect, from
# libfreenect-bin): the real libfreenect calls through our backend, on a
# recording the test writes (tests/kinect1/kinect1_fakenect_test.cpp).
# Skipped (77) where fakenect is not installed.
if(TARGET lenslet_hal_kinect1)
  find_path(LENSLET_FAKENECT_DIR libfreenect.so.0.5
    PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/fakenect /usr/lib/fakenect /usr/local/lib/fakenect
    NO_DEFAULT_PATH)
  add_executable(lenslet_kinect1_fakenect_test ${CMAKE_CURRENT_SOURCE_DIR}/kinect1/kinect1_fakenect_test.cpp)
  target_link_libraries(lenslet_kinect1_fakenect_test PRIVATE lenslet_hal_kinect1
    lenslet_warnings lenslet_options)
  target_compile_definitions(lenslet_kinect1_fakenect_test PRIVATE
    LENSLET_FAKENECT_DIR="${LENSLET_FAKENECT_DIR}")
  add_test(NAME lenslet_kinect1_fakenect COMMAND lenslet_kinect1_fakenect_test)
  set_tests_properties(lenslet_kinect1_fakenect PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()

# The include direction of docs/ARCHITECTURE.md over every source and header
# (the build enforces it for what it compiles: cmake/LensletIncludeRoots.cmake).
add_test(NAME include_direction COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/include_direction_test.sh
  ${PROJECT_SOURCE_DIR})
set_tests_properties(include_direction PROPERTIES TIMEOUT 60)
