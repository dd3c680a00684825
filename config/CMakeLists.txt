add_library(lenslet_config STATIC unit_config.cpp)
lenslet_include_root(lenslet_config PUBLIC config)
target_link_libraries(lenslet_config PUBLIC lenslet_pipeline tomlplusplus::tomlplusplus
  PRIVATE lenslet_warnings lenslet_options)
