# The presets (apps/presets/NAME.toml) compiled into the binary as strings.
set(CAUSTICA_PRESETS preview final reference pathtraced photonmap illummap progressive spectral rgb)
set(PRESET_ENTRIES "")
foreach(preset ${CAUSTICA_PRESETS})
  set(preset_file ${CMAKE_CURRENT_SOURCE_DIR}/presets/${preset}.toml)
  file(READ ${preset_file} preset_text)
  string(APPEND PRESET_ENTRIES
    "        {\"${preset}\", R\"caustica_preset(${preset_text})caustica_preset\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${preset_file})
endforeach()
configure_file(presets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp @ONLY)

# The page of `caustica view` (apps/viewer/viewer.html) compiled in as a string.
set(viewer_page ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html)
file(READ ${viewer_page} VIEWER_PAGE)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${viewer_page})
configure_file(viewer/viewer_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)
# cpp-httplib: Debian builds it as a library (its .pc file gives the macros
# the header needs).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_subdirectory(meshgen)

# Image comparison metrics (compare, converge and their tests).
add_library(caustica_image_metrics STATIC image_metrics.cpp)
target_include_directories(caustica_image_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_image_metrics PUBLIC caustica_io PRIVATE caustica_warnings)

# The version and the commit, rewritten at every build when they change.
add_custom_target(caustica_version_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp -P ${PROJECT_SOURCE_DIR}/cmake/version_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp
  COMMENT "caustica version and commit")

add_library(caustica_app STATIC
  cli_checks.cpp
  cmd_bench.cpp
  cmd_compare.cpp
  cmd_config.cpp
  cmd_convert.cpp
  cmd_converge.cpp
  cmd_mesh.cpp
  cmd_plan.cpp
  cmd_render.cpp
  cmd_view.cpp
  config_options.cpp
  progress.cpp
  render_output.cpp
  render_stats.cpp
  time_limit_watchdog.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp
)
add_dependencies(caustica_app caustica_version_info)
target_include_directories(caustica_app PUBLIC ${PROJECT_SOURCE_DIR})
# The chart script of `caustica converge`, run with Debian's python3 (which
# has python3-matplotlib) in preference to another one on the PATH.
find_program(CAUSTICA_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT CAUSTICA_PYTHON)
  find_program(CAUSTICA_PYTHON python3 REQUIRED)
endif()
configure_file(plot_convergence.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/plot_convergence.py COPYONLY)
target_compile_definitions(caustica_app PRIVATE
  CAUSTICA_PYTHON="${CAUSTICA_PYTHON}"
  CAUSTICA_CHART_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_convergence.py")
target_link_libraries(caustica_app PUBLIC caustica_passes caustica_meshgen caustica_image_metrics CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE caustica_warnings ZLIB::ZLIB PkgConfig::HTTPLIB)

add_executable(caustica main.cpp)
target_link_libraries(caustica PRIVATE caustica_app caustica_warnings)

if(CAUSTICA_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bench_mapping bench_mapping.cpp)
  target_link_libraries(bench_mapping PRIVATE caustica_mapping caustica_io benchmark::benchmark
    caustica_warnings)
endif()
