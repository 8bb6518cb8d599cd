// The files of runtime/shaders/ as strings, generated at build time by cmake/EmbedShaders.cmake
// (runtime/CMakeLists.txt lists them), so the embedded shaders never drift from the files.
#pragma once

namespace clearroute::detail {

extern const char kDeformGlsl[];   // deform.glsl: the deformation's uniforms and function
extern const char kTerrainVert[];  // terrain.vert
extern const char kTerrainFrag[];  // terrain.frag
extern const char kLineVert[];     // line.vert
extern const char kLineFrag[];     // line.frag
extern const char kCarVert[];      // car.vert
extern const char kSolidFrag[];    // solid.frag

}  // namespace clearroute::detail
