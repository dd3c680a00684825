// The logger below the service (hal/log.h): what a sink sees, what the
// thresholds let through, and the journal line the default sink writes.

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "firmware/log.h"
#include "hal/log.h"
#include "tests/support/log_capture.h"

namespace lenslet::hal {
namespace {

using lenslet::testing::CapturedLog;
using lenslet::testing::LogCapture;

LENSLET_LOG_DEFINE_CATEGORY(First, "log-test-first")
LENSLET_LOG_DEFINE_CATEGORY(Second, "log-test-second", "second part")

TEST(HalLog, ASinkSeesCategoryLevelAndMessage) {
  const LogCapture log;
  hal::log(logFirst(), LogLevel::Warning, "{} frames late", 3);
  ASSERT_EQ(log.records().size(), 1u);
  const CapturedLog& r = log.records()[0];
  EXPECT_EQ(r.category, "log-test-first");
  EXPECT_EQ(r.level, LogLevel::Warning);
  EXPECT_EQ(r.message, "3 frames late");
  EXPECT_EQ(r.line, "<4>log-test-first: 3 frames late");
}

TEST(HalLog, TheLabelStartsTheJournalLineAndAnEmptyOneIsLeftOut) {
  const LogCapture log;
  hal::log(logSecond(), LogLevel::Info, "up");
  firmware::logNotice("camera: {}", "back");
  ASSERT_EQ(log.records().size(), 2u);
  EXPECT_EQ(log.records()[0].category, "log-test-second");
  EXPECT_EQ(log.records()[0].line, "<6>second part: up");
  // The service's lines keep the form journald and the CLI tests read.
  EXPECT_EQ(log.records()[1].category, "lensletd");
  EXPECT_EQ(log.records()[1].line, "<5>camera: back");
}

TEST(HalLog, DebugIsDroppedUnlessItsCategoryAsks) {
  const LogCapture log;
  hal::log(logFirst(), LogLevel::Debug, "hidden");
  EXPECT_TRUE(log.records().empty());

  ASSERT_TRUE(setLogThresholds("log-test-first:debug").ok());
  hal::log(logFirst(), LogLevel::Debug, "shown");
  hal::log(logSecond(), LogLevel::Debug, "still hidden");
  EXPECT_EQ(log.messages("log-test-first"), std::vector<std::string>{"shown"});
  EXPECT_TRUE(log.messages("log-test-second").empty());
}

TEST(HalLog, AThresholdDropsWhatIsLessSevere) {
  const LogCapture log;
  ASSERT_TRUE(setLogThresholds("*:warning,log-test-second:error").ok());
  EXPECT_EQ(logFirst().threshold(), LogLevel::Warning);
  EXPECT_EQ(logSecond().threshold(), LogLevel::Error);
  hal::log(logFirst(), LogLevel::Info, "dropped");
  hal::log(logFirst(), LogLevel::Warning, "kept");
  hal::log(logSecond(), LogLevel::Warning, "dropped");
  hal::log(logSecond(), LogLevel::Error, "kept too");
  EXPECT_EQ(log.messages("log-test-first"), std::vector<std::string>{"kept"});
  EXPECT_EQ(log.messages("log-test-second"), std::vector<std::string>{"kept too"});
}

TEST(HalLog, ACategoryMadeLaterGetsTheThresholdSetForIt) {
  const LogCapture log;
  ASSERT_TRUE(setLogThresholds("log-test-late:error").ok());
  const LogCategory late("log-test-late");
  EXPECT_EQ(late.threshold(), LogLevel::Error);
  const LogCategory other("log-test-other");
  EXPECT_EQ(other.threshold(), kDefaultLogThreshold);
}

TEST(HalLog, ABadThresholdNamesTheEntryAndChangesNothing) {
  const LogCapture log;
  const Status bad = setLogThresholds("log-test-first:debug,kms:loud");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().kind, ErrorKind::Configuration);
  EXPECT_NE(bad.error().message.find("'kms:loud'"), std::string::npos) << bad.error().message;
  EXPECT_EQ(logFirst().threshold(), kDefaultLogThreshold);
  EXPECT_FALSE(setLogThresholds("debug").ok());
  EXPECT_FALSE(setLogThresholds(":debug").ok());
}

TEST(HalLog, TheCaptureGoesAndTheThresholdsReturnToTheDefault) {
  {
    const LogCapture log;
    ASSERT_TRUE(setLogThresholds("log-test-first:error").ok());
  }
  EXPECT_EQ(logFirst().threshold(), kDefaultLogThreshold);
  const LogCapture log;
  hal::log(logFirst(), LogLevel::Info, "seen");
  EXPECT_EQ(log.messages("log-test-first").size(), 1u);
}

}  // namespace
}  // namespace lenslet::hal
