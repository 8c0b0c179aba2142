# Shaders: each top-level stage source in shaders/ has its `#include "x.glsl"` lines resolved,
# is checked by glslangValidator, and is embedded into the binary as a string table.

# arealight_add_shaders(TARGET <lib> SOURCES <stage files> INCLUDES <include files>)
function(arealight_add_shaders)
  cmake_parse_arguments(ARG "" "TARGET" "SOURCES;INCLUDES" ${ARGN})
  # The binding points of renderer/gl/bindings.h, defined as the program cache defines them
  # (glslangValidator takes -D only when it links: -l).
  set(bindings ${PROJECT_SOURCE_DIR}/renderer/gl/bindings.h)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${bindings})
  file(READ ${bindings} bindings_text)
  string(REGEX MATCHALL "X\\([A-Z0-9_]+, [0-9]+\\)" entries "${bindings_text}")
  set(binding_flags)
  foreach(entry IN LISTS entries)
    string(REGEX REPLACE "X\\(([A-Z0-9_]+), ([0-9]+)\\)" "-D\\1=\\2" flag "${entry}")
    list(APPEND binding_flags ${flag})
  endforeach()
  if(NOT binding_flags)
    message(FATAL_ERROR "no binding points read from ${bindings}")
  endif()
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
      COMMAND ${GLSLANG_VALIDATOR} --quiet -l ${binding_flags} ${out}
      COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
      DEPENDS ${in} ${ARG_INCLUDES} ${bindings} ${PROJECT_SOURCE_DIR}/cmake/resolve_includes.cmake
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
