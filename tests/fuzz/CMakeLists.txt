# libFuzzer targets (clang only): configure a build folder of their own,
#   CXX=clang++ cmake -S . -B build-fuzz -DCAUSTICA_FUZZ=ON
#   cmake --build build-fuzz --target caustica_fuzz_mesh
#   build-fuzz/bin/caustica_fuzz_mesh -close_fd_mask=2 CORPUS_DIR
# (the corpus folder may start with the seeds of make_mesh_seeds.sh).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAUSTICA_FUZZ needs clang (libFuzzer): set CXX=clang++")
endif()
add_executable(caustica_fuzz_mesh
  fuzz_mesh.cpp
  ${PROJECT_SOURCE_DIR}/core/log.cpp
  ${PROJECT_SOURCE_DIR}/core/mesh_readers.cpp
  ${PROJECT_SOURCE_DIR}/core/obj_reader.cpp
  ${PROJECT_SOURCE_DIR}/core/ply_reader.cpp
)
target_include_directories(caustica_fuzz_mesh PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(caustica_fuzz_mesh PRIVATE -g -O1
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(caustica_fuzz_mesh PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(caustica_fuzz_mesh PRIVATE glm::glm caustica_options caustica_warnings)
