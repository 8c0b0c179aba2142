# arealight: the command-line face of the renderer.
file(GLOB AREALIGHT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(arealight ${AREALIGHT_CLI_SOURCES})
target_compile_options(arealight PRIVATE ${AREALIGHT_WARNINGS})
target_link_libraries(arealight PRIVATE arealight_renderer nlohmann_json::nlohmann_json)

# arealightd: the HTTP render service. Its library (everything but main) is shared with the tests.
file(GLOB AREALIGHT_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/*.cpp)
list(FILTER AREALIGHT_DAEMON_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
if(AREALIGHT_DAEMON_SOURCES)
  add_library(arealight_daemon STATIC ${AREALIGHT_DAEMON_SOURCES})
  target_compile_options(arealight_daemon PRIVATE ${AREALIGHT_WARNINGS})
  target_link_libraries(arealight_daemon PUBLIC arealight_renderer PkgConfig::HTTPLIB
                        nlohmann_json::nlohmann_json Threads::Threads)
  # Light videos are decoded by libavformat/libavcodec from memory (renderer/image has no video).
  pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
  target_link_libraries(arealight_daemon PRIVATE PkgConfig::OIIO PkgConfig::LIBAV)
  # Scene owners are the SHA-256 of their --tokens token (libcrypto, from libssl-dev).
  pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
  target_link_libraries(arealight_daemon PRIVATE PkgConfig::CRYPTO)
  target_compile_definitions(arealight_daemon PUBLIC AREALIGHT_PROTO_DIR="${PROJECT_SOURCE_DIR}/proto"
                             AREALIGHT_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  # build_info in /metrics and the version in /v1/health.
  target_compile_definitions(arealight_daemon PRIVATE AREALIGHT_VERSION="${PROJECT_VERSION}"
                             AREALIGHT_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/main.cpp)
    add_executable(arealightd ${CMAKE_CURRENT_SOURCE_DIR}/daemon/main.cpp)
    target_compile_options(arealightd PRIVATE ${AREALIGHT_WARNINGS})
    target_link_libraries(arealightd PRIVATE arealight_daemon)
  endif()
endif()
