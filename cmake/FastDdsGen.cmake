# rgbd_fastddsgen(TARGET <name> IDLS <a.idl> [<b.idl>...] [INCLUDE_PREFIX <dir>])
#
# Generates C++ for each IDL with fastddsgen at build time into
# ${CMAKE_CURRENT_BINARY_DIR}/gen/<INCLUDE_PREFIX>/ (never into the source
# tree) and builds a static library <name> from it. Consumers include
# "<INCLUDE_PREFIX>/<idl>PubSubTypes.h". INCLUDE_PREFIX defaults to <name>.
#
# Why it is written like this (fastddsgen 2.3.0, see STACK.md):
# - `-replace`: without it fastddsgen silently keeps stale files.
# - the output directory must exist before fastddsgen runs (exit 255).
# - each command lists its exact OUTPUT, so make/ninja know what to rebuild;
#   every IDL of the call is a dependency because IDLs #include each other.
find_program(RGBD_FASTDDSGEN fastddsgen REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)

function(rgbd_fastddsgen)
  cmake_parse_arguments(ARG "" "TARGET;INCLUDE_PREFIX" "IDLS" ${ARGN})
  if(NOT ARG_TARGET OR NOT ARG_IDLS)
    message(FATAL_ERROR "rgbd_fastddsgen: TARGET and IDLS are required")
  endif()
  if(NOT ARG_INCLUDE_PREFIX)
    set(ARG_INCLUDE_PREFIX ${ARG_TARGET})
  endif()
  set(gen_root ${CMAKE_CURRENT_BINARY_DIR}/gen)
  set(out_dir ${gen_root}/${ARG_INCLUDE_PREFIX})

  set(all_idls "")
  foreach(idl IN LISTS ARG_IDLS)
    get_filename_component(abs ${idl} ABSOLUTE BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
    list(APPEND all_idls ${abs})
  endforeach()

  set(sources "")
  foreach(abs IN LISTS all_idls)
    get_filename_component(stem ${abs} NAME_WE)
    get_filename_component(idl_dir ${abs} DIRECTORY)
    set(outs ${out_dir}/${stem}.h ${out_dir}/${stem}.cxx ${out_dir}/${stem}PubSubTypes.h
             ${out_dir}/${stem}PubSubTypes.cxx)
    add_custom_command(
      OUTPUT ${outs}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
      COMMAND ${RGBD_FASTDDSGEN} -replace -I ${idl_dir} -d ${out_dir} ${abs}
      DEPENDS ${all_idls}
      WORKING_DIRECTORY ${idl_dir}
      COMMENT "fastddsgen ${stem}.idl"
      VERBATIM)
    list(APPEND sources ${outs})
  endforeach()

  add_library(${ARG_TARGET} STATIC ${sources})
  target_include_directories(${ARG_TARGET} PUBLIC ${gen_root})
  target_link_libraries(${ARG_TARGET} PUBLIC fastrtps fastcdr)
  set_target_properties(${ARG_TARGET} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # Generated code is not ours to fix: it gets no project warnings and no -Werror.
endfunction()
