add_library(caustica_core STATIC
  bsdf.cpp
  camera.cpp
  color.cpp
  embree_scene.cpp
  error.cpp
  file_read.cpp
  ies.cpp
  image_io.cpp
  image_metrics.cpp
  lights.cpp
  log.cpp
  math.cpp
  mesh_check.cpp
  mesh_io.cpp
  mesh_readers.cpp
  obj_reader.cpp
  ply_reader.cpp
  sampler.cpp
  sampling.cpp
  scene.cpp
  scene_loader.cpp
  shapes.cpp
  toml_reader.cpp
)
target_include_directories(caustica_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_core
  PUBLIC glm::glm tomlplusplus::tomlplusplus caustica_options
  PRIVATE caustica_warnings embree PkgConfig::OIIO OpenEXR::OpenEXR)
