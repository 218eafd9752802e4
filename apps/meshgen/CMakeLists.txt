add_library(caustica_meshgen STATIC
  gem.cpp
  glassware.cpp
  lathe.cpp
  ply_write.cpp
  polyhedron.cpp
  profile.cpp
  tri_mesh.cpp
)
target_include_directories(caustica_meshgen PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_meshgen PUBLIC caustica_io PRIVATE caustica_warnings)
