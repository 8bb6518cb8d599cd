# The runtime's tools: clearroute-drive (thin main over drive_tool.cpp). CLI11 lives in the mains.
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_library(clearroute_drive_core STATIC drive_tool.cpp drive_report.cpp drive_labels.cpp drive_scene.cpp drive_variational.cpp drive_gl.cpp
                                         drive_web.cpp)
find_package(ZLIB REQUIRED)
target_include_directories(clearroute_drive_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_drive_core PUBLIC clearroute_render clearroute_deform clearroute_panorama clearroute::runtime
                                           clearroute_deform_shader PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)
# --renderer gl (drive_gl.h): the GL renderer when it is built.
if(CLEARROUTE_BUILD_GL)
  target_link_libraries(clearroute_drive_core PUBLIC clearroute_gl)
  target_compile_definitions(clearroute_drive_core PRIVATE CLEARROUTE_HAVE_GL=1)
else()
  target_compile_definitions(clearroute_drive_core PRIVATE CLEARROUTE_HAVE_GL=0)
endif()
clearroute_set_warnings(clearroute_drive_core)

add_executable(clearroute-drive drive_main.cpp)
target_link_libraries(clearroute-drive PRIVATE clearroute_drive_core clearroute_cli)
clearroute_set_warnings(clearroute-drive)
install(TARGETS clearroute-drive RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The player of --export-web (drive_web.h): web/ and three.js with its glTF, Draco and Meshopt
# loaders, taken at build time from npm's copy in tests/js/node_modules (scripts/setup installs it)
# into the build tree, which the tool copies into each page.
set(_web_out ${CMAKE_CURRENT_BINARY_DIR}/web)
set(_three ${PROJECT_SOURCE_DIR}/tests/js/node_modules/three)
set(_web_copies "${CMAKE_CURRENT_SOURCE_DIR}/web/index.html=index.html" "${CMAKE_CURRENT_SOURCE_DIR}/web/player.js=player.js")
if(EXISTS ${_three}/build/three.module.js)
  foreach(_file build/three.module.js build/three.core.js LICENSE examples/jsm/loaders/GLTFLoader.js
                examples/jsm/loaders/DRACOLoader.js examples/jsm/utils/BufferGeometryUtils.js
                examples/jsm/utils/SkeletonUtils.js examples/jsm/libs/meshopt_decoder.module.js
                examples/jsm/libs/draco/draco_decoder.js examples/jsm/libs/draco/draco_decoder.wasm
                examples/jsm/libs/draco/draco_wasm_wrapper.js)
    list(APPEND _web_copies "${_three}/${_file}=lib/three/${_file}")
  endforeach()
else()
  message(STATUS "three.js not in tests/js/node_modules (scripts/setup installs it): --export-web will say so")
endif()
set(_web_outputs)
foreach(_pair IN LISTS _web_copies)
  string(REPLACE "=" ";" _parts "${_pair}")
  list(GET _parts 0 _from)
  list(GET _parts 1 _to)
  add_custom_command(OUTPUT ${_web_out}/${_to} COMMAND ${CMAKE_COMMAND} -E copy ${_from} ${_web_out}/${_to}
                     DEPENDS ${_from} VERBATIM)
  list(APPEND _web_outputs ${_web_out}/${_to})
endforeach()
add_custom_target(clearroute_web_player ALL DEPENDS ${_web_outputs})
add_dependencies(clearroute-drive clearroute_web_player)
target_compile_definitions(clearroute_drive_core PRIVATE CLEARROUTE_WEB_ASSETS_DIR="${_web_out}")
