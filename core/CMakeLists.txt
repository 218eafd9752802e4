# The core in two libraries: caustica_core, math and sampling and the scene
# model (shapes, materials, lights, camera), which reads no file; and
# caustica_io (core/io/), the file formats that build the model or hold its
# images, over it.
include(${PROJECT_SOURCE_DIR}/cmake/cie_tables.cmake)
caustica_cie_tables(${CMAKE_CURRENT_BINARY_DIR}/cie_data.cpp)
add_library(caustica_core STATIC
  bsdf.cpp
  camera.cpp
  color.cpp
  dispersion.cpp
  distributed.cpp
  embree_scene.cpp
  error.cpp
  goniometric.cpp
  lights.cpp
  log.cpp
  math.cpp
  mesh_check.cpp
  motion.cpp
  process_load.cpp
  sampler.cpp
  sampling.cpp
  scene.cpp
  shapes.cpp
  spectral.cpp
  spectrum.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/cie_data.cpp
)
target_include_directories(caustica_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(caustica_core
  PUBLIC glm::glm caustica_options
  PRIVATE caustica_warnings embree)
if(CAUSTICA_HAVE_MPI)
  target_compile_definitions(caustica_core PRIVATE CAUSTICA_HAVE_MPI)
  target_link_libraries(caustica_core PUBLIC MPI::MPI_CXX)
endif()

add_subdirectory(io)
