// The meshopt codec: glTF vertex and index data compressed with EXT_meshopt_compression
// (meshoptimizer's attribute, triangle and index-sequence codecs) on KHR_mesh_quantization
// layouts. Plain arrays in, glTF bufferViews and accessors out (through a GltfAppender), so any
// writer of glTF geometry can use it; encode_tile uses it for `--codec meshopt` tiles
// (schemas/tile-format.md, "Codecs"; the measurements behind the choices: docs/design/codec.md).
//
// Every compressed view follows the EXT_meshopt_compression spec: the parent bufferView lies in a
// fallback buffer that holds no data (GltfAppender::kFallbackBuffer, declared by
// finishMeshoptDocument with "fallback": true, so the extension is required), the compressed
// bytes lie in buffer 0, byteStride is a multiple of 4 for attributes and 2 or 4 for indices,
// and the parent's byteLength is byteStride times count. Every stream is decoded again right
// after encoding and compared with its input, so a tile is never written with a stream that does
// not give its data back.
//
// Errors: BakeError (ExitCode::Internal, stage "encode_meshopt") when data does not fit the
// layout (positions off the lattice or beyond 2^23 steps) or a stream does not round-trip.
// Thread-safe: the one process-wide meshoptimizer setting it needs (index codec version 1) is
// set once, before the first index stream.
#pragma once

#include "gltf_appender.h"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace clearroute::bake {

enum class MeshoptMode { Attributes, Triangles, Indices };
enum class MeshoptFilter { None, Octahedral, Exponential };

/// One compressed bufferView: `count` elements of `stride` bytes from `data`, coded in `mode`
/// (the data already filtered as `filter` expects); target 0: none. Returns the bufferView index.
int appendMeshoptView(GltfAppender& out, std::span<const std::uint8_t> data, std::size_t count, std::size_t stride,
                      MeshoptMode mode, MeshoptFilter filter, int target, const std::string& context);

/// POSITION: a FLOAT VEC3 accessor (with min/max) whose values are exactly the given floats,
/// which must be multiples of `stepM` (a power of two) below 2^23 steps in magnitude: stored
/// through the EXPONENTIAL filter with the one exponent log2(stepM) and the lattice index as
/// mantissa, so decoding gives the same floats to the bit (border vertices of neighbouring tiles
/// stay identical) at 12 bytes per vertex before compression.
int appendLatticePositions(GltfAppender& out, std::span<const float> xyz, double stepM, const std::string& context);

/// NORMAL: unit vectors through the OCTAHEDRAL filter with `bits` bits per octahedral
/// coordinate (4..16): a VEC3 BYTE normalised accessor of stride 4 for bits <= 8, SHORT normalised
/// of stride 8 above. The accessor decodes to the vectors within the filter's precision.
int appendOctahedralNormals(GltfAppender& out, std::span<const float> xyz, int bits, const std::string& context);

/// Any vertex attribute as it is (mode ATTRIBUTES, no filter): `count` elements of `stride` bytes
/// (a multiple of 4, the element's size) for an accessor of `componentType` and `type`.
int appendAttribute(GltfAppender& out, std::span<const std::uint8_t> data, std::size_t count, std::size_t stride,
                    int componentType, const char* type, bool normalized, const std::string& context);

/// TEXCOORD_0: UNSIGNED_SHORT normalised VEC2 values as they are (u16 = round(u * 65535)).
int appendTexcoords(GltfAppender& out, std::span<const std::uint16_t> uv, const std::string& context);

/// Triangle-list indices (mode TRIANGLES): UNSIGNED_SHORT when every index fits, UNSIGNED_INT
/// otherwise; order kept. `vertexCount` bounds the indices (checked).
int appendTriangles(GltfAppender& out, std::span<const std::uint32_t> indices, std::size_t vertexCount,
                    const std::string& context);

/// Any other index list (mode INDICES), UNSIGNED_INT: the indices of LINES primitives (target
/// ELEMENT_ARRAY_BUFFER), CESIUM_tile_edges (target 0: none).
int appendIndexSequence(GltfAppender& out, std::span<const std::uint32_t> indices, int target, const std::string& context);

/// Declares what the views above need: buffer 1 as the fallback buffer (no data, marked
/// "fallback"), EXT_meshopt_compression and KHR_mesh_quantization in extensionsUsed and
/// extensionsRequired. Call once, after the last view; `doc["buffers"]` must hold buffer 0.
void finishMeshoptDocument(nlohmann::json& doc, const GltfAppender& out);

}  // namespace clearroute::bake
