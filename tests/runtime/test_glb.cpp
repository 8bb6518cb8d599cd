// GLB container: exact round trip, padding, and every malformed-length case reported.
#include <clearroute/glb.h>

#include <gtest/gtest.h>

#include <string>

using namespace clearroute;

TEST(Glb, RoundTripPadsChunksToFourBytes) {
  const std::string json = R"({"asset":{"version":"2.0"}})";  // 27 bytes: padded to 28
  const std::vector<std::uint8_t> bin = {1, 2, 3, 4, 5};         // padded to 8
  const auto glb = composeGlb(json, bin);
  EXPECT_EQ(glb.size(), 12u + 8 + 28 + 8 + 8);
  const auto parsed = parseGlb(glb);
  ASSERT_TRUE(parsed.ok()) << parsed.errors.joinedErrors();
  EXPECT_EQ(parsed.value->json.substr(0, json.size()), json);
  EXPECT_EQ(parsed.value->json.size(), 28u);
  ASSERT_EQ(parsed.value->bin.size(), 8u);
  EXPECT_EQ(parsed.value->bin[4], 5);
  EXPECT_EQ(parsed.value->bin[5], 0);
}

TEST(Glb, NoBinaryChunk) {
  const auto glb = composeGlb("{}", {});
  const auto parsed = parseGlb(glb);
  ASSERT_TRUE(parsed.ok());
  EXPECT_TRUE(parsed.value->bin.empty());
}

TEST(Glb, RejectsTruncationAtEveryLength) {
  const std::vector<std::uint8_t> bin(100, 7);
  const auto glb = composeGlb(R"({"a":1})", bin);
  for (std::size_t n = 0; n < glb.size(); ++n) {
    const auto parsed = parseGlb(std::span(glb.data(), n));
    EXPECT_FALSE(parsed.ok()) << "accepted a GLB truncated to " << n << " bytes";
    EXPECT_TRUE(parsed.errors.hasErrors());
  }
}

TEST(Glb, RejectsBadMagicAndVersion) {
  auto glb = composeGlb("{}", {});
  glb[0] = 'x';
  EXPECT_FALSE(parseGlb(glb).ok());
  glb = composeGlb("{}", {});
  glb[4] = 1;
  EXPECT_FALSE(parseGlb(glb).ok());
}

TEST(Glb, RejectsChunkLengthPastEnd) {
  auto glb = composeGlb("{}", std::vector<std::uint8_t>(16, 1));
  glb[12] = 0xff;  // JSON chunk length far beyond the file
  EXPECT_FALSE(parseGlb(glb).ok());
}
