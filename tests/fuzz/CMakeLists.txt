# libFuzzer targets for the parsers (-DCAUSTICA_FUZZ=ON, needs clang): every
# library is built with coverage instrumentation and AddressSanitizer +
# UBSan, in a build folder of its own:
#   CXX=clang++ cmake -S . -B build-fuzz -DCAUSTICA_FUZZ=ON
#   cmake --build build-fuzz --target fuzz_toml fuzz_ies fuzz_mesh fuzz_spectrum fuzz_pbrt fuzz_gltf fuzz_exr fuzz_hdr
# Run one with its seed corpus and dictionary, for example
#   build-fuzz/bin/fuzz_toml -dict=tests/fuzz/toml.dict -max_len=4096 \
#       CORPUS_DIR scenes apps/presets
#   build-fuzz/bin/fuzz_ies -dict=tests/fuzz/ies.dict CORPUS_DIR tests/fuzz/ies_seeds
#   build-fuzz/bin/fuzz_mesh -close_fd_mask=2 CORPUS_DIR
#   build-fuzz/bin/fuzz_spectrum -dict=tests/fuzz/spectrum.dict CORPUS_DIR \
#       tests/fuzz/spectrum_seeds
#   build-fuzz/bin/fuzz_pbrt -dict=tests/fuzz/pbrt.dict -max_len=8192 -close_fd_mask=3 \
#       CORPUS_DIR tests/fuzz/pbrt_seeds
#   build-fuzz/bin/fuzz_gltf -dict=tests/fuzz/gltf.dict -max_len=16384 -close_fd_mask=3 \
#       CORPUS_DIR tests/fuzz/gltf_seeds
#   build-fuzz/bin/fuzz_exr -max_len=65536 CORPUS_DIR tests/fuzz/exr_seeds
#   build-fuzz/bin/fuzz_hdr -dict=tests/fuzz/hdr.dict -max_len=65536 CORPUS_DIR tests/fuzz/hdr_seeds
# (the mesh corpus may start with the seeds of make_mesh_seeds.sh). The normal
# build replays every seed once: `ctest -L fuzz-replay` (replay.cmake).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAUSTICA_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
endif()
target_compile_options(caustica_options INTERFACE
  -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
target_link_options(caustica_options INTERFACE -fsanitize=address,undefined)

foreach(target fuzz_toml fuzz_ies fuzz_mesh fuzz_spectrum fuzz_pbrt fuzz_gltf fuzz_exr fuzz_hdr)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE caustica_passes caustica_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
