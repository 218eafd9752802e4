# The presets (apps/presets/NAME.toml) compiled into the binary as strings.
set(CAUSTICA_PRESETS preview final reference)
set(PRESET_ENTRIES "")
foreach(preset ${CAUSTICA_PRESETS})
  set(preset_file ${CMAKE_CURRENT_SOURCE_DIR}/presets/${preset}.toml)
  file(READ ${preset_file} preset_text)
  string(APPEND PRESET_ENTRIES
    "        {\"${preset}\", R\"caustica_preset(${preset_text})caustica_preset\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${preset_file})
endforeach()
configure_file(presets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp @ONLY)

add_library(caustica_app STATIC
  cmd_bench.cpp
  cmd_compare.cpp
  cmd_config.cpp
  cmd_render.cpp
  config_options.cpp
  progress.cpp
  render_output.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp
)
target_include_directories(caustica_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_app PUBLIC caustica_passes CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE caustica_warnings)

add_executable(caustica main.cpp)
target_link_libraries(caustica PRIVATE caustica_app caustica_warnings)

if(CAUSTICA_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bench_mapping bench_mapping.cpp)
  target_link_libraries(bench_mapping PRIVATE caustica_mapping benchmark::benchmark
    caustica_warnings)
endif()
