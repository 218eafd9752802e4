add_subdirectory(meshgen)

add_library(caustica_app STATIC
  cmd_bench.cpp
  cmd_compare.cpp
  cmd_mesh.cpp
  cmd_render.cpp
  progress.cpp
  render_output.cpp
)
target_include_directories(caustica_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_app PUBLIC caustica_passes caustica_meshgen CLI11::CLI11
  nlohmann_json::nlohmann_json PRIVATE caustica_warnings)

add_executable(caustica main.cpp)
target_link_libraries(caustica PRIVATE caustica_app caustica_warnings)

if(CAUSTICA_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bench_mapping bench_mapping.cpp)
  target_link_libraries(bench_mapping PRIVATE caustica_mapping benchmark::benchmark
    caustica_warnings)
endif()
