// A seeded random-mutation fuzzer over the config and study parsers, run for a bounded time.
//
// The corpus is the project's own valid files (the default config as `--print-config` writes it,
// experiments/configs/*.toml, experiments/study-files/*.toml). Each mutant is fed to the parser
// the CLI uses; the only good outcomes are "accepted" (and then Validate passes or throws
// ConfigError, and the TOML round trip is exact) or "rejected as bad input" (ConfigError or
// std::invalid_argument: exit 2 with a message). Any other exception, or a crash under the
// sanitizer build (scripts/sanitize.sh), is a defect. Inputs that once found a defect are kept in
// tests/fuzz-regressions/ and replayed first.
//
// Same seed, same mutants: a failure prints the seed, the mutant's index and the text, so it can
// be replayed and then added to tests/fuzz-regressions/.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/sweep/sweep.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = TUNEBENCH_SOURCE_DIR;
constexpr std::uint64_t kFuzzSeed = 0xF022'5EEDULL;
// Bounded: the whole test stays within a few seconds (mutants, or wall time, whichever first).
constexpr int kMaxConfigMutants = 4000;
constexpr int kMaxStudyMutants = 600;
constexpr double kMaxSecondsPerCorpus = 8.0;

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Files(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".toml") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Values that stress conversions, ranges and types.
const std::vector<std::string> kNastyValues = {
    "0", "-1", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "9223372036854775807",
    "-9223372036854775808", "4294967296", "2147483648", "1e9", "1e7", "0.0", "\"\"", "\"x\"",
    "\"../../etc\"", "[]", "[1]", "[[]]", "[1e308, -1e308]", "[\"a\", \"a\"]", "{}", "true",
    "1979-05-27", "\"\\u0000\"", "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"};

// One random edit of TOML text: line-level (drop, duplicate, swap, new table header, value
// replaced by a nasty one) or byte-level (flip, insert, delete, truncate).
std::string Mutate(const std::string& text, std::mt19937_64& rng) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  if (lines.empty()) lines.push_back("");
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const int edits = 1 + static_cast<int>(pick(3));
  for (int k = 0; k < edits; ++k) {
    std::size_t i = pick(lines.size());
    switch (pick(8)) {
      case 0: lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(i)); break;
      case 1: lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), lines[pick(lines.size())]); break;
      case 2: std::swap(lines[i], lines[pick(lines.size())]); break;
      case 3: {
        static const std::vector<std::string> headers = {"[axes]", "[[axes]]", "[config]", "[tuner]",
                                                         "[tuner.gains]", "[x]", "[[tuner]]", "[scenario.x]"};
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), headers[pick(headers.size())]);
        break;
      }
      default: {
        const std::size_t eq = lines[i].find('=');
        if (eq != std::string::npos) {
          lines[i] = lines[i].substr(0, eq + 1) + " " + kNastyValues[pick(kNastyValues.size())];
        } else if (!lines[i].empty()) {
          std::string& l = lines[i];
          const std::size_t at = pick(l.size());
          switch (pick(3)) {
            case 0: l[at] = static_cast<char>(pick(256)); break;
            case 1: l.insert(at, 1, "=[]{}\"'#.,\\\n"[pick(12)]); break;
            default: l.erase(at, 1 + pick(l.size() - at)); break;
          }
        }
      }
    }
    if (lines.empty()) lines.push_back("");
  }
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  if (pick(20) == 0) out.resize(pick(out.size() + 1));  // a truncated file
  return out;
}

// Runs the parser the way the CLI does; returns "" for a good outcome, else what went wrong.
std::string ConfigOutcome(const std::string& text) {
  Config c;
  try {
    c = ParseConfig(text, "fuzz.toml");
  } catch (const ConfigError&) {
    return "";
  } catch (const std::invalid_argument&) {
    return "";
  } catch (const std::exception& e) {
    return std::string("ParseConfig threw a non-input error: ") + e.what();
  }
  try {
    Validate(c);
    CheckSetup(c);
  } catch (const ConfigError&) {
    return "";
  } catch (const std::invalid_argument&) {
    return "";
  } catch (const std::exception& e) {
    return std::string("Validate/CheckSetup threw a non-input error: ") + e.what();
  }
  try {  // what is accepted writes back to the same values
    if (CanonicalValues(ParseConfig(ToToml(c), "round trip")) != CanonicalValues(c)) {
      return "ToToml → ParseConfig does not reproduce the accepted config";
    }
  } catch (const std::exception& e) {
    return std::string("ToToml of an accepted config does not parse: ") + e.what();
  }
  return "";
}

std::string StudyOutcome(const fs::path& file) {
  try {
    LoadStudy(file.string());
  } catch (const ConfigError&) {
  } catch (const std::invalid_argument&) {
  } catch (const std::exception& e) {
    return std::string("LoadStudy threw a non-input error: ") + e.what();
  }
  return "";
}

TEST(FuzzParsers, RegressionInputsGiveGoodOutcomes) {
  const fs::path dir = kSource / "tests" / "fuzz-regressions";
  int n = 0;
  for (const std::string& f : Files(dir)) {
    const std::string text = ReadText(f);
    const bool study = fs::path(f).filename().string().rfind("study_", 0) == 0;
    EXPECT_EQ(study ? StudyOutcome(f) : ConfigOutcome(text), "") << f;
    ++n;
  }
  EXPECT_GT(n, 0) << "no regression inputs in " << dir;
}

TEST(FuzzParsers, ConfigMutantsAreAcceptedOrRejectedCleanly) {
  std::vector<std::string> corpus = {ToToml(Config{})};
  for (const std::string& f : Files(kSource / "experiments" / "configs")) corpus.push_back(ReadText(f));
  std::mt19937_64 rng(kFuzzSeed);
  const auto start = std::chrono::steady_clock::now();
  int run = 0, accepted = 0;
  for (; run < kMaxConfigMutants; ++run) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > kMaxSecondsPerCorpus) break;
    const std::string mutant = Mutate(corpus[static_cast<std::size_t>(run) % corpus.size()], rng);
    const std::string bad = ConfigOutcome(mutant);
    ASSERT_EQ(bad, "") << "seed " << kFuzzSeed << ", mutant " << run << ":\n" << mutant;
    try {
      Validate(ParseConfig(mutant, "fuzz.toml"));
      ++accepted;
    } catch (const std::exception&) {
    }
  }
  // The mutator must exercise both sides: many rejections and some accepted configs.
  EXPECT_GT(run, 200);
  EXPECT_GT(accepted, run / 50) << "the mutants almost never parse: the fuzzer tests little";
  EXPECT_LT(accepted, run) << "no mutant was rejected";
  std::cout << "[ fuzz ] " << run << " config mutants, " << accepted << " accepted\n";
}

TEST(FuzzParsers, StudyMutantsAreAcceptedOrRejectedCleanly) {
  const fs::path tmp = fs::temp_directory_path() / ("tunebench_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  std::vector<std::string> corpus;
  for (const std::string& f : Files(kSource / "experiments" / "study-files")) corpus.push_back(ReadText(f));
  ASSERT_FALSE(corpus.empty());
  std::mt19937_64 rng(kFuzzSeed + 1);
  const auto start = std::chrono::steady_clock::now();
  int run = 0;
  for (; run < kMaxStudyMutants; ++run) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > kMaxSecondsPerCorpus) break;
    const std::string mutant = Mutate(corpus[static_cast<std::size_t>(run) % corpus.size()], rng);
    const fs::path file = tmp / "study.toml";
    std::ofstream(file, std::ios::binary) << mutant;
    const std::string bad = StudyOutcome(file);
    ASSERT_EQ(bad, "") << "seed " << kFuzzSeed + 1 << ", mutant " << run << ":\n" << mutant;
  }
  fs::remove_all(tmp);
  EXPECT_GT(run, 50);
  std::cout << "[ fuzz ] " << run << " study mutants\n";
}

}  // namespace
}  // namespace tunebench

namespace tunebench {
namespace {

// Hostile mutants (issue 23): a corpus file with one line's key, a table header or a value
// nested deep (up to 50 000 levels, well under the 1 MiB limit), or a value of 900 KB. Each must
// be rejected as bad input with a message of bounded size — never a stack overflow.
TEST(FuzzParsers, DeepAndHugeMutantsAreRejectedWithShortMessages) {
  const std::vector<std::string> corpus = {ToToml(Config{})};
  std::mt19937_64 rng(kFuzzSeed ^ 0x23);
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  auto repeat = [](const std::string& s, std::size_t n) {
    std::string out;
    out.reserve(s.size() * n);
    for (std::size_t i = 0; i < n; ++i) out += s;
    return out;
  };
  for (int run = 0; run < 60; ++run) {
    const std::size_t depth = run % 3 == 0 ? 65 + pick(100) : 1000 + pick(49000);
    std::string hostile;
    switch (pick(6)) {
      case 0: hostile = repeat("a.", depth) + "a = 1"; break;
      case 1: hostile = "[" + repeat("a.", depth) + "a]"; break;
      case 2: hostile = "[scenario]\n" + repeat("k.", depth) + "k = 1"; break;
      case 3: hostile = "x = " + repeat("[", depth) + repeat("]", depth); break;
      case 4: hostile = "x = " + repeat("{a = ", depth) + "1" + repeat("}", depth); break;
      default: hostile = "tuner.kind = \"" + std::string(900000, 'x') + "\""; break;
    }
    std::string text = corpus[0];
    text.insert(pick(2) == 0 ? 0 : text.size(), hostile + "\n");
    std::string error;
    try {
      ParseConfig(text, "hostile.toml");
      error = "(accepted)";
    } catch (const ConfigError& e) {
      error = e.what();
    }
    EXPECT_NE(error, "(accepted)") << "mutant " << run;
    EXPECT_LT(error.size(), 2000u) << "mutant " << run << ": " << error.substr(0, 300);
  }
}

}  // namespace
}  // namespace tunebench
