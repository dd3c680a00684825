# Hardware abstraction: interfaces in include/hal/, shared logic in src/.
# Real backends (KMS, GPIO, libusb, V4L2) come with their own folders.
file(GLOB LENSLET_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(lenslet_hal STATIC ${LENSLET_HAL_SOURCES})
target_include_directories(lenslet_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_hal PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus Threads::Threads
  PRIVATE lenslet_warnings lenslet_options)
