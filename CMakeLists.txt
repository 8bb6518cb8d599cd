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

option(CLEARROUTE_BUILD_BAKE "Build the offline bake tool" ON)
option(CLEARROUTE_BUILD_TESTS "Build tests and benchmarks" ON)
option(CLEARROUTE_WERROR "Treat warnings in our own targets as errors" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Warnings)
include(Dependencies)

add_subdirectory(cli)
add_subdirectory(runtime)
if(CLEARROUTE_BUILD_BAKE)
  add_subdirectory(bake)
endif()
if(CLEARROUTE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
