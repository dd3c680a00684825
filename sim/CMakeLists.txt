# The synthetic world (scenes, a simulated Kinect v2, ground truth) and the
# simulated backends of the HAL, which register like any other backend.
file(GLOB LENSLET_SIM_WORLD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/world/*.cpp)
add_library(lenslet_sim_world STATIC ${LENSLET_SIM_WORLD_SOURCES})
lenslet_include_root(lenslet_sim_world PUBLIC sim/world)
target_link_libraries(lenslet_sim_world PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus
  PRIVATE lenslet_warnings lenslet_options)

file(GLOB LENSLET_SIM_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hal/*.cpp)
add_library(lenslet_sim_hal STATIC ${LENSLET_SIM_HAL_SOURCES})
lenslet_include_root(lenslet_sim_hal PUBLIC sim/hal)
target_link_libraries(lenslet_sim_hal PUBLIC lenslet_hal lenslet_sim_world
  PRIVATE lenslet_warnings lenslet_options)

# A test double of the Kinect v2 at the USB transport boundary (issue 5),
# linked by the tests and by `lensletd --bench-live`: answers the command protocol, checks the host's
# calls against their expected script and streams colour and depth as the
# device does.
file(GLOB LENSLET_SIM_KINECT2_USB_DOUBLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kinect2_usb_double/*.cpp)
add_library(lenslet_sim_kinect2_usb_double STATIC ${LENSLET_SIM_KINECT2_USB_DOUBLE_SOURCES})
lenslet_include_root(lenslet_sim_kinect2_usb_double PUBLIC sim/kinect2_usb_double)
target_link_libraries(lenslet_sim_kinect2_usb_double PUBLIC lenslet_hal_kinect2 lenslet_pipeline
  PRIVATE lenslet_warnings lenslet_options)
