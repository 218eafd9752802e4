add_library(caustica_mapping STATIC
  illumination_charts.cpp
  illumination_density.cpp
  illumination_footprint.cpp
  illumination_map.cpp
  illumination_splat.cpp
  kernels.cpp
  photons.cpp
  photon_map.cpp
)
target_include_directories(caustica_mapping PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_mapping PUBLIC caustica_core PRIVATE caustica_warnings
  flann::flann_cpp TBB::tbb)
