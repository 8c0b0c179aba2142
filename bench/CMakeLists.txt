file(GLOB AREALIGHT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS AREALIGHT_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${AREALIGHT_WARNINGS})
  target_link_libraries(${name} PRIVATE arealight_renderer nlohmann_json::nlohmann_json)
endforeach()

# The daemon's load benchmark is an HTTP client.
if(TARGET load_bench)
  target_link_libraries(load_bench PRIVATE PkgConfig::HTTPLIB)
endif()
