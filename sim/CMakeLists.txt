# The synthetic world (scenes, a simulated Kinect v2, ground truth) and the
# simulated backends of the HAL, which register like any other backend.
file(GLOB LENSLET_SIM_WORLD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/world/*.cpp)
add_library(lenslet_sim_world STATIC ${LENSLET_SIM_WORLD_SOURCES})
target_include_directories(lenslet_sim_world PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_sim_world PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus
  PRIVATE lenslet_warnings lenslet_options)
target_compile_definitions(lenslet_sim_world PRIVATE LENSLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

file(GLOB LENSLET_SIM_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hal/*.cpp)
add_library(lenslet_sim_hal STATIC ${LENSLET_SIM_HAL_SOURCES})
target_include_directories(lenslet_sim_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_sim_hal PUBLIC lenslet_hal lenslet_sim_world
  PRIVATE lenslet_warnings lenslet_options)
