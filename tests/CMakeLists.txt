include(GoogleTest)
# One binary per label. A test case is one CTest test (gtest_discover_tests), labelled by folder:
# unit (no GL), gl (a real llvmpipe context), http (the daemon over loopback), browser.
set(AREALIGHT_SHARED_SCENES ${PROJECT_SOURCE_DIR}/../shared/scenes)

function(arealight_test_binary name label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_compile_options(${name} PRIVATE ${AREALIGHT_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    AREALIGHT_SHARED_SCENES="${AREALIGHT_SHARED_SCENES}"
    AREALIGHT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AREALIGHT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

arealight_test_binary(test_unit unit arealight_core)
arealight_test_binary(test_gl gl arealight_renderer)
if(TARGET arealight_daemon)
  arealight_test_binary(test_http http arealight_daemon)
endif()
