add_library(caustica_passes STATIC
  balanced_rounds.cpp
  caustic_caches.cpp
  emission_targets.cpp
  film.cpp
  light_groups.cpp
  gathering_pass.cpp
  pass_config.cpp
  render_job.cpp
  render_plan.cpp
  render_schedule.cpp
  round_error.cpp
  scene_pilot.cpp
  shooting_pass.cpp
)
target_include_directories(caustica_passes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_passes PUBLIC caustica_core caustica_io caustica_mapping TBB::tbb
  PRIVATE caustica_warnings)
