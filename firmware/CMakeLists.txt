# lensletd: the service (main.cpp) over a library of its parts, which the
# tests drive directly on the simulated HAL.
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(FREETYPE REQUIRED IMPORTED_TARGET freetype2)

file(GLOB LENSLET_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM LENSLET_FIRMWARE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/live_bench.cpp)
add_library(lenslet_firmware STATIC ${LENSLET_FIRMWARE_SOURCES})
lenslet_include_root(lenslet_firmware PUBLIC firmware)
target_link_libraries(lenslet_firmware PUBLIC lenslet_config lenslet_hal lenslet_pipeline fmt::fmt
  PRIVATE PkgConfig::LIBSYSTEMD PkgConfig::FREETYPE lenslet_warnings lenslet_options)

# --bench-live (live_bench.cpp) plays the Kinect v2 USB double through the service.
add_executable(lensletd main.cpp live_bench.cpp)
target_link_libraries(lensletd PRIVATE lenslet_firmware lenslet_hal_hardware lenslet_sim_hal
  lenslet_sim_kinect2_usb_double
  CLI11::CLI11 lenslet_warnings lenslet_options)
install(TARGETS lensletd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
