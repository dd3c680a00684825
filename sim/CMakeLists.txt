# The synthetic world (scenes, a simulated Kinect v2, ground truth) and the
# simulated backends of the HAL, which register like any other backend.
file(GLOB LENSLET_SIM_WORLD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/world/*.cpp)
add_library(lenslet_sim_world STATIC ${LENSLET_SIM_WORLD_SOURCES})
target_include_directories(lenslet_sim_world PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_sim_world PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus
  PRIVATE lenslet_warnings lenslet_options)

file(GLOB LENSLET_SIM_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hal/*.cpp)
add_library(lenslet_sim_hal STATIC ${LENSLET_SIM_HAL_SOURCES})
target_include_directories(lenslet_sim_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_sim_hal PUBLIC lenslet_hal lenslet_sim_world
  PRIVATE lenslet_warnings lenslet_options)

# A simulated Kinect v2 at the USB transport boundary (issue 5): answers the
# command protocol and streams colour and depth as the device does.
file(GLOB LENSLET_SIM_KINECT2_USB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kinect2_usb/*.cpp)
if(LENSLET_SIM_KINECT2_USB_SOURCES)
  add_library(lenslet_sim_kinect2_usb STATIC ${LENSLET_SIM_KINECT2_USB_SOURCES})
  target_include_directories(lenslet_sim_kinect2_usb PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(lenslet_sim_kinect2_usb PUBLIC lenslet_hal_backends lenslet_pipeline
    PRIVATE lenslet_warnings lenslet_options)
endif()
