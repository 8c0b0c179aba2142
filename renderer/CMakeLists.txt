# arealight_core: images, scenes, settings. No GL: unit tests and the HTTP side may link it alone.
file(GLOB AREALIGHT_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/image/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/scene/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/settings.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/frame.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/log.cpp)
add_library(arealight_core STATIC ${AREALIGHT_CORE_SOURCES})
target_include_directories(arealight_core PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(arealight_core PRIVATE ${AREALIGHT_WARNINGS})
target_compile_definitions(arealight_core PUBLIC GLM_FORCE_CXX17 GLM_ENABLE_EXPERIMENTAL)
target_link_libraries(arealight_core PUBLIC glm::glm PRIVATE PkgConfig::OIIO nlohmann_json::nlohmann_json
                      draco::draco meshoptimizer::meshoptimizer)

# arealight_technique: the technique's math without GL (camera matrices, VPL placement and
# records, one VPL's light at a point, the multiresolution layout), shared by the GL passes, the
# CPU backend and the CPU reference. It includes no GL header (the layering test checks).
file(GLOB AREALIGHT_TECHNIQUE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/technique/*.cpp)
add_library(arealight_technique STATIC ${AREALIGHT_TECHNIQUE_SOURCES})
target_compile_options(arealight_technique PRIVATE ${AREALIGHT_WARNINGS})
target_link_libraries(arealight_technique PUBLIC arealight_core)

# arealight_reference: the CPU reference and the ray casting it shares with the CPU backend. The
# technique and Embree only: no GL.
file(GLOB AREALIGHT_REFERENCE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reference/*.cpp)
add_library(arealight_reference STATIC ${AREALIGHT_REFERENCE_SOURCES})
target_compile_options(arealight_reference PRIVATE ${AREALIGHT_WARNINGS})
target_link_libraries(arealight_reference PUBLIC arealight_technique embree PRIVATE Threads::Threads)

# arealight_renderer: the GL context, the passes, the pipeline and the CPU pipeline.
file(GLOB AREALIGHT_RENDERER_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/gl/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/passes/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cpu/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/frame_bytes.cpp)
add_library(arealight_renderer STATIC ${AREALIGHT_RENDERER_SOURCES})
# The CPU gather's VPL loop runs over SIMD lanes: square roots need no errno and a division may
# be computed in a lane whose result a select then drops. Neither changes a result.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpu/kernels.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
target_compile_options(arealight_renderer PRIVATE ${AREALIGHT_WARNINGS})
target_link_libraries(arealight_renderer PUBLIC arealight_core arealight_technique arealight_reference
                      PRIVATE arealight_shaders PkgConfig::EPOXY embree Threads::Threads)
