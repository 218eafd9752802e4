add_executable(caustica_tests
  chi2.cpp
  test_util.cpp
  test_bsdf.cpp
  test_caustics.cpp
  test_cli.cpp
  test_compare.cpp
  test_config.cpp
  test_converge.cpp
  test_diagnostics.cpp
  test_ies.cpp
  test_illumination_map.cpp
  test_image_io.cpp
  test_lights.cpp
  test_mesh_io.cpp
  test_meshgen.cpp
  test_meshgen_gem.cpp
  test_photon_map.cpp
  test_progressive.cpp
  test_render.cpp
  test_sampling.cpp
  test_scene.cpp
  test_shipped_scenes.cpp
  test_shooting_pass.cpp
)
target_link_libraries(caustica_tests PRIVATE caustica_passes caustica_meshgen GTest::gtest GTest::gtest_main
  nlohmann_json::nlohmann_json
  caustica_warnings)
target_compile_definitions(caustica_tests PRIVATE
  CAUSTICA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAUSTICA_BINARY="$<TARGET_FILE:caustica>")
add_dependencies(caustica_tests caustica)

include(GoogleTest)
gtest_discover_tests(caustica_tests DISCOVERY_TIMEOUT 60)
