file(GLOB LENSLET_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lenslet ${LENSLET_TOOL_SOURCES})
lenslet_include_root(lenslet PRIVATE tools/lenslet)
target_link_libraries(lenslet PRIVATE lenslet_pipeline lenslet_config lenslet_sim_world
  lenslet_hal lenslet_hal_hardware lenslet_sim_hal CLI11::CLI11 fmt::fmt
  lenslet_warnings lenslet_options)
install(TARGETS lenslet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

