// libFuzzer harness: the tile reader (decodeTile, tile.h) on arbitrary bytes, without and with a
// bounding box, and the checks against a tileset entry (decodeTilesetTile).
//
// The custom mutator keeps the GLB container and its JSON valid most of the time, so that
// mutations reach Draco and the accessors instead of dying at the GLB header: it mutates, in
// place, the bytes of one bufferView (the Draco bitstream half of the time), or the JSON text, and
// re-frames the GLB. Inputs that are not a GLB get libFuzzer's own mutations.
#include <clearroute/glb.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace {

// A box around the frame origin as large as the tileset reader allows: decoding with a box
// exercises the bounds checks without refusing every real tile.
constexpr clearroute::TileBox kLargeBox = {0, 0, 0, 1e5, 0, 0, 0, 1e5, 0, 0, 0, 1e4};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // One decode per input (the decoder dominates the time): odd sizes without a box, even sizes
  // through the tileset entry's checks (size, SHA-256, box, address, bake_id).
  const std::span<const std::uint8_t> bytes(data, size);
  clearroute::Result<clearroute::TileMesh> tile;
  if (size % 2 == 1) {
    tile = clearroute::decodeTile(bytes);
  } else {
    clearroute::TilesetTile entry;
    entry.box = entry.localBox = kLargeBox;  // in ECEF: format 4 tiles of the seeds are refused by it
    entry.transform = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    entry.bytes = size;
    tile = clearroute::decodeTilesetTile(bytes, entry, "");
  }
  if (tile.ok()) {
    (void)clearroute::tileByteSize(*tile.value);
    for (const std::uint32_t i : tile.value->indices)
      if (i >= tile.value->vertexCount()) __builtin_trap();  // the reader's guarantee
  }
  return 0;
}

#ifdef CLEARROUTE_LIBFUZZER
extern "C" std::size_t LLVMFuzzerMutate(std::uint8_t* data, std::size_t size, std::size_t maxSize);

namespace {

// One bufferView's place in the binary chunk.
struct ViewRange {
  std::uint64_t offset = 0, length = 0;
};

// The bufferViews of a GLB's JSON text. libFuzzer mutates an input several times in a row, and a
// mutation of the binary chunk leaves the JSON as it was, so the last text's views are kept: the
// JSON is parsed again only when it changed (parsing it was 40 % of the mutator's time).
const std::vector<ViewRange>& bufferViews(std::string_view text) {
  static std::string lastText;
  static std::vector<ViewRange> lastViews;
  if (text == lastText && !lastText.empty()) return lastViews;
  lastText.assign(text);
  lastViews.clear();
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("bufferViews") || !doc["bufferViews"].is_array())
    return lastViews;
  for (const auto& v : doc["bufferViews"]) {
    // Only unsigned integers: get<uint64_t>() of a mutated 2.9e59 is undefined behaviour (UBSan
    // found it here in the mutator; the readers check the same way through json_read.h).
    auto field = [&](const char* key) -> std::uint64_t {
      return v.is_object() && v.contains(key) && v[key].is_number_unsigned() ? v[key].get<std::uint64_t>() : 0;
    };
    lastViews.push_back({field("byteOffset"), field("byteLength")});
  }
  return lastViews;
}

}  // namespace

extern "C" std::size_t LLVMFuzzerCustomMutator(std::uint8_t* data, std::size_t size, std::size_t maxSize,
                                               unsigned int seed) {
  const auto glb = clearroute::parseGlb(std::span<const std::uint8_t>(data, size));
  std::minstd_rand rng(seed);
  if (!glb.ok() || rng() % 16 == 0) return LLVMFuzzerMutate(data, size, maxSize);
  std::string text(glb.value->json);
  std::vector<std::uint8_t> bin(glb.value->bin.begin(), glb.value->bin.end());
  const unsigned choice = rng() % 8;
  const std::vector<ViewRange> none;
  const std::vector<ViewRange>& views = choice < 2 ? none : bufferViews(text);
  if (views.empty()) {
    // The JSON text (numbers, keys, structure), within a little room to grow.
    const std::size_t room = text.size() + 64;
    text.resize(room);
    const std::size_t n = LLVMFuzzerMutate(reinterpret_cast<std::uint8_t*>(text.data()), room - 64, room);
    text.resize(n);
  } else {
    // One bufferView's bytes, in place: the Draco bitstream (view 0) half of the time.
    const ViewRange v = views[choice < 5 ? 0 : rng() % views.size()];
    if (v.offset > bin.size() || v.length > bin.size() - v.offset || v.length == 0)
      return LLVMFuzzerMutate(data, size, maxSize);
    std::uint8_t* region = bin.data() + v.offset;
    std::vector<std::uint8_t> scratch(region, region + v.length);
    const std::size_t n = LLVMFuzzerMutate(scratch.data(), scratch.size(), scratch.size());
    std::memcpy(region, scratch.data(), n);  // a shrink leaves the old tail: same layout
  }
  const auto out = clearroute::composeGlb(text, bin);
  if (out.size() > maxSize) return LLVMFuzzerMutate(data, size, maxSize);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}
#endif
