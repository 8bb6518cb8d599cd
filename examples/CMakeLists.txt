# The example, built against an installed clearroute package:
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=/where/clearroute/is/installed
cmake_minimum_required(VERSION 3.25)
project(clearroute_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(clearroute 0.1 REQUIRED COMPONENTS stream nav deform render)

add_executable(occlusion_free_drive occlusion_free_drive.cpp)
target_link_libraries(occlusion_free_drive PRIVATE clearroute::stream clearroute::deform clearroute::render)
