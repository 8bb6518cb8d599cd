# The runtime's tools: clearroute-drive (thin main over drive_tool.cpp). CLI11 lives in the mains.
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_library(clearroute_drive_core STATIC drive_tool.cpp drive_report.cpp drive_labels.cpp drive_scene.cpp drive_variational.cpp)
target_include_directories(clearroute_drive_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_drive_core PUBLIC clearroute_render clearroute_deform clearroute_panorama clearroute::runtime PRIVATE nlohmann_json::nlohmann_json)
clearroute_set_warnings(clearroute_drive_core)

add_executable(clearroute-drive drive_main.cpp)
target_link_libraries(clearroute-drive PRIVATE clearroute_drive_core clearroute_cli)
clearroute_set_warnings(clearroute-drive)
install(TARGETS clearroute-drive RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
