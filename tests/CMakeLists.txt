# Tests (ctest). Unit tests are small and exact; real-data tests use ../shared/data/andorra and
# fail when CI=true and it is missing, skip otherwise (CLEARROUTE_REQUIRE_DATA).
include(GoogleTest)
get_filename_component(_shared "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
set(CLEARROUTE_SHARED_DIR "${_shared}" CACHE PATH "shared/ beside the checkout (papers, real data, schemas)")
set(CLEARROUTE_TEST_SCRATCH "${CMAKE_BINARY_DIR}/test-scratch")
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(NODE_EXECUTABLE node REQUIRED)

add_library(clearroute_test_support STATIC support/test_support.cpp)
target_include_directories(clearroute_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(clearroute_test_support PUBLIC
  CLEARROUTE_SHARED_DIR="${CLEARROUTE_SHARED_DIR}" CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}"
  CLEARROUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CLEARROUTE_BAKE_EXE="$<TARGET_FILE:clearroute-bake>")
target_link_libraries(clearroute_test_support PUBLIC GTest::gtest GDAL::GDAL)
clearroute_set_warnings(clearroute_test_support)

# clearroute_add_gtest(name source... LIBS lib...): one test executable, its tests discovered.
function(clearroute_add_gtest name)
  cmake_parse_arguments(ARG "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE clearroute_test_support GTest::gtest_main ${ARG_LIBS})
  clearroute_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# tinygltf, compiled once in its own file with Draco decoding and hidden symbols (see
# ../shared/docs/dependencies.md: libdraco exports its own tinygltf). Tests use it as an
# independent second reader of our tiles.
add_library(clearroute_tinygltf STATIC support/tinygltf_impl.cpp)
target_compile_definitions(clearroute_tinygltf PUBLIC TINYGLTF_ENABLE_DRACO TINYGLTF_NO_STB_IMAGE
                                                      TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(clearroute_tinygltf PUBLIC draco::draco Eigen3::Eigen nlohmann_json::nlohmann_json)
set_target_properties(clearroute_tinygltf PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# --- unit tests (exact answers) ---
clearroute_add_gtest(test_glb runtime/test_glb.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_geodesy runtime/test_geodesy.cpp LIBS clearroute::runtime)
clearroute_add_gtest(test_tile_reader runtime/test_tile_reader.cpp LIBS clearroute::runtime clearroute_bake_core)
clearroute_add_gtest(test_fill_voids bake/test_fill_voids.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_encode_meshopt bake/test_encode_meshopt.cpp LIBS clearroute::runtime clearroute_bake_core
                     nlohmann_json::nlohmann_json)
clearroute_add_gtest(test_plan_grid bake/test_plan_grid.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_sample_dem bake/test_sample_dem.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_build_mesh bake/test_build_mesh.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_bake_small bake/test_bake_small.cpp LIBS clearroute_bake_core clearroute_tinygltf)
clearroute_add_gtest(test_synth_region bake/test_synth_region.cpp LIBS clearroute_synth_core)
clearroute_add_gtest(test_terrain_landmarks bake/test_terrain_landmarks.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_road_landmarks bake/test_road_landmarks.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_road_network bake/test_road_network.cpp LIBS clearroute_bake_core)
clearroute_add_gtest(test_route runtime/test_route.cpp LIBS clearroute::runtime clearroute_bake_core)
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
set_tests_properties(andorra_gltf_validator andorra_tileset_schema andorra_threejs_render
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

# Bad input: one failure class each, distinct exit codes, one line naming the file, nothing written.
add_test(NAME bake_bad_input
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bake_bad_input_test.py $<TARGET_FILE:clearroute-bake>
                 ${CLEARROUTE_TEST_SCRATCH}/bad_input)
clearroute_add_gtest(test_tile_stream runtime/test_tile_stream.cpp LIBS clearroute::runtime clearroute_bake_core)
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
target_link_libraries(bench_drive_render PRIVATE clearroute_render benchmark::benchmark)
target_compile_definitions(bench_drive_render PRIVATE CLEARROUTE_TEST_SCRATCH="${CLEARROUTE_TEST_SCRATCH}")
clearroute_set_warnings(bench_drive_render)

# --- variational panorama solver (Degener & Klein 2009; panorama.h) ---
clearroute_add_gtest(test_panorama runtime/test_panorama.cpp LIBS clearroute_panorama clearroute_render)
add_executable(bench_panorama bench/bench_panorama.cpp)
target_link_libraries(bench_panorama PRIVATE clearroute_panorama benchmark::benchmark)
clearroute_set_warnings(bench_panorama)

# --- 2D landmark arrangement (arrange.h, Takahashi et al. 2006, Sec. 5) ---
clearroute_add_gtest(test_arrange runtime/test_arrange.cpp LIBS clearroute_deform)
add_executable(bench_arrange bench/bench_arrange.cpp)
target_link_libraries(bench_arrange PRIVATE clearroute_deform benchmark::benchmark)
clearroute_set_warnings(bench_arrange)

# --- clearroute-panorama (issue 6, bake/panorama): feature map, region, the tool end to end ---
clearroute_add_gtest(test_panorama_features bake/test_panorama_features.cpp LIBS clearroute_panorama_core)
clearroute_add_gtest(test_panorama_tool bake/test_panorama_tool.cpp LIBS clearroute_panorama_core)
# clearroute-panorama on Andorra: the Grandvalira viewpoint's acceptance (>= 20 % hidden before,
# >= 95 % visible after), the --dem path, and bad input (tests/cli/panorama_test.py).
add_test(NAME andorra_panorama
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/panorama_test.py $<TARGET_FILE:clearroute-panorama>
                 ${ANDORRA_OUT} ${ANDORRA_PBF} ${ANDORRA_DEM} ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs
                 ${CLEARROUTE_TEST_SCRATCH}/panorama)
set_tests_properties(andorra_panorama PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77)

# --- the shared libosmium way reader (read_roads.h: readOsmWays, used by roads and the panorama) ---
clearroute_add_gtest(test_read_osm_ways bake/test_read_osm_ways.cpp LIBS clearroute_bake_core)

# --- the occlusion-free deformation (deform.h, landmark_selection.h) ---
clearroute_add_gtest(test_deform runtime/test_deform.cpp LIBS clearroute_deform clearroute_render)

# --- clearroute-drive's variational frames (issue 6: drive_variational.h) and the tile stitching (terrain_grid.h) ---
clearroute_add_gtest(test_drive_variational runtime/test_drive_variational.cpp LIBS clearroute_drive_core)
# clearroute-drive --mode both on Andorra: per-view metrics, GLB snapshots, and the acceptance of the
# occlusion-free view on routes 1, 3 and 4 (tests/cli/deform_test.py).
add_test(NAME andorra_nonperspective
         COMMAND ${_needs_andorra} ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/deform_test.py $<TARGET_FILE:clearroute-drive>
                 ${ANDORRA_OUT} ${ANDORRA_ROUTES} ${CLEARROUTE_TEST_SCRATCH}/nonperspective ${NODE_EXECUTABLE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/js/validate_gltf.mjs)
set_tests_properties(andorra_nonperspective PROPERTIES FIXTURES_REQUIRED andorra LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT 3000)
# The same acceptance on the synthetic demo region's pass road, as scripts/demo drives it.
add_test(NAME synthetic_nonperspective
         COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/cli/synthetic_test.py $<TARGET_FILE:clearroute-synth>
                 $<TARGET_FILE:clearroute-bake> $<TARGET_FILE:clearroute-drive> ${CLEARROUTE_TEST_SCRATCH}/synthetic)
set_tests_properties(synthetic_nonperspective PROPERTIES TIMEOUT 1200)
