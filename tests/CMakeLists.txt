# Tests (ctest). Unit tests are small and exact; real-data tests use the Andorra data under
# CLEARROUTE_SHARED_DIR and fail when CI=true and it is missing, skip otherwise (require_data.py).
include(GoogleTest)
get_filename_component(_shared "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
set(CLEARROUTE_SHARED_DIR "${_shared}" CACHE PATH "shared/ beside the checkout (papers, real data, schemas)")
set(CLEARROUTE_TEST_SCRATCH "${CMAKE_BINARY_DIR}/test-scratch")
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(NODE_EXECUTABLE node REQUIRED)
# The tests' own dependencies: GoogleTest, Google Benchmark, CGAL (GPL-3, header-only: only the
# oracle of our triangulation and predicates, support/cdt_cgal.cpp, the one file that includes
# it); GDAL for the test support's rasters; draco, Eigen and nlohmann_json for tinygltf.
find_package(GTest CONFIG REQUIRED)
find_package(benchmark CONFIG REQUIRED)
find_package(CGAL CONFIG REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # bench_decode: meshoptimizer's own decoders as the floor
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
# Tests may include the runtime's private headers by their path under runtime/src ("deform/mba.h").
include_directories(${PROJECT_SOURCE_DIR}/runtime/src)

add_library(clearroute_test_support STATIC support/test_support.cpp support/processes.cpp)
target_include_directories(clearroute_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(clearroute_test_support PUBLIC
  CLEARROUTE_SHARED_DIR="${CLEARROUTE_SHARED_DIR}" CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}"
  CLEARROUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CLEARROUTE_BAKE_EXE="$<TARGET_FILE:clearroute-bake>" CLEARROUTE_TEST_SUPPORT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/support")
target_link_libraries(clearroute_test_support PUBLIC GTest::gtest GDAL::GDAL PRIVATE nlohmann_json::nlohmann_json)
clearroute_set_warnings(clearroute_test_support)

# clearroute_add_gtest(name source... LIBS lib...): one test executable, its tests discovered.
function(clearroute_add_gtest name)
  cmake_parse_arguments(ARG "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE clearroute_test_support GTest::gtest_main ${ARG_LIBS})
  clearroute_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# tinygltf, compiled once in its own file with Draco decoding and hidden symbols (Debian's libdraco
# exports its own copy of tinygltf's symbols, which would otherwise clash). Tests use it as an
# independent second reader of our tiles.
add_library(clearroute_tinygltf STATIC support/tinygltf_impl.cpp)
target_compile_definitions(clearroute_tinygltf PUBLIC TINYGLTF_ENABLE_DRACO TINYGLTF_NO_STB_IMAGE
                                                      TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(clearroute_tinygltf PUBLIC draco::draco Eigen3::Eigen nlohmann_json::nlohmann_json)
set_target_properties(clearroute_tinygltf PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# Crafted tiles (tile_builder.h): raw-float Draco positions, for the reader's tests and fuzz seeds.
add_library(clearroute_test_tiles STATIC support/tile_builder.cpp)
target_include_directories(clearroute_test_tiles PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(clearroute_test_tiles PUBLIC clearroute::runtime PRIVATE draco::draco nlohmann_json::nlohmann_json)
clearroute_set_warnings(clearroute_test_tiles)

# The small analytic bake of the tile stream, tileset reader and HTTP tests (small_bake.h).
add_library(clearroute_test_bake STATIC support/small_bake.cpp)
target_include_directories(clearroute_test_bake PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(clearroute_test_bake PUBLIC clearroute_bake_core clearroute_test_support)
clearroute_set_warnings(clearroute_test_bake)

# --- unit tests (exact answers) ---
clearroute_add_gtest(test_glb runtime/test_glb.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_geodesy runtime/test_geodesy.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_tile_reader runtime/test_tile_reader.cpp LIBS clearroute::runtime clearroute_bake_core
                     clearroute_test_tiles)
target_compile_definitions(test_tile_reader PRIVATE CLEARROUTE_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz")
clearroute_add_gtest(test_tileset_reader runtime/test_tileset_reader.cpp LIBS clearroute::runtime clearroute_test_bake
                     clearroute_test_tiles nlohmann_json::nlohmann_json)
clearroute_add_gtest(test_fill_voids bake/test_fill_voids.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_encode_meshopt bake/test_encode_meshopt.cpp LIBS clearroute::runtime clearroute_bake_core
                     nlohmann_json::nlohmann_json)
clearroute_add_gtest(test_plan_grid bake/test_plan_grid.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_shard_files bake/test_shard_files.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_sample_dem bake/test_sample_dem.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_build_mesh bake/test_build_mesh.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_bake_small bake/test_bake_small.cpp LIBS clearroute_bake_core clearroute_tinygltf)
clearroute_add_gtest(test_encode_tile bake/test_encode_tile.cpp LIBS clearroute_bake_core clearroute::runtime
                     nlohmann_json::nlohmann_json)
clearroute_add_gtest(test_cesium_terrain bake/test_cesium_terrain.cpp LIBS clearroute_bake_core nlohmann_json::nlohmann_json)
clearroute_add_gtest(test_synth_region bake/test_synth_region.cpp LIBS clearroute_synth_core)
clearroute_add_gtest(test_terrain_landmarks bake/test_terrain_landmarks.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_road_landmarks bake/test_road_landmarks.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_road_network bake/test_road_network.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_route runtime/test_route.cpp LIBS clearroute::runtime clearroute_bake_core)
# Route files (route_file.h): GeoJSON and GPX readers, their example files in tests/data/routes.
clearroute_add_gtest(test_route_file runtime/test_route_file.cpp LIBS clearroute::runtime)
target_compile_definitions(test_route_file PRIVATE CLEARROUTE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
clearroute_add_gtest(test_roads_andorra bake/test_roads_andorra.cpp LIBS clearroute::runtime clearroute_bake_core
                     LABELS realdata)

# --- benchmarks: print numbers, not ctest tests ---
add_executable(bench_terrain_landmarks bench/bench_terrain_landmarks.cpp)
target_link_libraries(bench_terrain_landmarks PRIVATE clearroute_bake_core benchmark::benchmark)
clearroute_set_warnings(bench_terrain_landmarks)

# --- real data: one Andorra bake shared by the checks below (ctest fixture) ---
set(ANDORRA_DEM "${CLEARROUTE_SHARED_DIR}/data/andorra/N42E001.hgt")
set(ANDORRA_PBF "${CLEARROUTE_SHARED_DIR}/data/andorra/andorra.osm.pbf")
set(ANDORRA_OUT "${CLEARROUTE_TEST_SCRATCH}/andorra")
set(_py ${Python3_EXECUTABLE})
set(ANDORRA_ROUTES "${CLEARROUTE_SHARED_DIR}/data/andorra/routes.json")
set(ANDORRA_OSM_XML "${CLEARROUTE_SHARED_DIR}/data/andorra/andorra-highways.osm")  # the roads as OSM XML, for edits
# Prefix of every real-data test: skips (exit 77) without the data, fails under CI=true.
set(_needs_andorra ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/require_data.py --require ${ANDORRA_DEM}
                   --require ${ANDORRA_PBF} --require ${ANDORRA_ROUTES} --)
# The bake writes into a fresh directory: the checks below compare whole trees.
add_test(NAME andorra_bake_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${ANDORRA_OUT})
set_tests_properties(andorra_bake_clean PROPERTIES FIXTURES_SETUP andorra_clean LABELS realdata)
add_test(NAME andorra_bake
         COMMAND ${_needs_andorra} $<TARGET_FILE:clearroute-bake> --dem ${ANDORRA_DEM} --roads ${ANDORRA_PBF} --out ${ANDORRA_OUT}
                 --no-progress)
set_tests_properties(andorra_bake PROPERTIES FIXTURES_SETUP andorra FIXTURES_REQUIRED andorra_clean SKIP_RETURN_CODE 77
                     LABELS realdata)

# Built as a plain executable: its checks need the fixture's bake, so ctest runs it as one test.
add_executable(test_bake_andorra bake/test_bake_andorra.cpp)
target_link_libraries(test_bake_andorra PRIVATE clearroute_test_support GTest::gtest_main clearroute::runtime
                                                clearroute_bake_core)
clearroute_set_warnings(test_bake_andorra)
# gtest_discover_tests cannot attach fixtures per test; run the whole binary as one ctest test instead.
# Route matching (route_match.h): the analytic tests one by one; the Andorra ones (routes 1 to 4
# matched back, route files, landmarks) as one test on the fixture's bake.
add_executable(test_route_match runtime/test_route_match.cpp)
target_link_libraries(test_route_match PRIVATE clearroute_test_support GTest::gtest_main clearroute::runtime
                                               clearroute_deform clearroute_bake_core nlohmann_json::nlohmann_json)
clearroute_set_warnings(test_route_match)
gtest_discover_tests(test_route_match TEST_FILTER "-AndorraRouteMatch.*" DISCOVERY_TIMEOUT 60)
add_test(NAME andorra_route_match COMMAND ${_needs_andorra} $<TARGET_FILE:test_route_match> --gtest_filter=AndorraRouteMatch.*)
set_tests_properties(andorra_route_match PROPERTIES FIXTURES_REQUIRED andorra
                     ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT}" LABELS realdata SKIP_RETURN_CODE 77)
add_executable(bench_route_match bench/bench_route_match.cpp)
target_link_libraries(bench_route_match PRIVATE clearroute::runtime benchmark::benchmark nlohmann_json::nlohmann_json)
target_include_directories(bench_route_match PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(bench_route_match PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}"
                                                     CLEARROUTE_SHARED_DIR="${CLEARROUTE_SHARED_DIR}")
clearroute_set_warnings(bench_route_match)
add_test(NAME andorra_tiles COMMAND ${_needs_andorra} $<TARGET_FILE:test_bake_andorra>)
set_tests_properties(andorra_tiles PROPERTIES FIXTURES_REQUIRED andorra ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT}"
                     LABELS realdata SKIP_RETURN_CODE 77)

add_test(NAME andorra_gltf_validator
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs ${ANDORRA_OUT}/tiles)
add_test(NAME andorra_tileset_schema
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/py/validate_tileset.py ${ANDORRA_OUT}/tileset.json
                 --schema-dir ${CLEARROUTE_SHARED_DIR}/schemas/3d-tiles-1.1
                 --extras-schema ${PROJECT_SOURCE_DIR}/schemas/tileset-extras.schema.json)
add_test(NAME andorra_threejs_render
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/render_tile.mjs ${ANDORRA_OUT}/tiles/0/29_367.glb
                 ${CLEARROUTE_TEST_SCRATCH}/andorra_0_29_367.png --min-coverage 0.15)
# What viewers draw of a tile (three.js and CesiumJS, from straight above): roads continuous over
# their terrain, no landmarks (tests/js/roads_continuous.mjs; docs/design/viewer-display.md). At
# least 89 % of the road pixels (tile 0/29_367: 91.3 % in three.js, 89.8 % in CesiumJS; without
# the display lift about a third).
add_test(NAME andorra_viewers_roads
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/roads_continuous.mjs ${ANDORRA_OUT}
                 tiles/0/29_367.glb --min-fraction 0.89 --screenshots ${CLEARROUTE_TEST_SCRATCH}/andorra_viewers)
set_tests_properties(andorra_viewers_roads PROPERTIES TIMEOUT 400)
set_tests_properties(andorra_gltf_validator andorra_tileset_schema andorra_threejs_render andorra_viewers_roads
                     PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77)
# The whole Andorra tileset in CesiumJS, offline, headless (tests/js/cesium_tileset.mjs): at the
# default zoomTo view it settles, loads at most 1/4 of the level-0 bytes and shows no crack; the
# same crack check at a near view over Andorra la Vella where levels 0 to 3 meet. 2-4 minutes
# on software WebGL.
add_test(NAME andorra_cesium_tileset
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/cesium_tileset.mjs ${ANDORRA_OUT}
                 ${CLEARROUTE_TEST_SCRATCH}/andorra_cesium.png --max-fraction 0.25 --near 1.53,42.50)
set_tests_properties(andorra_cesium_tileset PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 700)

# --layout cesium-terrain (write_cesium_terrain.h): Andorra as CesiumJS globe terrain; its GLBs
# through the Khronos validator, its tileset.json through the 3D Tiles 1.1 schema, and
# Cesium3DTilesTerrainProvider in headless Chromium sampling 200 seeded points of Andorra against
# the ordinary bake's level-0 heights (terrain_reference_heights), plus a screenshot.
set(ANDORRA_TERRAIN_OUT "${CLEARROUTE_TEST_SCRATCH}/andorra_terrain")
add_test(NAME andorra_terrain_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${ANDORRA_TERRAIN_OUT})
set_tests_properties(andorra_terrain_clean PROPERTIES FIXTURES_SETUP andorra_terrain_clean LABELS realdata)
add_test(NAME andorra_terrain_bake
         COMMAND ${_needs_andorra} $<TARGET_FILE:clearroute-bake> --dem ${ANDORRA_DEM} --layout cesium-terrain
                 --out ${ANDORRA_TERRAIN_OUT} --no-progress)
set_tests_properties(andorra_terrain_bake PROPERTIES FIXTURES_SETUP andorra_terrain FIXTURES_REQUIRED andorra_terrain_clean
                     SKIP_RETURN_CODE 77 LABELS realdata)
add_executable(terrain_reference_heights support/terrain_reference_heights.cpp)
target_link_libraries(terrain_reference_heights PRIVATE clearroute::runtime)
clearroute_set_warnings(terrain_reference_heights)
add_test(NAME andorra_terrain_gltf_validator
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs ${ANDORRA_TERRAIN_OUT}/tiles)
add_test(NAME andorra_terrain_tileset_schema
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/py/validate_tileset.py ${ANDORRA_TERRAIN_OUT}/tileset.json
                 --schema-dir ${CLEARROUTE_SHARED_DIR}/schemas/3d-tiles-1.1 --schema-only)
set_tests_properties(andorra_terrain_gltf_validator andorra_terrain_tileset_schema
                     PROPERTIES FIXTURES_REQUIRED andorra_terrain LABELS realdata SKIP_RETURN_CODE 77)
add_test(NAME andorra_cesium_terrain
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/cesium_terrain.mjs ${ANDORRA_TERRAIN_OUT}
                 ${CLEARROUTE_TEST_SCRATCH}/andorra_cesium_terrain.png --reference $<TARGET_FILE:terrain_reference_heights>
                 ${ANDORRA_OUT}/tiles/0 --box 1.41,42.43,1.78,42.65 --count 200 --seed 2026 --max-diff-m 1)
set_tests_properties(andorra_cesium_terrain PROPERTIES FIXTURES_REQUIRED "andorra;andorra_terrain" LABELS realdata
                     SKIP_RETURN_CODE 77 TIMEOUT 700)
# The same Andorra bake with --codec meshopt (EXT_meshopt_compression): every tile decodes to the
# Draco bake's geometry (tests/bake/test_codec_andorra.cpp), passes the Khronos validator, renders
# in three.js with MeshoptDecoder, and the tileset loads in CesiumJS like the Draco one.
set(ANDORRA_MESHOPT_OUT "${CLEARROUTE_TEST_SCRATCH}/andorra_meshopt")
add_test(NAME andorra_meshopt_bake_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${ANDORRA_MESHOPT_OUT})
set_tests_properties(andorra_meshopt_bake_clean PROPERTIES FIXTURES_SETUP andorra_meshopt_clean LABELS realdata)
add_test(NAME andorra_meshopt_bake
         COMMAND ${_needs_andorra} $<TARGET_FILE:clearroute-bake> --dem ${ANDORRA_DEM} --roads ${ANDORRA_PBF}
                 --out ${ANDORRA_MESHOPT_OUT} --codec meshopt --no-progress)
set_tests_properties(andorra_meshopt_bake PROPERTIES FIXTURES_SETUP andorra_meshopt FIXTURES_REQUIRED andorra_meshopt_clean
                     SKIP_RETURN_CODE 77 LABELS realdata)
add_executable(test_codec_andorra bake/test_codec_andorra.cpp)
target_link_libraries(test_codec_andorra PRIVATE clearroute_test_support GTest::gtest_main clearroute::runtime)
clearroute_set_warnings(test_codec_andorra)
add_test(NAME andorra_meshopt_tiles COMMAND ${_needs_andorra} $<TARGET_FILE:test_codec_andorra>)
set_tests_properties(andorra_meshopt_tiles PROPERTIES FIXTURES_REQUIRED "andorra;andorra_meshopt"
                     ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT};CLEARROUTE_ANDORRA_MESHOPT_OUT=${ANDORRA_MESHOPT_OUT}"
                     LABELS realdata SKIP_RETURN_CODE 77)
add_test(NAME andorra_meshopt_gltf_validator
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs ${ANDORRA_MESHOPT_OUT}/tiles)
add_test(NAME andorra_meshopt_threejs_render
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/render_tile.mjs
                 ${ANDORRA_MESHOPT_OUT}/tiles/0/29_367.glb ${CLEARROUTE_TEST_SCRATCH}/andorra_meshopt_0_29_367.png
                 --min-coverage 0.15)
add_test(NAME andorra_meshopt_tileset_schema
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/py/validate_tileset.py ${ANDORRA_MESHOPT_OUT}/tileset.json
                 --schema-dir ${CLEARROUTE_SHARED_DIR}/schemas/3d-tiles-1.1
                 --extras-schema ${PROJECT_SOURCE_DIR}/schemas/tileset-extras.schema.json)
set_tests_properties(andorra_meshopt_gltf_validator andorra_meshopt_threejs_render andorra_meshopt_tileset_schema
                     PROPERTIES FIXTURES_REQUIRED andorra_meshopt LABELS realdata SKIP_RETURN_CODE 77)
# The default zoomTo view only (the near view's crack check is the Draco test's): 1-2 minutes.
add_test(NAME andorra_meshopt_cesium_tileset
         COMMAND ${_needs_andorra} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/cesium_tileset.mjs ${ANDORRA_MESHOPT_OUT}
                 ${CLEARROUTE_TEST_SCRATCH}/andorra_meshopt_cesium.png --max-fraction 0.25)
set_tests_properties(andorra_meshopt_cesium_tileset PROPERTIES FIXTURES_REQUIRED andorra_meshopt LABELS realdata
                     SKIP_RETURN_CODE 77 TIMEOUT 700)

# Determinism and resume: bakes Andorra twice more, once killed halfway and resumed.
add_test(NAME andorra_deterministic_resume
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_resume_test.py $<TARGET_FILE:clearroute-bake>
                 ${ANDORRA_DEM} ${ANDORRA_OUT} ${CLEARROUTE_TEST_SCRATCH}/resume --roads ${ANDORRA_PBF})
set_tests_properties(andorra_deterministic_resume PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata
                     SKIP_RETURN_CODE 77)

# Incremental re-bakes: an edit of one road and of the DEM rewrites exactly the tiles whose bytes
# change, byte-identical to a bake from scratch; a smaller --bbox leaves exactly what tileset.json
# lists (tests/cli/bake_incremental_test.py; five Andorra bakes, about 40 s).
add_test(NAME andorra_incremental_rebake
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/require_data.py --require ${ANDORRA_DEM} --require ${ANDORRA_OSM_XML} --
                 ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_incremental_test.py $<TARGET_FILE:clearroute-bake>
                 ${ANDORRA_DEM} ${ANDORRA_OSM_XML} ${CLEARROUTE_TEST_SCRATCH}/incremental)
set_tests_properties(andorra_incremental_rebake PROPERTIES LABELS realdata SKIP_RETURN_CODE 77)
# Sharded bakes (plan / tiles / merge): byte-identical to the single-process bake for 1, 3 and 7
# shards, on the synthetic region and on Andorra (against the fixture's bake); the synthetic run
# also checks every bad input of a sharded bake (tests/cli/bake_shards_test.py).
add_test(NAME bake_shards
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_shards_test.py synthetic $<TARGET_FILE:clearroute-synth>
                 $<TARGET_FILE:clearroute-bake> ${CLEARROUTE_TEST_SCRATCH}/bake_shards)
set_tests_properties(bake_shards PROPERTIES TIMEOUT 600)
add_test(NAME andorra_bake_shards
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_shards_test.py andorra
                 $<TARGET_FILE:clearroute-bake> ${ANDORRA_DEM} ${ANDORRA_PBF} ${ANDORRA_OUT}
                 ${CLEARROUTE_TEST_SCRATCH}/andorra_shards)
set_tests_properties(andorra_bake_shards PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 900)
# The same on a one-node Slurm cluster started on localhost (munged, slurmctld, slurmd; Debian's
# slurm-wlm and munge): scripts/slurm/submit-bake as a 4-task array job and the dependent merge.
# Skips where Slurm cannot start; fails then under CI=true (tests/cli/bake_slurm_test.py).
add_test(NAME andorra_bake_slurm
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_slurm_test.py
                 ${CMAKE_SOURCE_DIR}/scripts/slurm/submit-bake $<TARGET_FILE:clearroute-bake> ${ANDORRA_DEM} ${ANDORRA_PBF}
                 ${ANDORRA_OUT} ${CLEARROUTE_TEST_SCRATCH}/andorra_slurm)
set_tests_properties(andorra_bake_slurm PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 900)
# The Kubernetes Jobs of a sharded bake (plan, the Indexed Job of the shards, merge): the fields
# Kubernetes requires, and options clearroute-bake knows (tests/cli/kubernetes_job_test.py).
add_test(NAME kubernetes_bake_jobs
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/kubernetes_job_test.py ${CMAKE_SOURCE_DIR}/deploy/kubernetes
                 $<TARGET_FILE:clearroute-bake>)

# Bad input: one failure class each, distinct exit codes, one line naming the file, nothing written.
add_test(NAME bake_bad_input
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_bad_input_test.py $<TARGET_FILE:clearroute-bake>
                 ${CLEARROUTE_TEST_SCRATCH}/bad_input)
# One consistent bake per directory: two bakes at once, a bake killed over a previous one, --resume
# over a flipped byte, the fsync path (strace) (tests/cli/bake_output_test.py, synthetic region).
add_test(NAME bake_output
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_output_test.py $<TARGET_FILE:clearroute-synth>
                 $<TARGET_FILE:clearroute-bake> ${CLEARROUTE_TEST_SCRATCH}/bake_output)
set_tests_properties(bake_output PROPERTIES TIMEOUT 600)
clearroute_add_gtest(test_command_line cli/test_command_line.cpp LIBS clearroute_cli)
# The command-line conventions of every tool: --version, --help, did-you-mean, missing options,
# valid values, the one exit-code table (tests/cli/cli_conventions_test.py).
add_test(NAME cli_conventions
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_conventions_test.py $<TARGET_FILE:clearroute-bake>
                 $<TARGET_FILE:clearroute-synth> $<TARGET_FILE:clearroute-panorama> $<TARGET_FILE:clearroute-drive>
                 ${PROJECT_VERSION} ${CLEARROUTE_TEST_SCRATCH}/cli_conventions)
# The bake's report on Andorra: DEM statistics of the baked area (whole file and --bbox) against an
# independent count of the .hgt posts, and the bytes written against the files (tests/cli/bake_report_test.py).
add_test(NAME andorra_bake_report
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_report_test.py $<TARGET_FILE:clearroute-bake>
                 ${ANDORRA_DEM} ${CLEARROUTE_TEST_SCRATCH}/bake_report)
set_tests_properties(andorra_bake_report PROPERTIES LABELS realdata SKIP_RETURN_CODE 77)
clearroute_add_gtest(test_tile_stream runtime/test_tile_stream.cpp LIBS clearroute::runtime clearroute_test_bake
                     nlohmann_json::nlohmann_json)
# The HTTP client against the fault-injecting loopback server (support/fault_http_server.py).
clearroute_add_gtest(test_fetch runtime/test_fetch.cpp LIBS clearroute::runtime clearroute_test_bake)
clearroute_add_gtest(test_camera runtime/test_camera.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_level_selection runtime/test_level_selection.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_drive runtime/test_drive.cpp LIBS clearroute::runtime)

# --- reference renderer and route visibility (render.h, visibility.h) ---
clearroute_add_gtest(test_render runtime/test_render.cpp LIBS clearroute_render)
clearroute_add_gtest(test_visibility runtime/test_visibility.cpp LIBS clearroute_render)
add_executable(bench_render bench/bench_render.cpp)
target_link_libraries(bench_render PRIVATE clearroute_render benchmark::benchmark)
clearroute_set_warnings(bench_render)

# clearroute-drive on the Andorra bake: cache budget over a whole drive, determinism, HTTP equals
# disk, damaged tiles reported (tests/cli/drive_test.py).
add_test(NAME andorra_drive
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/drive_test.py $<TARGET_FILE:clearroute-drive> ${ANDORRA_OUT}
                 ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/drive)
set_tests_properties(andorra_drive PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77)
# clearroute-drive --horizon-m on Andorra route 1: the near layer and the route visibility are the
# drive's without the pyramid, coarse tiles beyond, the triangle bound (tests/cli/drive_horizon_test.py).
add_test(NAME andorra_drive_horizon
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/drive_horizon_test.py $<TARGET_FILE:clearroute-drive>
                 ${ANDORRA_OUT} ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/drive_horizon)
set_tests_properties(andorra_drive_horizon PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 1800)
# Culling cost per frame against the tileset's size (tile_index.h): 63, 3,519 and 200,000 tiles.
add_executable(bench_cull bench/bench_cull.cpp)
target_link_libraries(bench_cull PRIVATE clearroute::runtime clearroute_test_tiles)
clearroute_set_warnings(bench_cull)
# How far a bake's positions lie outside their tile boxes (the reader's margins, tile.h).
add_executable(measure_tile_bounds bench/measure_tile_bounds.cpp)
target_link_libraries(measure_tile_bounds PRIVATE clearroute::runtime)
target_compile_definitions(measure_tile_bounds PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(measure_tile_bounds)
# Pyramid simplification compared by measured error per byte (docs/design/lod.md).
add_executable(bench_lod bench/bench_lod.cpp)
target_link_libraries(bench_lod PRIVATE clearroute_bake_core)
target_compile_definitions(bench_lod PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_lod)
find_package(ZLIB REQUIRED)  # bench_decode: deflated sizes
add_executable(bench_decode bench/bench_decode.cpp)
target_link_libraries(bench_decode PRIVATE clearroute::runtime meshoptimizer::meshoptimizer nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_definitions(bench_decode PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_decode)

# --- GLB writer (glb_write.h): tinygltf read-back, camera pixels, Khronos validator on a sample ---
clearroute_add_gtest(test_glb_write runtime/test_glb_write.cpp LIBS clearroute_render clearroute_tinygltf)
add_executable(glb_write_sample runtime/glb_write_sample.cpp)
target_link_libraries(glb_write_sample PRIVATE clearroute_render)
clearroute_set_warnings(glb_write_sample)
add_test(NAME glb_write_sample COMMAND glb_write_sample ${CLEARROUTE_TEST_SCRATCH}/glb_write_sample)
set_tests_properties(glb_write_sample PROPERTIES FIXTURES_SETUP glb_sample)
add_test(NAME glb_write_validator
         COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs ${CLEARROUTE_TEST_SCRATCH}/glb_write_sample)
set_tests_properties(glb_write_validator PROPERTIES FIXTURES_REQUIRED glb_sample)

# --- multilevel B-spline displacement field (mba.h; Lee et al. 1997, Takahashi et al. 2006 Sec. 6) ---
clearroute_add_gtest(test_mba runtime/test_mba.cpp LIBS clearroute_deform)
add_executable(bench_mba bench/bench_mba.cpp)
target_link_libraries(bench_mba PRIVATE clearroute_deform benchmark::benchmark)
clearroute_set_warnings(bench_mba)

# --- renderer speed on the real Andorra drive (tests/bench/bench_drive_render.cpp) ---
add_executable(bench_drive_render bench/bench_drive_render.cpp)
target_link_libraries(bench_drive_render PRIVATE clearroute_render clearroute::stream benchmark::benchmark)
target_compile_definitions(bench_drive_render PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_drive_render)

# --- the navigation view to the horizon with the pyramid (tests/bench/bench_horizon.cpp) ---
add_executable(bench_horizon bench/bench_horizon.cpp)
target_link_libraries(bench_horizon PRIVATE clearroute_render clearroute::stream)
target_compile_definitions(bench_horizon PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_horizon)

# --- variational panorama solver (Degener & Klein 2009; panorama.h) ---
clearroute_add_gtest(test_panorama runtime/test_panorama.cpp LIBS clearroute_panorama clearroute_render)
add_executable(bench_panorama bench/bench_panorama.cpp)
target_link_libraries(bench_panorama PRIVATE clearroute_panorama benchmark::benchmark)
clearroute_set_warnings(bench_panorama)

# --- our constrained Delaunay triangulation and exact predicates (runtime/src/deform/cdt.h,
# predicates.h), with CGAL (GPL-3, tests only: support/cdt_cgal.cpp) as the oracle ---
add_library(clearroute_cdt_cgal STATIC support/cdt_cgal.cpp)
target_include_directories(clearroute_cdt_cgal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(clearroute_cdt_cgal PUBLIC clearroute_deform PRIVATE CGAL::CGAL)
clearroute_set_warnings(clearroute_cdt_cgal)
# The arrangement inputs of a real drive's keyframes (route_keyframes.h), for test_cdt and bench_arrange.
add_library(clearroute_route_keyframes STATIC support/route_keyframes.cpp)
target_include_directories(clearroute_route_keyframes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(clearroute_route_keyframes PUBLIC CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
target_link_libraries(clearroute_route_keyframes PUBLIC clearroute_drive_core PRIVATE nlohmann_json::nlohmann_json)
clearroute_set_warnings(clearroute_route_keyframes)
clearroute_add_gtest(test_predicates runtime/test_predicates.cpp LIBS clearroute_cdt_cgal)
# test_cdt: the unit tests are discovered; its Andorra test (every keyframe of route 1 against CGAL)
# runs as one ctest test on the bake fixture.
add_executable(test_cdt runtime/test_cdt.cpp)
target_link_libraries(test_cdt PRIVATE clearroute_test_support GTest::gtest_main clearroute_cdt_cgal
                                       clearroute_route_keyframes)
clearroute_set_warnings(test_cdt)
gtest_discover_tests(test_cdt DISCOVERY_TIMEOUT 60 TEST_FILTER "-CdtAndorra.*")
add_test(NAME andorra_cdt_keyframes COMMAND ${_needs_andorra} $<TARGET_FILE:test_cdt> --gtest_filter=CdtAndorra.*)
set_tests_properties(andorra_cdt_keyframes PROPERTIES FIXTURES_REQUIRED andorra ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT}"
                     LABELS realdata SKIP_RETURN_CODE 77)

# --- 2D landmark arrangement (arrange_landmarks.h, Takahashi et al. 2006, Sec. 5) ---
clearroute_add_gtest(test_arrange runtime/test_arrange.cpp LIBS clearroute_deform)
add_executable(bench_arrange bench/bench_arrange.cpp)
target_link_libraries(bench_arrange PRIVATE clearroute_cdt_cgal clearroute_route_keyframes clearroute_test_support
                                            benchmark::benchmark)
clearroute_set_warnings(bench_arrange)

# --- clearroute-panorama (bake/panorama): feature map, region, the tool end to end ---
clearroute_add_gtest(test_panorama_features bake/test_panorama_features.cpp LIBS clearroute_panorama_core)
clearroute_add_gtest(test_panorama_tool bake/test_panorama_tool.cpp LIBS clearroute_panorama_core)
# clearroute-panorama on Andorra: the Grandvalira viewpoint's acceptance (>= 20 % hidden before,
# >= 95 % visible after), the --dem path, and bad input (tests/cli/panorama_test.py).
add_test(NAME andorra_panorama
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/panorama_test.py $<TARGET_FILE:clearroute-panorama>
                 ${ANDORRA_OUT} ${ANDORRA_PBF} ${ANDORRA_DEM} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs
                 ${CLEARROUTE_TEST_SCRATCH}/panorama)
set_tests_properties(andorra_panorama PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77)

# The panorama's edges on the synthetic region, as scripts/demo makes it (tests/cli/panorama_edges_test.py).
add_test(NAME panorama_edges
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/panorama_edges_test.py $<TARGET_FILE:clearroute-synth>
                 $<TARGET_FILE:clearroute-bake> $<TARGET_FILE:clearroute-panorama> ${CLEARROUTE_TEST_SCRATCH}/panorama_edges)
set_tests_properties(panorama_edges PROPERTIES TIMEOUT 1200)

# --- the shared libosmium way reader (read_roads.h: readOsmWays, used by roads and the panorama) ---
clearroute_add_gtest(test_read_osm_ways bake/test_read_osm_ways.cpp LIBS clearroute_bake_core)

# --- the occlusion-free deformation (deform.h, select_landmarks.h) ---
clearroute_add_gtest(test_deform runtime/test_deform.cpp LIBS clearroute_deform clearroute_render)

# --- clearroute-drive's variational frames (drive_variational.h) and the tile stitching (terrain_grid.h) ---
clearroute_add_gtest(test_drive_variational runtime/test_drive_variational.cpp LIBS clearroute_drive_core)
# clearroute-drive's report, frame labels and ghost, and its verdict on its own measurements.
clearroute_add_gtest(test_drive_report runtime/test_drive_report.cpp LIBS clearroute_drive_core)
clearroute_add_gtest(test_drive_labels runtime/test_drive_labels.cpp LIBS clearroute_drive_core)
clearroute_add_gtest(test_drive_tool runtime/test_drive_tool.cpp LIBS clearroute_drive_core)
add_executable(bench_drive_labels bench/bench_drive_labels.cpp)
target_link_libraries(bench_drive_labels PRIVATE clearroute_drive_core benchmark::benchmark)
clearroute_set_warnings(bench_drive_labels)
# clearroute-drive --mode both on Andorra: per-view metrics, GLB snapshots, and the acceptance of the
# occlusion-free view on routes 1, 3 and 4 (tests/cli/deform_test.py).
add_test(NAME andorra_occlusion_free
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/deform_test.py $<TARGET_FILE:clearroute-drive>
                 ${ANDORRA_OUT} ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/occlusion_free ${NODE_EXECUTABLE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs)
set_tests_properties(andorra_occlusion_free PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 3000)
# The same acceptance on the synthetic demo region's pass road, as scripts/demo drives it.
add_test(NAME synthetic_occlusion_free
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/synthetic_test.py $<TARGET_FILE:clearroute-synth>
                 $<TARGET_FILE:clearroute-bake> $<TARGET_FILE:clearroute-drive> ${CLEARROUTE_TEST_SCRATCH}/synthetic)
set_tests_properties(synthetic_occlusion_free PROPERTIES TIMEOUT 1200)

# --- OcclusionFreeView::update on the Andorra drive: per-frame CPU, keyframes, heap churn (prints numbers) ---
add_executable(bench_view bench/bench_view.cpp)
target_link_libraries(bench_view PRIVATE clearroute_deform clearroute_render clearroute::stream)
target_compile_definitions(bench_view PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_view)

# --- the deformation on the GPU: the reference shader (deform_shader.h) and the GL renderer
# (gl_renderer.h), held to deformPoint and to the CPU reference renderer. Without an EGL display
# the GL cases skip with the reason (fail under CI=true). ---
if(CLEARROUTE_BUILD_GL)
  clearroute_add_gtest(test_gl_shader runtime/test_gl_shader.cpp LIBS clearroute_gl clearroute_deform)
  target_compile_definitions(test_gl_shader PRIVATE CLEARROUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
if(CLEARROUTE_BUILD_GL)
  clearroute_add_gtest(test_gl_renderer runtime/test_gl_renderer.cpp LIBS clearroute_gl clearroute_deform)
endif()
# On the real Andorra drive (route 1): the shader's positions on a keyframe and 50 frames in both
# views against the CPU renderer. Needs the fixture's bake: one ctest test, like andorra_tiles.
if(CLEARROUTE_BUILD_GL)
  add_executable(test_gl_andorra runtime/test_gl_andorra.cpp)
  target_link_libraries(test_gl_andorra PRIVATE clearroute_test_support GTest::gtest_main clearroute_gl
                                                clearroute_drive_core nlohmann_json::nlohmann_json)
  clearroute_set_warnings(test_gl_andorra)
  add_test(NAME andorra_gl COMMAND ${_needs_andorra} $<TARGET_FILE:test_gl_andorra>)
  set_tests_properties(andorra_gl PROPERTIES FIXTURES_REQUIRED andorra ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT}"
                       LABELS realdata SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
# GL frames per second on the Andorra drive at 640 x 480 and 1280 x 720, and the host's time on
# the field (tests/bench/bench_gl.cpp; prints numbers, not a test).
if(CLEARROUTE_BUILD_GL)
  add_executable(bench_gl bench/bench_gl.cpp)
  target_link_libraries(bench_gl PRIVATE clearroute_gl clearroute_drive_core nlohmann_json::nlohmann_json)
  target_include_directories(bench_gl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/runtime)
  target_compile_definitions(bench_gl PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}"
                                              CLEARROUTE_SHARED_DIR="${CLEARROUTE_SHARED_DIR}")
  clearroute_set_warnings(bench_gl)
endif()

# --- the installed package (README "The package"): the runtime alone, as a head unit builds it
# (shared, none of GDAL, OpenImageIO, TBB or CGAL found), installed and used by a project of its own
# (tests/package/runtime_only_test.py) ---
add_test(NAME package_runtime_only
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/package/runtime_only_test.py ${PROJECT_SOURCE_DIR}
                 ${CLEARROUTE_TEST_SCRATCH}/package_runtime_only ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER_LAUNCHER})
set_tests_properties(package_runtime_only PROPERTIES TIMEOUT 3000 LABELS package)

# Andorra route 1 as a head unit's GeoJSON polyline (routed on the bake's graph), for the example
# and the C API tests.
add_executable(write_route_geojson package/write_route_geojson.cpp)
target_link_libraries(write_route_geojson PRIVATE clearroute::runtime nlohmann_json::nlohmann_json)
clearroute_set_warnings(write_route_geojson)
set(ANDORRA_ROUTE1_GEOJSON "${CLEARROUTE_TEST_SCRATCH}/andorra_route1.geojson")
add_test(NAME andorra_route1_geojson
         COMMAND ${_needs_andorra} $<TARGET_FILE:write_route_geojson> ${ANDORRA_OUT} ${ANDORRA_ROUTES} 1
                 ${ANDORRA_ROUTE1_GEOJSON})
set_tests_properties(andorra_route1_geojson PROPERTIES FIXTURES_REQUIRED andorra FIXTURES_SETUP andorra_route1
                     LABELS realdata SKIP_RETURN_CODE 77)

# examples/ built against this build installed into a prefix (find_package(clearroute)): its route
# visibility on route 1 at 1 fps equals clearroute-drive's (tests/package/example_test.py).
add_test(NAME andorra_example
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/package/example_test.py ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${CLEARROUTE_TEST_SCRATCH}/example ${CMAKE_COMMAND} $<TARGET_FILE:clearroute-drive>
                 ${ANDORRA_OUT} ${ANDORRA_ROUTE1_GEOJSON} ${CMAKE_CXX_COMPILER_LAUNCHER})
set_tests_properties(andorra_example PROPERTIES FIXTURES_REQUIRED "andorra;andorra_route1" LABELS realdata
                     SKIP_RETURN_CODE 77 TIMEOUT 1800)

# --- the C API (clearroute.h): a test written in C11, linked against the library; without data its
# argument and error checks, on Andorra a short drive equal bit for bit to the C++ API's
# (c_api/c_api_reference.cpp writes the C++ answers) ---
enable_language(C)
add_executable(test_c_api c_api/test_c_api.c)
set_target_properties(test_c_api PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(test_c_api PRIVATE clearroute::c)
clearroute_set_warnings(test_c_api)
add_test(NAME c_api COMMAND test_c_api)
add_executable(c_api_reference c_api/c_api_reference.cpp)
target_link_libraries(c_api_reference PRIVATE clearroute::deform clearroute::runtime)
clearroute_set_warnings(c_api_reference)
set(C_API_REFERENCE "${CLEARROUTE_TEST_SCRATCH}/c_api_reference.bin")
add_test(NAME andorra_c_api_reference
         COMMAND ${_needs_andorra} $<TARGET_FILE:c_api_reference> ${ANDORRA_OUT} ${ANDORRA_ROUTE1_GEOJSON} ${C_API_REFERENCE})
set_tests_properties(andorra_c_api_reference PROPERTIES FIXTURES_REQUIRED "andorra;andorra_route1"
                     FIXTURES_SETUP c_api_reference LABELS realdata SKIP_RETURN_CODE 77)
add_test(NAME andorra_c_api COMMAND ${_needs_andorra} $<TARGET_FILE:test_c_api> ${ANDORRA_OUT} ${C_API_REFERENCE})
set_tests_properties(andorra_c_api PROPERTIES FIXTURES_REQUIRED "andorra;c_api_reference" LABELS realdata
                     SKIP_RETURN_CODE 77)

# --- clearroute-drive on the GL path and its web page ---
# --renderer gl (drive_gl.h): no EGL display is exit 13; a stretch of route 1 on both renderers
# agrees; the whole of route 1 at 1 fps passes the occlusion-free acceptance (tests/cli/drive_gl_test.py).
if(CLEARROUTE_BUILD_GL)
  add_test(NAME andorra_drive_gl
           COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/drive_gl_test.py $<TARGET_FILE:clearroute-drive>
                   ${ANDORRA_OUT} ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/drive_gl)
  set_tests_properties(andorra_drive_gl PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                       TIMEOUT 2400)
endif()
# --export-web (drive_web.h): the page's files, and its player in headless chromium against the
# CPU reference frames (tests/cli/drive_web_test.py, tests/js/web_player_test.mjs).
add_test(NAME andorra_drive_web
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/drive_web_test.py $<TARGET_FILE:clearroute-drive>
                 ${ANDORRA_OUT} ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/drive_web ${PROJECT_SOURCE_DIR}/runtime/shaders
                 ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/web_player_test.mjs)
set_tests_properties(andorra_drive_web PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 900)
# The web page's 16-bit field (drive_web.h): exact analytic cases one by one; on Andorra what it
# does to the drawn vertices, as one test on the bake fixture.
add_executable(test_drive_web runtime/test_drive_web.cpp)
target_link_libraries(test_drive_web PRIVATE clearroute_test_support GTest::gtest_main clearroute_drive_core
                                             nlohmann_json::nlohmann_json)
clearroute_set_warnings(test_drive_web)
gtest_discover_tests(test_drive_web TEST_FILTER "-WebAndorra.*" DISCOVERY_TIMEOUT 60)
add_test(NAME andorra_web_quantisation COMMAND ${_needs_andorra} $<TARGET_FILE:test_drive_web> --gtest_filter=WebAndorra.*)
set_tests_properties(andorra_web_quantisation PROPERTIES FIXTURES_REQUIRED andorra
                     ENVIRONMENT "CLEARROUTE_ANDORRA_OUT=${ANDORRA_OUT}" LABELS realdata SKIP_RETURN_CODE 77)

# --- fuzz harnesses replayed on their seeds and regressions (tests/fuzz; libFuzzer runs: scripts/fuzz) ---
add_subdirectory(fuzz)
