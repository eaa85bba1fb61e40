// What people see when something is off (issue 24): the nearest name to a typo, progress lines in
// logs, gains that end on the box's edge; and the plant refused when its true masses are not
// physical (issue 23). The command-line side of each is in cli_test.sh.
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/config/suggest.h"
#include "experiments/io/progress.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/scenario.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;

TEST(SuggestTest, NearestNameIsTheTypoOrTheOnlyNameHoldingIt) {
  const std::vector<std::string> keys = {"tuner.budget", "tuner.kind", "tuner.seed"};
  EXPECT_EQ(NearestName("tuner.budjet", keys), "tuner.budget");
  EXPECT_EQ(NearestName("TUNER.KIND", keys), "tuner.kind");  // case-insensitive
  EXPECT_EQ(NearestName("tuner.budget", keys), "");          // not misspelt
  EXPECT_EQ(NearestName("completely.different", keys), "");  // too far to be a typo
  const std::vector<std::string> tuners = {"nlopt-ln_bobyqa", "nlopt-ln_cobyla", "pagmo-cmaes",
                                           "pagmo-xnes", "random"};
  EXPECT_EQ(NearestName("cmaes", tuners), "pagmo-cmaes");     // a part between separators
  EXPECT_EQ(NearestName("bobyqa", tuners), "nlopt-ln_bobyqa");
  EXPECT_EQ(NearestName("nlopt", tuners), "");                // a part of two names: ambiguous
  EXPECT_EQ(NearestName("es", tuners), "");                   // too short to be a part
  EXPECT_EQ(DidYouMean("randon", tuners), "; did you mean 'random'?");
  EXPECT_EQ(DidYouMean("", tuners), "");
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(EditDistance("", "abc"), 3u);
}

// Captures what the reporters write to std::cerr (the test's stderr is not a terminal, so they
// are in log mode).
class CaptureStderr {
 public:
  CaptureStderr() : old_(std::cerr.rdbuf(text_.rdbuf())) {}
  ~CaptureStderr() { std::cerr.rdbuf(old_); }
  std::vector<std::string> Lines() const {
    std::vector<std::string> lines;
    std::istringstream in(text_.str());
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }

 private:
  std::ostringstream text_;
  std::streambuf* old_;
};

TEST(ProgressTest, InLogsALineAtTheStartAtEveryTenthAndAtTheEnd) {
  if (::isatty(STDERR_FILENO) == 1) GTEST_SKIP() << "stderr is a terminal: the live line is shown";
  ::unsetenv("TUNEBENCH_PROGRESS");
  std::vector<std::string> lines;
  {
    CaptureStderr capture;
    const ProgressCallback progress = ReportProgress("runs", 200);
    ASSERT_TRUE(progress);
    for (int done = 1; done <= 200; ++done) progress(done, 200);
    progress(200, 200);  // an extra report after the end prints nothing
    progress(50, 200);   // nor does one from a slow worker
    lines = capture.Lines();
  }
  ASSERT_EQ(lines.size(), 11u);  // "started", then 10 %, 20 %, … 100 %
  EXPECT_EQ(lines.front(), "  runs: 0/200 started");
  EXPECT_THAT(lines[1], HasSubstr("runs: 20/200 (10 %) after"));
  EXPECT_THAT(lines[1], HasSubstr("left"));  // an estimate of the time left
  EXPECT_THAT(lines.back(), HasSubstr("runs: 200/200 (100 %) after"));
  EXPECT_THAT(lines.back(), ::testing::Not(HasSubstr("left")));
}

TEST(ProgressTest, CanBeSilencedAndSaysHowLongForPeople) {
  ::setenv("TUNEBENCH_PROGRESS", "0", 1);
  EXPECT_FALSE(ReportProgress("runs", 10));
  ::unsetenv("TUNEBENCH_PROGRESS");
  EXPECT_EQ(HumanDuration(4.25), "4.2 s");
  EXPECT_EQ(HumanDuration(42), "42 s");
  EXPECT_EQ(HumanDuration(190), "3 min 10 s");
  EXPECT_EQ(HumanDuration(7500), "2 h 05 min");
  EXPECT_EQ(HumanDuration(-1), "?");
}

TEST(GainBoxTest, NearBoundsNamesGainsWithinOnePercentOfTheLogWidth) {
  const GainBox box = GainBox::PaperDefault();  // kp in [1, 1000], kd in [0.01, 100]
  GainVector rho(2);
  rho << 1000, 1;
  EXPECT_THAT(box.NearBounds(rho), ::testing::ElementsAre("kp at its upper bound 1000"));
  rho << 1.05, 0.0102;  // log 1.05 = 0.049 and log 1.02 = 0.020 < 1 % of the log-widths
  EXPECT_THAT(box.NearBounds(rho),
              ::testing::ElementsAre("kp at its lower bound 1", "kd at its lower bound 0.01"));
  rho << 1.1, 50;  // log 1.1 = 0.095 > 0.069, log 2 = 0.69 > 0.092: interior
  EXPECT_TRUE(box.NearBounds(rho).empty());
}

TEST(ScenarioTest, RefusesATruePlantWithANegativeMass) {
  Scenario s = PaperScenario();
  std::string error;
  ASSERT_TRUE(s.IsValid(&error)) << error;
  s.uncertainty = std::make_shared<ConstantOffsetUncertainty>(std::vector<double>{-5, 0});
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("m1 = -4 kg (nominal 1 kg): expected a positive mass"));
  // A mass that goes negative only part of the way through the period is refused too.
  s.uncertainty = std::make_shared<SinusoidalUncertainty>(std::vector<SinusoidalUncertainty::Term>{
      {0.0, 0.0, 0.0}, {2.0, 0.0, 0.5}});  // m2 = m̄2 + 2 sin(t/2) < 0 once sin(t/2) < −m̄2/2
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("m2 = -"));
  EXPECT_THAT(error, HasSubstr("makes the true plant unphysical at t = "));
}

}  // namespace
}  // namespace tunebench
