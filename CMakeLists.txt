cmake_minimum_required(VERSION 3.20)
project(caustica VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(CAUSTICA_WERROR "Treat warnings as errors" OFF)
option(CAUSTICA_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(CAUSTICA_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(CAUSTICA_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
# Rendering across processes with Open MPI (core/distributed.h): AUTO builds
# it when Open MPI's development files are found, ON requires them, OFF
# leaves it out (one process).
set(CAUSTICA_MPI AUTO CACHE STRING "Build MPI distribution (AUTO, ON or OFF)")
set_property(CACHE CAUSTICA_MPI PROPERTY STRINGS AUTO ON OFF)

find_package(embree 3 REQUIRED)
find_package(flann REQUIRED)
find_package(TBB REQUIRED)
find_package(glm REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(assimp REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
set(CAUSTICA_HAVE_MPI OFF)
# The C API only (MPI_CXX_SKIP_MPICXX: not the deprecated C++ bindings).
set(MPI_CXX_SKIP_MPICXX ON)
if(NOT CAUSTICA_MPI STREQUAL "OFF")
  if(CAUSTICA_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI QUIET COMPONENTS CXX)
  endif()
  if(MPI_CXX_FOUND)
    set(CAUSTICA_HAVE_MPI ON)
  endif()
endif()
message(STATUS "caustica: MPI distribution ${CAUSTICA_HAVE_MPI}")
# OpenImageIO's CMake config on Debian 12 points at a missing opencv4 include dir.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

add_library(caustica_warnings INTERFACE)
target_compile_options(caustica_warnings INTERFACE -Wall -Wextra -Wshadow)
if(CAUSTICA_WERROR)
  target_compile_options(caustica_warnings INTERFACE -Werror)
endif()

add_library(caustica_options INTERFACE)
if(CAUSTICA_SANITIZE)
  target_compile_options(caustica_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(caustica_options INTERFACE -fsanitize=address,undefined)
endif()
target_compile_definitions(caustica_options INTERFACE GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL
  $<$<CONFIG:Debug>:CAUSTICA_DEBUG>)

add_subdirectory(core)
add_subdirectory(mapping)
add_subdirectory(passes)
add_subdirectory(apps)

enable_testing()
add_subdirectory(tests)

# `cmake --install build [--prefix P]`: the binary, the chart script of
# caustica converge and the presets (also compiled in; installed to be read
# and copied). `cpack --config build/CPackConfig.cmake` makes a .deb of it.
include(GNUInstallDirs)
# Installing (and CPack, which installs first) builds nothing: the build
# comes first, as the README says.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)
install(TARGETS caustica RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES apps/plot_convergence.py DESTINATION ${CMAKE_INSTALL_DATADIR}/caustica)
install(DIRECTORY apps/presets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/caustica/presets FILES_MATCHING PATTERN "*.toml")
install(FILES README.md LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME caustica)
set(CPACK_PACKAGE_VENDOR "caustica")
set(CPACK_PACKAGE_CONTACT "caustica developers <caustica@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "two-pass hybrid renderer for caustics through glass and mirrors")
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# The shared libraries' packages, found by dpkg-shlibdeps; the chart script's.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3-matplotlib")
set(CPACK_PACKAGE_INSTALL_DIRECTORY caustica)
include(CPack)
