# libFuzzer targets (clang, -DAREALIGHT_FUZZ=ON: the whole build gets ASan + UBSan and fuzzer
# coverage). scripts/fuzz.sh builds and runs them; seeds are tests/fuzz/corpus/<target> and the
# shared scenes.
set(AREALIGHT_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined)

function(arealight_fuzzer name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${AREALIGHT_WARNINGS} ${AREALIGHT_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${AREALIGHT_FUZZ_FLAGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
endfunction()

arealight_fuzzer(fuzz_gltf fuzz_gltf.cpp)
target_link_libraries(fuzz_gltf PRIVATE arealight_core)
arealight_fuzzer(fuzz_image fuzz_image.cpp)
target_link_libraries(fuzz_image PRIVATE arealight_core)
if(TARGET arealight_daemon)
  arealight_fuzzer(fuzz_video fuzz_video.cpp)
  target_link_libraries(fuzz_video PRIVATE arealight_daemon)
  arealight_fuzzer(fuzz_json_bodies fuzz_json_bodies.cpp)
  target_link_libraries(fuzz_json_bodies PRIVATE arealight_daemon)
endif()
