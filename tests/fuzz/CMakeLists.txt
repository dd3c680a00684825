# libFuzzer targets, one file each: fuzz_<name>.cpp, seed corpus in
# corpus/<name>/. Built with -DLENSLET_FUZZ=ON by clang (scripts/fuzz.sh),
# with coverage for libFuzzer, ASan and UBSan.
#
# The targets link the parsers' own sources, not the whole libraries they
# live in (the renderer, the simulator's world and the HAL backends around
# them), which keeps the instrumented build to a few minutes on two cores.
# A parser that gains a dependency adds its file here.
set(LENSLET_FUZZ_PARSER_SOURCES
  pipeline/core/cpu_features.cpp
  pipeline/core/result.cpp
  pipeline/core/strict_toml.cpp
  pipeline/core/text_file.cpp
  pipeline/core/toml_names.cpp
  pipeline/core/toml_text_guard.cpp
  pipeline/render/embree_isa.cpp
  pipeline/camera/camera_file.cpp
  pipeline/camera/camera_model.cpp
  pipeline/camera/frame_io.cpp
  pipeline/camera/jpeg_codec.cpp
  pipeline/camera/png_decoder.cpp
  pipeline/camera/png_encoder.cpp
  pipeline/kinect2/device_params.cpp
  config/unit_config.cpp
  pipeline/io/mesh_reader.cpp
  sim/world/scene_description.cpp
  hal/replay/recording_reader.cpp
  hal/kinect2/color_jpeg_decoder.cpp
  hal/kinect2/color_stream_parser.cpp
  hal/kinect2/command_protocol.cpp
  hal/kinect2/depth_stream_parser.cpp
  hal/kinect2/device_info.cpp
  hal/kinect2/kinect2_device.cpp
  hal/kinect2/usb_transport.cpp)
list(TRANSFORM LENSLET_FUZZ_PARSER_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/)
pkg_check_modules(LENSLET_FUZZ_TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
add_library(lenslet_fuzz_parsers STATIC ${LENSLET_FUZZ_PARSER_SOURCES})
# The parsers' folders, each under its own name (not the source tree).
lenslet_include_root(lenslet_fuzz_parsers PUBLIC pipeline config hal/replay hal/kinect2 sim/world)
target_include_directories(lenslet_fuzz_parsers PUBLIC ${PROJECT_SOURCE_DIR}/hal/include)
# toml++ header-only here, not Debian's shared library, so that its parser
# is instrumented too: UBSan then sees toml++'s own undefined behaviour (its
# TOML_UNREACHABLE of issue 9), and libFuzzer its coverage.
target_compile_definitions(lenslet_fuzz_parsers PUBLIC TOML_HEADER_ONLY=1)
target_compile_options(lenslet_fuzz_parsers PUBLIC
  -include ${CMAKE_CURRENT_SOURCE_DIR}/toml_as_debian_builds_it.h)
target_link_libraries(lenslet_fuzz_parsers
  PUBLIC opencv_core opencv_imgproc opencv_imgcodecs fmt::fmt Threads::Threads PNG::PNG
    PkgConfig::LENSLET_FUZZ_TURBOJPEG
  PRIVATE lenslet_warnings lenslet_options)

set(LENSLET_FUZZ_TARGETS
  unit_config camera_file scene mesh recording_index
  kinect2_commands kinect2_params kinect2_depth_stream kinect2_color_stream
  images)
add_custom_target(lenslet_fuzz)
foreach(name IN LISTS LENSLET_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE lenslet_fuzz_parsers lenslet_warnings lenslet_options)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(lenslet_fuzz fuzz_${name})
endforeach()
