# Every library sees only the folders it may include. Sources keep their
# project-rooted spelling ("pipeline/core/result.h", "sim/world/scene.h"),
# but no target has the source tree itself on its include path: each gets a
# folder of its own in the build tree holding a symbolic link named after
# the source folder it owns, e.g.
#
#   build/include/lenslet_sim_world/sim/world -> <source>/sim/world
#
# and exports only that. A library reaches another library's headers only
# by linking it, so an include against the direction of docs/ARCHITECTURE.md
# (pipeline <- config, hal <- sim <- firmware, tools) fails to compile.
# tests/cli/include_direction.sh checks the same order over every file,
# headers no source includes among them.

# lenslet_include_root(<target> <PUBLIC|PRIVATE> <folder>...): <target> sees
# each <folder> (a path below the source tree) under its own name.
function(lenslet_include_root target scope)
  set(root ${PROJECT_BINARY_DIR}/include/${target})
  foreach(folder IN LISTS ARGN)
    if(NOT IS_DIRECTORY ${PROJECT_SOURCE_DIR}/${folder})
      message(FATAL_ERROR "lenslet_include_root(${target}): no folder '${folder}' in the source tree")
    endif()
    get_filename_component(parent ${root}/${folder} DIRECTORY)
    file(MAKE_DIRECTORY ${parent})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC)
  endforeach()
  target_include_directories(${target} ${scope} $<BUILD_INTERFACE:${root}>)
endfunction()
