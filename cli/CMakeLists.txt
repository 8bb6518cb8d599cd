# The command-line conventions every tool shares (README "Tools", "Exit codes"): the exit-code
# table and the library-version record (header-only, so the bake's stages can use them without
# CLI11) and the CLI11 glue (--version, "did you mean", missing options, valid values). The
# runtime library never uses it.
add_library(clearroute_cli_headers INTERFACE)
target_include_directories(clearroute_cli_headers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

find_package(CLI11 CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)  # its version for --version
find_package(CURL REQUIRED)  # its run-time version for --version (the runtime links it anyway)
add_library(clearroute_cli STATIC command_line.cpp)
target_link_libraries(clearroute_cli PUBLIC clearroute_cli_headers CLI11::CLI11 PRIVATE draco::draco CURL::libcurl)
target_compile_definitions(clearroute_cli PRIVATE CLEARROUTE_VERSION="${PROJECT_VERSION}")
clearroute_set_warnings(clearroute_cli)
