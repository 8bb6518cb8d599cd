cmake_minimum_required(VERSION 3.25)
project(clearroute VERSION 0.1.0 LANGUAGES CXX)

# clearroute: occlusion-free navigation terrain. See README.md.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# A head unit builds the runtime alone: -DCLEARROUTE_BUILD_BAKE=OFF -DCLEARROUTE_BUILD_TOOLS=OFF
# -DCLEARROUTE_BUILD_TESTS=OFF needs none of GDAL, OpenImageIO, TBB or CGAL (README: "The package").
option(CLEARROUTE_BUILD_BAKE "Build the offline tools clearroute-bake, clearroute-synth and clearroute-panorama" ON)
option(CLEARROUTE_BUILD_TOOLS "Build the runtime's tools (clearroute-drive)" ON)
option(CLEARROUTE_BUILD_TESTS "Build tests and benchmarks (needs the bake and the tools)" ON)
option(CLEARROUTE_BUILD_GL "Build the OpenGL ES 3.0 renderer (EGL, headless; gl_renderer.h)" ON)
option(CLEARROUTE_WERROR "Treat warnings in our own targets as errors" OFF)
option(BUILD_SHARED_LIBS "Build the runtime's libraries as shared libraries (default: static)" OFF)
if(CLEARROUTE_BUILD_TESTS AND NOT (CLEARROUTE_BUILD_BAKE AND CLEARROUTE_BUILD_TOOLS))
  message(FATAL_ERROR "CLEARROUTE_BUILD_TESTS needs CLEARROUTE_BUILD_BAKE and CLEARROUTE_BUILD_TOOLS "
                      "(the tests bake their data and drive the tools); turn the tests off for a runtime-only build")
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(Warnings)

add_subdirectory(cli)
add_subdirectory(runtime)
if(CLEARROUTE_BUILD_TOOLS)
  add_subdirectory(runtime/tools)
endif()
if(CLEARROUTE_BUILD_BAKE)
  add_subdirectory(bake)
endif()
if(CLEARROUTE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
