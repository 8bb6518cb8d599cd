# libFuzzer harnesses of the untrusted-input readers (tile, tileset, routing graph) and of the C
# API's entry points (c_api, over a small bake the set-up makes: make_c_api_tileset.py).
#
# clearroute_add_fuzzer(NAME SOURCE LIBS ...) makes, in a build with CLEARROUTE_BUILD_FUZZERS
# (clang, ASan + UBSan; scripts/fuzz), the libFuzzer harness fuzz_NAME; in the ordinary build the
# same harness as replay_NAME, run by ctest on the committed seeds and regressions
# (seeds/NAME, regressions/NAME). A new harness is one source file and one line here, plus its
# name in scripts/fuzz.
find_package(nlohmann_json 3.11 CONFIG REQUIRED)

function(clearroute_add_fuzzer name source)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  if(CLEARROUTE_BUILD_FUZZERS)
    add_executable(fuzz_${name} ${source})
    target_compile_definitions(fuzz_${name} PRIVATE CLEARROUTE_LIBFUZZER)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${name} ${source} replay_main.cpp)
    add_test(NAME fuzz_regressions_${name}
             COMMAND fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
  clearroute_set_warnings(fuzz_${name})
endfunction()

clearroute_add_fuzzer(tile_reader fuzz_tile_reader.cpp LIBS clearroute::runtime nlohmann_json::nlohmann_json)
clearroute_add_fuzzer(tileset_reader fuzz_tileset_reader.cpp LIBS clearroute::runtime)
clearroute_add_fuzzer(routing_graph_reader fuzz_routing_graph_reader.cpp LIBS clearroute::runtime)
clearroute_add_fuzzer(c_api fuzz_c_api.cpp LIBS clearroute::c nlohmann_json::nlohmann_json)

if(NOT CLEARROUTE_BUILD_FUZZERS)
  # The C API harness's tileset: the synthetic region, baked small (a fixture, no real data).
  set(_c_api_tileset ${CLEARROUTE_TEST_SCRATCH}/fuzz_c_api)
  add_test(NAME fuzz_c_api_tileset
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_c_api_tileset.py
                   $<TARGET_FILE:clearroute-synth> $<TARGET_FILE:clearroute-bake> ${_c_api_tileset})
  set_tests_properties(fuzz_c_api_tileset PROPERTIES FIXTURES_SETUP fuzz_c_api_tileset)
  set_tests_properties(fuzz_regressions_c_api PROPERTIES FIXTURES_REQUIRED fuzz_c_api_tileset
                       ENVIRONMENT "CLEARROUTE_FUZZ_TILESET=${_c_api_tileset}/tiles")
endif()

if(NOT CLEARROUTE_BUILD_FUZZERS)
  # The crafted seeds' generator (needs the bake's graph writer and the test tile builder).
  add_executable(fuzz_write_seeds write_seeds.cpp)
  target_link_libraries(fuzz_write_seeds PRIVATE clearroute_bake_core clearroute_test_tiles clearroute_test_support
                                                 nlohmann_json::nlohmann_json)
  clearroute_set_warnings(fuzz_write_seeds)
endif()
