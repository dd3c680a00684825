# Pure image and geometry code: no device access, no globals.
file(GLOB_RECURSE LENSLET_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lenslet_pipeline STATIC ${LENSLET_PIPELINE_SOURCES})
lenslet_include_root(lenslet_pipeline PUBLIC pipeline)
# Images are read and written through libpng and libjpeg-turbo
# (camera/png_*, camera/jpeg_codec), not OpenCV's imgcodecs, whose GDAL,
# x265, ICU and the rest would be most of lensletd's runtime closure
# (docs/runtime-closure.md). The tests alone link imgcodecs, to compare.
target_link_libraries(lenslet_pipeline
  PUBLIC opencv_core opencv_imgproc tomlplusplus::tomlplusplus fmt::fmt Threads::Threads
  PRIVATE embree PNG::PNG PkgConfig::LIBTURBOJPEG lenslet_warnings lenslet_options)
target_link_libraries(lenslet_pipeline INTERFACE lenslet_options)

# The Kinect v2 depth decoder's per-pixel loops vectorise only when sqrt
# need not set errno and selects may evaluate both arms (it reads neither
# errno nor the FP exception flags).
set_source_files_properties(kinect2/depth_decoder.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

# Where the shipped files (camera files, scenes, the benchmark's frame) are
# looked for: core/shipped_files.cpp alone needs the paths.
set_source_files_properties(core/shipped_files.cpp PROPERTIES COMPILE_DEFINITIONS
  "LENSLET_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";LENSLET_BINARY_DIR=\"${PROJECT_BINARY_DIR}\";LENSLET_INSTALL_DATA_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/lenslet\"")

# The height-field tracer's packet loops: vectorised only without errno and
# trap semantics, and never FMA-contracted (its watertight edge test needs
# a * b - c * d to be the exact negation of c * d - a * b).
set_source_files_properties(render/height_field_tracer.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")

# The per-pixel loop of the lens rays vectorises (square root and division)
# only without errno and trap semantics.
set_source_files_properties(render/lens_rays.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
