// Command-line conventions shared by every clearroute tool (clearroute-bake, -synth, -panorama,
// -drive), on top of CLI11:
//   --version      the project version (CMake project(VERSION)) and the versions of the main
//                  libraries the tool links, one per line, on stdout; exit 0.
//   --help         CLI11's help on stdout; exit 0.
//   bad arguments  one line on stderr, "TOOL: error: ...", exit 2 (ExitCode::Usage):
//                  "unknown option --dme; did you mean --dem?" (the closest known option by edit
//                  distance), "missing required options --dem and --out" (every missing option at
//                  once), "--mode: unknown value 'x'; valid values: a, b" (every valid value).
// Tools declare options with CLI11 as usual but never mark them required(): they call
// requireOptions() in the check passed to parse(), so that every missing option is named at once.
//
// Errors: the parsing helpers throw UsageError; parse() catches it and CLI11's errors and prints
// them. Thread-safety: plain functions of their arguments; CLI::App itself is not thread-safe.
#pragma once

#include "exit_codes.h"
#include "library_version.h"

#include <CLI/CLI.hpp>

#include <cstddef>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace clearroute::cli {

/// The project's version, from CMake's project(VERSION), e.g. "0.1.0".
std::string projectVersion();

/// The libraries every tool links through the runtime library: Draco, libcurl (its run-time
/// version), CLI11.
LibraryVersions runtimeLibraryVersions();

/// "TOOL VERSION", then a line "  NAME VERSION" per library (no newline at the end).
std::string versionText(std::string_view tool, const LibraryVersions& libraries);

/// The optimal-string-alignment edit distance (insertions, deletions, substitutions and swaps of
/// two neighbouring characters each cost 1). Pure.
std::size_t editDistance(std::string_view a, std::string_view b);

/// The candidate closest to `word`, or "" when none is close: within an edit distance of 1 for
/// words up to 4 characters, 2 up to 8, 3 beyond (leading dashes ignored), else the one candidate
/// `word` is a prefix of (at least 3 characters). Ties go to the earlier candidate. Pure.
std::string closestMatch(std::string_view word, const std::vector<std::string>& candidates);

/// A mistake on the command line: its message is the one line the tool prints; exit 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// "unknown option --dme; did you mean --dem?" (without the suggestion when none is close);
/// several: "unknown options --dme (did you mean --dem?) and --x". Pure.
std::string unknownOptionsMessage(const std::vector<std::string>& unknown, const std::vector<std::string>& known);

/// "missing required option --out" / "missing required options --dem and --out" /
/// "missing required options --tiles, --out and --from/--to or --from-node/--to-node". Pure.
std::string missingOptionsMessage(const std::vector<std::string>& missing);

/// An alias of a valid value: {alias, canonical value}.
using ValueAlias = std::pair<std::string, std::string>;

/// `value` if it is one of `valid`, the canonical value if it is an alias; otherwise throws
/// UsageError("OPTION: unknown value 'VALUE' (did you mean 'X'?); valid values: A, B, C").
std::string chooseValue(std::string_view option, std::string_view value, const std::vector<std::string>& valid,
                        const std::vector<ValueAlias>& aliases = {});

/// "a,b,,c" -> {"a", "b", "c"} (empty items dropped). Pure.
std::vector<std::string> splitList(std::string_view text, char separator = ',');

// --- CLI11 glue -------------------------------------------------------------------------------

/// Adds --version: prints versionText(app.get_name(), libraries) on stdout and exits 0.
void addVersionFlag(CLI::App& app, LibraryVersions libraries);

/// Whether `option` ("--dem") was given on the command line (of `app` or its subcommands).
bool given(const CLI::App& app, const std::string& option);

/// Throws UsageError naming every one of `options` ("--dem", ...) that was not given.
void requireOptions(const CLI::App& app, const std::vector<std::string>& options);

/// Parses argv, then runs `check` (which may throw UsageError, or CLI::ParseError). Returns
/// nullopt when the tool should go on, else the exit status it should return at once: 0 after
/// --help or --version (printed on stdout), 2 after any command-line mistake (one line on stderr,
/// "NAME: error: MESSAGE", with NAME = app.get_name()).
std::optional<int> parse(CLI::App& app, int argc, const char* const* argv, const std::function<void()>& check = {});

}  // namespace clearroute::cli
