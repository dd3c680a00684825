# Hardware abstraction: interfaces in include/hal/, shared logic in src/.
# Each real backend family has a folder of its own (kms/, gpio/, kinect2/,
# kinect1/, v4l2/, replay/) and a library of its own that links only the
# system libraries it uses; lenslet_hal_backends gathers them.
file(GLOB LENSLET_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(lenslet_hal STATIC ${LENSLET_HAL_SOURCES})
target_include_directories(lenslet_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(lenslet_hal PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus Threads::Threads
  PRIVATE lenslet_warnings lenslet_options)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDRM REQUIRED IMPORTED_TARGET libdrm)
pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBFREENECT REQUIRED IMPORTED_TARGET libfreenect)

add_library(lenslet_hal_backends INTERFACE)

# lenslet_hal_backend(<folder> <system libraries...>): a static library
# lenslet_hal_<folder> of <folder>/*.cpp, linked into lenslet_hal_backends;
# it exports hal/<folder> alone, so that backends do not include one another.
# A folder with no sources yet makes no library.
function(lenslet_hal_backend folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_library(lenslet_hal_${folder} STATIC ${sources})
  lenslet_include_root(lenslet_hal_${folder} PUBLIC hal/${folder})
  target_link_libraries(lenslet_hal_${folder} PUBLIC lenslet_hal ${ARGN}
    PRIVATE lenslet_warnings lenslet_options)
  target_link_libraries(lenslet_hal_backends INTERFACE lenslet_hal_${folder})
endfunction()

lenslet_hal_backend(kms PkgConfig::LIBDRM)
lenslet_hal_backend(gpio PkgConfig::LIBGPIOD)
lenslet_hal_backend(kinect2 PkgConfig::LIBUSB PkgConfig::LIBTURBOJPEG)
lenslet_hal_backend(kinect1 PkgConfig::LIBFREENECT)
lenslet_hal_backend(v4l2)
lenslet_hal_backend(replay)

# registerHardwareBackends(): every family above, for the programs.
add_library(lenslet_hal_hardware STATIC ${CMAKE_CURRENT_SOURCE_DIR}/hardware_backends.cpp)
target_link_libraries(lenslet_hal_hardware PUBLIC lenslet_hal lenslet_hal_backends
  PRIVATE lenslet_warnings lenslet_options)
