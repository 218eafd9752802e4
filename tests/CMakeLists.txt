# What the test binaries share: temporary folders, scenes from strings,
# region statistics, running the caustica binary.
add_library(caustica_test_util STATIC test_util.cpp)
target_link_libraries(caustica_test_util PUBLIC caustica_passes GTest::gtest
  PRIVATE caustica_warnings)
target_compile_definitions(caustica_test_util PUBLIC
  CAUSTICA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAUSTICA_BINARY="$<TARGET_FILE:caustica>"
  CAUSTICA_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")

add_executable(caustica_tests
  chi2.cpp
  test_bsdf.cpp
  test_caustics.cpp
  test_cli.cpp
  test_compare.cpp
  test_config.cpp
  test_converge.cpp
  test_diagnostics.cpp
  test_dispersion.cpp
  test_spectral.cpp
  test_infinite_lights.cpp
  test_goniometric_image.cpp
  test_viewer.cpp
  test_outputs.cpp
  test_light_groups.cpp
  test_instancing.cpp
  test_motion.cpp
  test_mpi.cpp
  test_pbrt_import.cpp
  test_textures.cpp
  test_gltf_import.cpp
  test_spectrum.cpp
  test_film.cpp
  test_gathering_pass.cpp
  test_render_schedule.cpp
  test_ies.cpp
  test_illumination_footprint.cpp
  test_illumination_map.cpp
  test_image_io.cpp
  test_lights.cpp
  test_mesh_check.cpp
  test_mesh_io.cpp
  test_meshgen.cpp
  test_meshgen_gem.cpp
  test_photon_map.cpp
  test_photon_records.cpp
  test_planner.cpp
  test_balanced_rounds.cpp
  test_progressive.cpp
  test_render.cpp
  test_sampling.cpp
  test_scene.cpp
  test_shipped_scenes.cpp
  test_shooting_pass.cpp
  test_toml_reader.cpp
)
target_link_libraries(caustica_tests PRIVATE caustica_test_util caustica_passes caustica_meshgen
  caustica_image_metrics GTest::gtest
  GTest::gtest_main nlohmann_json::nlohmann_json caustica_warnings assimp::assimp OpenEXR::OpenEXR ZLIB::ZLIB)
add_dependencies(caustica_tests caustica)

# The stability suite (docs/stability.md): each case a scene in
# scenes/tests/ put where a method is known to fail, and a measured
# assertion; one file per case in stability/. `ctest -L stability` runs
# exactly these.
add_executable(caustica_stability_tests
  stability/stability_util.cpp
  stability/noise_blur_sweep.cpp
  stability/test_delta_lights.cpp
  stability/test_tiny_light.cpp
  stability/test_photon_count.cpp
  stability/test_texel_density.cpp
  stability/test_thin_wall.cpp
  stability/test_broken_meshes.cpp
  stability/test_total_internal_reflection.cpp
)
target_link_libraries(caustica_stability_tests PRIVATE caustica_test_util caustica_passes
  GTest::gtest GTest::gtest_main caustica_warnings)
add_dependencies(caustica_stability_tests caustica)

include(GoogleTest)
gtest_discover_tests(caustica_tests DISCOVERY_TIMEOUT 60)
gtest_discover_tests(caustica_stability_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS stability)

# Bad input and faults (docs/robustness.md): malformed and hostile files,
# special files, extreme numbers, signals, a full disk. Part of the normal
# suite; `ctest -L robustness` runs exactly these.
add_executable(caustica_robustness_tests
  test_robust_cli.cpp
  test_robust_files.cpp
  test_robust_mesh.cpp
  test_robust_output.cpp
  test_robust_scene.cpp
  test_robust_toml.cpp
)
target_link_libraries(caustica_robustness_tests PRIVATE caustica_test_util caustica_passes
  GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json caustica_warnings)
add_dependencies(caustica_robustness_tests caustica)
gtest_discover_tests(caustica_robustness_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS robustness)

if(CAUSTICA_FUZZ)
  add_subdirectory(fuzz)
endif()

# Every fuzz target replayed over its seeds in the normal build
# (`ctest -L fuzz-replay`, tests/fuzz/replay.cmake).
if(NOT CAUSTICA_FUZZ)
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/replay.cmake)
endif()

# cmake --install and CPack's .deb (tests/install_check.sh).
add_test(NAME install_and_package COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_check.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install_and_package PROPERTIES TIMEOUT 300)
