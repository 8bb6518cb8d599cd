#include "command_line.h"

#include <curl/curl.h>
#include <draco/core/draco_version.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace clearroute::cli {
namespace {

std::string_view withoutDashes(std::string_view s) {
  while (!s.empty() && s.front() == '-') s.remove_prefix(1);
  return s;
}

/// "a", "a and b", "a, b and c".
std::string joinAnd(const std::vector<std::string>& items) {
  std::string out;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (k > 0) out += k + 1 == items.size() ? " and " : ", ";
    out += items[k];
  }
  return out;
}

/// Looks like an option rather than a value: "--x", "-x" (not "-5" or "-.5").
bool looksLikeOption(const std::string& s) {
  if (s.size() < 2 || s[0] != '-') return false;
  const unsigned char c = static_cast<unsigned char>(s[1]);
  return c == '-' || std::isalpha(c) != 0;
}

/// Every option name of `app` and of all its subcommands: "--name" and "-n".
void collectOptionNames(const CLI::App& app, std::vector<std::string>& names) {
  for (const CLI::Option* opt : app.get_options()) {
    for (const std::string& l : opt->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : opt->get_snames()) names.push_back("-" + s);
  }
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) collectOptionNames(*sub, names);
}

/// The message for CLI11's "arguments were not expected": the unknown options with the closest
/// known ones, or else the stray positional arguments (with the closest subcommand).
std::string extrasMessage(const CLI::App& app) {
  const std::vector<std::string> rest = app.remaining(true);
  std::vector<std::string> options, positionals;
  for (const std::string& r : rest) (looksLikeOption(r) ? options : positionals).push_back(r);
  if (!options.empty()) {
    std::vector<std::string> known;
    collectOptionNames(app, known);
    return unknownOptionsMessage(options, known);
  }
  std::vector<std::string> subcommands;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    subcommands.push_back(sub->get_name());
  std::string message = (positionals.size() == 1 ? "unexpected argument '" : "unexpected arguments '");
  for (std::size_t k = 0; k < positionals.size(); ++k) message += (k > 0 ? "' '" : "") + positionals[k];
  message += "'";
  if (!positionals.empty()) {
    const std::string near = closestMatch(positionals.front(), subcommands);
    if (!near.empty()) message += "; did you mean " + near + "?";
  }
  return message;
}

}  // namespace

std::string projectVersion() {
  return CLEARROUTE_VERSION;
}

LibraryVersions runtimeLibraryVersions() {
  const curl_version_info_data* curl = curl_version_info(CURLVERSION_NOW);
  return {{"Draco", draco::kDracoVersion},
          {"libcurl", curl != nullptr && curl->version != nullptr ? curl->version : "unknown"},
          {"CLI11", CLI11_VERSION}};
}

std::string versionText(std::string_view tool, const LibraryVersions& libraries) {
  std::string text = std::string(tool) + " " + projectVersion();
  for (const LibraryVersion& l : libraries) text += "\n  " + l.name + " " + l.version;
  return text;
}

std::size_t editDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  // d[i][j]: distance between the first i characters of a and the first j of b.
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::string closestMatch(std::string_view word, const std::vector<std::string>& candidates) {
  const std::string_view w = withoutDashes(word);
  const std::size_t limit = w.size() <= 4 ? 1 : w.size() <= 8 ? 2 : 3;
  std::string best;
  std::size_t bestDistance = limit + 1;
  for (const std::string& c : candidates) {
    const std::size_t d = editDistance(w, withoutDashes(c));
    if (d < bestDistance) {
      bestDistance = d;
      best = c;
    }
  }
  if (!best.empty() || w.size() < 3) return best;
  std::vector<std::string> prefixed;
  for (const std::string& c : candidates)
    if (withoutDashes(c).substr(0, w.size()) == w && std::find(prefixed.begin(), prefixed.end(), c) == prefixed.end())
      prefixed.push_back(c);
  return prefixed.size() == 1 ? prefixed.front() : std::string();
}

std::string unknownOptionsMessage(const std::vector<std::string>& unknown, const std::vector<std::string>& known) {
  auto name = [](const std::string& given) { return given.substr(0, given.find('=')); };
  if (unknown.size() == 1) {
    const std::string given = name(unknown.front()), near = closestMatch(given, known);
    return "unknown option " + given + (near.empty() ? "" : "; did you mean " + near + "?");
  }
  std::vector<std::string> parts;
  for (const std::string& u : unknown) {
    const std::string given = name(u), near = closestMatch(given, known);
    parts.push_back(given + (near.empty() ? "" : " (did you mean " + near + "?)"));
  }
  return "unknown options " + joinAnd(parts);
}

std::string missingOptionsMessage(const std::vector<std::string>& missing) {
  return std::string(missing.size() == 1 ? "missing required option " : "missing required options ") + joinAnd(missing);
}

std::string chooseValue(std::string_view option, std::string_view value, const std::vector<std::string>& valid,
                        const std::vector<ValueAlias>& aliases) {
  for (const std::string& v : valid)
    if (v == value) return v;
  for (const auto& [alias, canonical] : aliases)
    if (alias == value) return canonical;
  std::vector<std::string> names = valid;
  for (const auto& a : aliases) names.push_back(a.first);
  const std::string near = closestMatch(value, names);
  std::string message = std::string(option) + ": unknown value '" + std::string(value) + "'";
  if (!near.empty()) message += " (did you mean '" + near + "'?)";
  message += "; valid values: ";
  for (std::size_t k = 0; k < valid.size(); ++k) message += (k > 0 ? ", " : "") + valid[k];
  throw UsageError(message);
}

std::vector<std::string> splitList(std::string_view text, char separator) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = std::min(text.find(separator, at), text.size());
    if (end > at) out.emplace_back(text.substr(at, end - at));
    at = end + 1;
  }
  return out;
}

void addVersionFlag(CLI::App& app, LibraryVersions libraries) {
  const std::string tool = app.get_name();
  app.set_version_flag(
      "--version", [tool, libraries]() { return versionText(tool, libraries); },
      "print the version of this tool and of its main libraries, and exit");
}

bool given(const CLI::App& app, const std::string& option) {
  const CLI::Option* opt = app.get_option_no_throw(option);
  return opt != nullptr && opt->count() > 0;
}

void requireOptions(const CLI::App& app, const std::vector<std::string>& options) {
  std::vector<std::string> missing;
  for (const std::string& o : options)
    if (!given(app, o)) missing.push_back(o);
  if (!missing.empty()) throw UsageError(missingOptionsMessage(missing));
}

std::optional<int> parse(CLI::App& app, int argc, const char* const* argv, const std::function<void()>& check) {
  auto usage = [&app](const std::string& message) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), message.c_str());
    return exitStatus(ExitCode::Usage);
  };
  try {
    app.parse(argc, argv);
    if (check) check();
    return std::nullopt;
  } catch (const CLI::Success& e) {  // --help, --help-all, --version: CLI11 prints them on stdout
    app.exit(e);
    return exitStatus(ExitCode::Ok);
  } catch (const CLI::ExtrasError&) {
    return usage(extrasMessage(app));
  } catch (const CLI::ParseError& e) {
    return usage(e.what());
  } catch (const UsageError& e) {
    return usage(e.what());
  }
}

}  // namespace clearroute::cli
