# GeographicLib as the imported target GeographicLib::GeographicLib, for the runtime, the bake and
# an installed static clearroute package. Debian's libgeographiclib-dev has no CMake config file,
# only a Find module (in /usr/share/cmake/geographiclib) that sets variables; this wraps them.
if(NOT TARGET GeographicLib::GeographicLib)
  find_package(GeographicLib CONFIG QUIET)
endif()
if(NOT TARGET GeographicLib::GeographicLib)
  set(_clearroute_module_path ${CMAKE_MODULE_PATH})
  list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
  find_package(GeographicLib REQUIRED)
  set(CMAKE_MODULE_PATH ${_clearroute_module_path})
  add_library(GeographicLib::GeographicLib INTERFACE IMPORTED)
  target_link_libraries(GeographicLib::GeographicLib INTERFACE ${GeographicLib_LIBRARIES})
  target_include_directories(GeographicLib::GeographicLib INTERFACE ${GeographicLib_INCLUDE_DIRS})
endif()
