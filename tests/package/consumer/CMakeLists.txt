# A project of its own that uses an installed clearroute package (tests/package/runtime_only_test.py
# builds it against the runtime-only install): every component links, the C API links from C11.
cmake_minimum_required(VERSION 3.25)
project(clearroute_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The package refuses what it does not have: an unknown component, an incompatible version.
find_package(clearroute 0.1 QUIET COMPONENTS no_such_component)
if(clearroute_FOUND)
  message(FATAL_ERROR "find_package(clearroute) accepted an unknown component")
endif()
find_package(clearroute 1.0 QUIET)
if(clearroute_FOUND)
  message(FATAL_ERROR "find_package(clearroute 1.0) accepted version ${clearroute_VERSION}")
endif()

find_package(clearroute 0.1 REQUIRED COMPONENTS core format stream nav deform render panorama deform_shader gl c)

add_executable(installed_check installed_check.cpp)
target_link_libraries(installed_check PRIVATE clearroute::core clearroute::format clearroute::stream clearroute::nav
                                              clearroute::deform clearroute::render clearroute::panorama
                                              clearroute::deform_shader clearroute::gl)

add_executable(c_check c_check.c)
set_target_properties(c_check PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(c_check PRIVATE clearroute::c)
