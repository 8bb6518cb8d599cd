// The shared command-line helper (cli/command_line.h): edit distances and suggestions with known
// answers, the messages' exact words, value choice with aliases, and parse() on real CLI11 apps
// (exit statuses, --version text, every missing option at once).
#include "command_line.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace clearroute::cli;

TEST(EditDistance, CountsInsertionsDeletionsSubstitutionsAndSwaps) {
  EXPECT_EQ(editDistance("", ""), 0u);
  EXPECT_EQ(editDistance("dem", "dem"), 0u);
  EXPECT_EQ(editDistance("dme", "dem"), 1u);             // one swap of neighbours
  EXPECT_EQ(editDistance("secondry", "secondary"), 1u);  // one insertion
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);      // the classic: 2 substitutions, 1 insertion
  EXPECT_EQ(editDistance("abc", ""), 3u);
  EXPECT_EQ(editDistance("ca", "abc"), 3u);  // optimal string alignment (not Damerau's 2)
}

TEST(ClosestMatch, SuggestsOnlyWhatIsClose) {
  const std::vector<std::string> options{"--dem", "--out", "--roads", "--road-classes", "--view-directions"};
  EXPECT_EQ(closestMatch("--dme", options), "--dem");
  EXPECT_EQ(closestMatch("--otu", options), "--out");
  EXPECT_EQ(closestMatch("--raods", options), "--roads");
  EXPECT_EQ(closestMatch("--view", options), "--view-directions");  // the one option it is a prefix of
  EXPECT_EQ(closestMatch("--road", options), "--roads");            // distance 1 wins over the prefix rule
  EXPECT_EQ(closestMatch("--xyzzy", options), "");
  EXPECT_EQ(closestMatch("--ro", options), "");  // too short to guess
  EXPECT_EQ(closestMatch("secondry", {"primary", "secondary", "tertiary"}), "secondary");
}

TEST(Messages, UseTheDocumentedWords) {
  EXPECT_EQ(unknownOptionsMessage({"--dme"}, {"--dem", "--out"}), "unknown option --dme; did you mean --dem?");
  EXPECT_EQ(unknownOptionsMessage({"--dme=a.hgt"}, {"--dem"}), "unknown option --dme; did you mean --dem?");
  EXPECT_EQ(unknownOptionsMessage({"--xyzzy"}, {"--dem"}), "unknown option --xyzzy");
  EXPECT_EQ(unknownOptionsMessage({"--dme", "--xyzzy"}, {"--dem"}),
            "unknown options --dme (did you mean --dem?) and --xyzzy");
  EXPECT_EQ(missingOptionsMessage({"--out"}), "missing required option --out");
  EXPECT_EQ(missingOptionsMessage({"--dem", "--out"}), "missing required options --dem and --out");
  EXPECT_EQ(missingOptionsMessage({"--a", "--b", "--c"}), "missing required options --a, --b and --c");
  EXPECT_EQ(splitList("a,b,,c,"), (std::vector<std::string>{"a", "b", "c"}));
}

TEST(ChooseValue, AcceptsValidValuesAndAliasesAndListsTheValidOnes) {
  const std::vector<std::string> modes{"perspective", "occlusion-free", "both"};
  EXPECT_EQ(chooseValue("--mode", "both", modes), "both");
  EXPECT_EQ(chooseValue("--mode", "nonperspective", modes, {{"nonperspective", "occlusion-free"}}), "occlusion-free");
  try {
    chooseValue("--mode", "perspectiv", modes);
    FAIL() << "no UsageError";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(),
                 "--mode: unknown value 'perspectiv' (did you mean 'perspective'?); valid values: "
                 "perspective, occlusion-free, both");
  }
}

namespace {

struct Tool {
  CLI::App app{"a test tool", "test-tool"};
  std::string dem, out;
  int parse(std::vector<const char*> args) {
    args.insert(args.begin(), "test-tool");
    const auto exit = clearroute::cli::parse(app, static_cast<int>(args.size()), args.data(), [this] {
      requireOptions(app, {"--dem", "--out"});
    });
    return exit ? *exit : -1;
  }
  Tool() {
    addVersionFlag(app, {{"LibA", "1.2.3"}});
    app.add_option("--dem", dem);
    app.add_option("--out", out);
  }
};

}  // namespace

TEST(Parse, ExitStatusesFollowTheTable) {
  EXPECT_EQ(Tool().parse({"--dem", "a", "--out", "b"}), -1);  // go on
  EXPECT_EQ(Tool().parse({"--version"}), 0);                  // even without the required options
  EXPECT_EQ(Tool().parse({"--help"}), 0);
  EXPECT_EQ(Tool().parse({}), exitStatus(ExitCode::Usage));
  EXPECT_EQ(Tool().parse({"--dme", "a", "--out", "b"}), exitStatus(ExitCode::Usage));
  EXPECT_EQ(Tool().parse({"--dem"}), exitStatus(ExitCode::Usage));  // a value missing
  EXPECT_EQ(versionText("test-tool", {{"LibA", "1.2.3"}, {"LibB", "4"}}),
            "test-tool " + projectVersion() + "\n  LibA 1.2.3\n  LibB 4");
}
