add_library(caustica_io STATIC
  file_read.cpp
  gltf_import.cpp
  ies.cpp
  image_io.cpp
  mesh_io.cpp
  pbrt_import.cpp
  mesh_readers.cpp
  number_text.cpp
  obj_reader.cpp
  ply_reader.cpp
  scene_loader.cpp
  spectrum_csv.cpp
  texture_store.cpp
  toml_reader.cpp
)
target_include_directories(caustica_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_io
  PUBLIC caustica_core tomlplusplus::tomlplusplus
  PRIVATE caustica_warnings PkgConfig::OIIO OpenEXR::OpenEXR TBB::tbb assimp::assimp nlohmann_json::nlohmann_json)
