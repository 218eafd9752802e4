add_library(caustica_io STATIC
  exr_header.cpp
  file_read.cpp
  gltf_import.cpp
  gzip.cpp
  ies.cpp
  image_io.cpp
  image_module_loader.cpp
  mesh_io.cpp
  pbrt_import.cpp
  mesh_readers.cpp
  number_text.cpp
  obj_reader.cpp
  ply_reader.cpp
  rgbe.cpp
  scene_loader.cpp
  spectrum_csv.cpp
  texture_store.cpp
  toml_reader.cpp
)
target_include_directories(caustica_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_io
  PUBLIC caustica_core tomlplusplus::tomlplusplus
  PRIVATE caustica_warnings OpenEXR::OpenEXR PNG::PNG TBB::tbb assimp::assimp nlohmann_json::nlohmann_json ZLIB::ZLIB
          ${CMAKE_DL_LIBS})

# OpenImageIO in a module of its own (core/io/image_module.h): the formats
# other than OpenEXR and the texture lookups, loaded by the first reader of
# one. Built beside the programs (bin/), installed in lib/caustica/, where
# image_module() looks for it.
add_library(caustica_oiio MODULE image_module.cpp)
target_include_directories(caustica_oiio PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_oiio PRIVATE caustica_warnings PkgConfig::OIIO)
set_target_properties(caustica_oiio PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
  CXX_VISIBILITY_PRESET hidden)
# Every program that links caustica_io finds the module built.
add_dependencies(caustica_io caustica_oiio)
install(TARGETS caustica_oiio LIBRARY DESTINATION lib/caustica)
