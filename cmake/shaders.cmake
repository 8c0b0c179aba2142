# Shaders: each top-level stage source in shaders/ has its `#include "x.glsl"` lines resolved,
# is checked by glslangValidator, and is embedded into the binary as a string table.

# arealight_add_shaders(TARGET <lib> SOURCES <stage files> INCLUDES <include files>)
function(arealight_add_shaders)
  cmake_parse_arguments(ARG "" "TARGET" "SOURCES;INCLUDES" ${ARGN})
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/resolved)
  set(resolved_files)
  set(stamps)
  foreach(src IN LISTS ARG_SOURCES)
    set(in ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    set(out ${out_dir}/${src})
    set(stamp ${out_dir}/${src}.checked)
    add_custom_command(
      OUTPUT ${out} ${stamp}
      COMMAND ${CMAKE_COMMAND} -DIN=${in} -DOUT=${out} -DINCLUDE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
              -P ${PROJECT_SOURCE_DIR}/cmake/resolve_includes.cmake
      COMMAND ${GLSLANG_VALIDATOR} --quiet ${out}
      COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
      DEPENDS ${in} ${ARG_INCLUDES} ${PROJECT_SOURCE_DIR}/cmake/resolve_includes.cmake
      COMMENT "Checking shader ${src}"
      VERBATIM)
    list(APPEND resolved_files ${out})
    list(APPEND stamps ${stamp})
  endforeach()
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
  add_custom_command(
    OUTPUT ${gen}
    COMMAND ${CMAKE_COMMAND} -DOUT=${gen} -DDIR=${out_dir} "-DFILES=${ARG_SOURCES}"
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_shaders.cmake
    DEPENDS ${resolved_files} ${stamps} ${PROJECT_SOURCE_DIR}/cmake/embed_shaders.cmake
    COMMENT "Embedding shaders"
    VERBATIM)
  add_library(${ARG_TARGET} STATIC ${gen})
  target_include_directories(${ARG_TARGET} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()
