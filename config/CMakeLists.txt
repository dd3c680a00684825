add_library(lenslet_config STATIC unit_config.cpp)
target_include_directories(lenslet_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lenslet_config PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus
  PRIVATE lenslet_warnings lenslet_options)
