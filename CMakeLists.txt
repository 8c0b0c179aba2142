cmake_minimum_required(VERSION 3.25)
project(arealight VERSION 0.1.0 LANGUAGES CXX)

option(AREALIGHT_WERROR "Treat warnings as errors" OFF)
option(AREALIGHT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AREALIGHT_TESTS "Build the tests" ON)
option(AREALIGHT_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan everywhere)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(AREALIGHT_WARNINGS -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
    -Wno-missing-field-initializers)
if(AREALIGHT_WERROR)
  list(APPEND AREALIGHT_WARNINGS -Werror)
endif()
if(AREALIGHT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(AREALIGHT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
# OpenImageIO's CMake config names a missing opencv4 include directory on Debian 12: use pkg-config.
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# cpp-httplib is a compiled library in Debian: its pkg-config flags must match the header.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json 3 REQUIRED)
find_package(glm REQUIRED)
find_package(embree 3 REQUIRED)
# Compressed glTF meshes (KHR_draco_mesh_compression, EXT_meshopt_compression): both ship CMake
# configs in Debian.
find_package(draco REQUIRED)
find_package(meshoptimizer REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/shaders.cmake)

add_subdirectory(shaders)
add_subdirectory(renderer)
add_subdirectory(server)
add_subdirectory(bench)

if(AREALIGHT_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(AREALIGHT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
