# The fuzz targets' input functions outside the fuzz build: each fuzz_*.cpp
# with the replay main of replay_main.cpp, run once over its seeds (no
# sanitizers unless CAUSTICA_SANITIZE). `ctest -L fuzz-replay` runs exactly
# these; a crash, an abort or an escaping exception on any seed fails.
# Included from tests/CMakeLists.txt when CAUSTICA_FUZZ is off (the fuzz
# build replays with `build-fuzz/bin/fuzz_x -runs=0 DIR`).
set(CAUSTICA_FUZZ_TARGETS fuzz_toml fuzz_ies fuzz_mesh fuzz_spectrum fuzz_pbrt fuzz_gltf fuzz_exr fuzz_hdr)
foreach(target ${CAUSTICA_FUZZ_TARGETS})
  add_executable(${target}_replay ${CMAKE_CURRENT_LIST_DIR}/${target}.cpp
    ${CMAKE_CURRENT_LIST_DIR}/replay_main.cpp)
  target_link_libraries(${target}_replay PRIVATE caustica_passes caustica_warnings)
endforeach()

set(_fuzz_dir ${CMAKE_CURRENT_LIST_DIR})
add_test(NAME fuzz_replay.toml COMMAND fuzz_toml_replay --ext=.toml
  ${PROJECT_SOURCE_DIR}/scenes ${PROJECT_SOURCE_DIR}/apps/presets ${_fuzz_dir}/toml_seeds)
add_test(NAME fuzz_replay.ies COMMAND fuzz_ies_replay ${_fuzz_dir}/ies_seeds)
# Each mesh behind its reader-choosing byte (0: PLY, 1: OBJ), as
# make_mesh_seeds.sh writes them; at most 2 MiB each.
add_test(NAME fuzz_replay.mesh COMMAND fuzz_mesh_replay --ext=.ply,.obj --max-bytes=2097152
  --prefix=.ply:0 --prefix=.obj:1
  ${PROJECT_SOURCE_DIR}/scenes/meshes ${PROJECT_SOURCE_DIR}/scenes/tests)
add_test(NAME fuzz_replay.spectrum COMMAND fuzz_spectrum_replay ${_fuzz_dir}/spectrum_seeds)
add_test(NAME fuzz_replay.pbrt COMMAND fuzz_pbrt_replay --ext=.pbrt ${_fuzz_dir}/pbrt_seeds)
add_test(NAME fuzz_replay.gltf COMMAND fuzz_gltf_replay --ext=.gltf,.glb ${_fuzz_dir}/gltf_seeds)
add_test(NAME fuzz_replay.exr COMMAND fuzz_exr_replay --ext=.exr ${_fuzz_dir}/exr_seeds)
add_test(NAME fuzz_replay.hdr COMMAND fuzz_hdr_replay --ext=.hdr
  ${_fuzz_dir}/hdr_seeds ${PROJECT_SOURCE_DIR}/scenes/sunlit-glass)
set_tests_properties(fuzz_replay.toml fuzz_replay.ies fuzz_replay.mesh fuzz_replay.spectrum
  fuzz_replay.pbrt fuzz_replay.gltf fuzz_replay.exr fuzz_replay.hdr PROPERTIES LABELS fuzz-replay TIMEOUT 120)
