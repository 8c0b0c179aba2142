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

arealight_test_binary(test_unit unit arealight_core draco::draco meshoptimizer::meshoptimizer PkgConfig::OIIO)
arealight_test_binary(test_gl gl arealight_renderer draco::draco meshoptimizer::meshoptimizer)
if(TARGET arealight_daemon)
  arealight_test_binary(test_http http arealight_daemon)
endif()

# renderer/technique/ and renderer/reference/ stay free of GL: their includes (transitively) and
# their libraries' link lists (written here at generate time) are checked, and a program linked
# with arealight_reference alone renders the demo scene.
find_program(AREALIGHT_PYTHON python3)
if(AREALIGHT_PYTHON)
  set(AREALIGHT_LAYERING_LINKS ${CMAKE_CURRENT_BINARY_DIR}/layering_links.txt)
  file(GENERATE OUTPUT ${AREALIGHT_LAYERING_LINKS} CONTENT
"arealight_technique=$<TARGET_PROPERTY:arealight_technique,LINK_LIBRARIES>
arealight_reference=$<TARGET_PROPERTY:arealight_reference,LINK_LIBRARIES>
arealight_renderer=$<TARGET_PROPERTY:arealight_renderer,LINK_LIBRARIES>
")
  add_test(NAME layering_no_gl COMMAND ${AREALIGHT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_no_gl.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(layering_no_gl PROPERTIES LABELS unit
    ENVIRONMENT "AREALIGHT_LAYERING_LINKS=${AREALIGHT_LAYERING_LINKS}")
  # Files in renderer/ and server/ at most 600 lines, functions at most 80 (universal-ctags).
  add_test(NAME structure_limits COMMAND ${AREALIGHT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/structure/check_structure.py
           ${PROJECT_SOURCE_DIR})
  set_tests_properties(structure_limits PROPERTIES LABELS unit)
  # The re-run of docs/benchmarks.md (bench/rerun.sh --quick: one frame of the headline studies).
  add_test(NAME bench_rerun_quick COMMAND ${AREALIGHT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/bench/check_rerun.py
           ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/tests/rerun-quick)
  set_tests_properties(bench_rerun_quick PROPERTIES LABELS gl TIMEOUT 900 RUN_SERIAL TRUE)
endif()
add_executable(reference_only layering/reference_only.cpp)
target_compile_options(reference_only PRIVATE ${AREALIGHT_WARNINGS})
target_link_libraries(reference_only PRIVATE arealight_reference)
add_test(NAME reference_without_gl COMMAND reference_only)
set_tests_properties(reference_without_gl PROPERTIES LABELS unit)

# The contract and the web viewer, checked with npm tools (installed by scripts/npm.sh from the
# lockfile): the OpenAPI document by Redocly's linter, the viewer and the JavaScript client in a
# real headless Chromium (Debian's) driven by playwright-core against a daemon each test starts.
find_program(AREALIGHT_NODE node)
if(AREALIGHT_NODE AND TARGET arealightd)
  add_test(NAME openapi_lint
           COMMAND ${PROJECT_SOURCE_DIR}/node_modules/.bin/redocly lint
                   --config ${PROJECT_SOURCE_DIR}/redocly.yaml ${PROJECT_SOURCE_DIR}/proto/openapi.json
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # No usage report and no update check: the lint needs nothing from the network.
  set_tests_properties(openapi_lint PROPERTIES LABELS http
    ENVIRONMENT "REDOCLY_TELEMETRY=off;REDOCLY_SUPPRESS_UPDATE_NOTICE=true")
  # The Dockerfile, compose file and Kubernetes manifests: schema-valid (ajv on deploy/k8s/schemas)
  # and naming the same set-up script, health route, user, store and nginx hashing.
  find_program(AREALIGHT_PYTHON python3)
  if(AREALIGHT_PYTHON)
    add_test(NAME deploy_manifests COMMAND ${AREALIGHT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_deploy.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(deploy_manifests PROPERTIES LABELS unit)
  endif()
  file(GLOB AREALIGHT_BROWSER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/browser/*.test.mjs)
  foreach(test ${AREALIGHT_BROWSER_TESTS})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME browser.${name} COMMAND ${AREALIGHT_NODE} --test --test-concurrency=1 ${test}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(browser.${name} PROPERTIES LABELS browser TIMEOUT 600
      ENVIRONMENT "AREALIGHT_BINARY_DIR=${PROJECT_BINARY_DIR};AREALIGHT_SHARED_SCENES=${AREALIGHT_SHARED_SCENES}"
      RUN_SERIAL TRUE)
  endforeach()
endif()
