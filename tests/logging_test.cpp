// Logging: plain lines with no colour codes when stderr is not a TTY, syslog priority prefixes
// when stderr is the journal, and a clear error for an unknown level.

#include "daemon/logging.hpp"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

// Redirects fd 2 to a temporary file for the test's lifetime.
class CapturedStderr {
 public:
  CapturedStderr() {
    char name[] = "/tmp/metaroom_logging_testXXXXXX";
    fd_ = mkstemp(name);
    path_ = name;
    saved_ = dup(STDERR_FILENO);
    dup2(fd_, STDERR_FILENO);
  }
  ~CapturedStderr() {
    dup2(saved_, STDERR_FILENO);
    close(saved_);
    close(fd_);
    std::remove(path_.c_str());
  }
  std::string journal_stream() const {
    struct stat st {};
    fstat(fd_, &st);
    return std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  }
  std::string text() const {
    spdlog::default_logger()->flush();
    std::ifstream in(path_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  int fd_ = -1;
  int saved_ = -1;
  std::string path_;
};

TEST(Logging, AFileGetsPlainLinesWithoutColourCodes) {
  CapturedStderr capture;
  unsetenv("JOURNAL_STREAM");
  metaroom::daemon::setup_logging("info", "testlog");
  spdlog::info("hello {}", 42);
  spdlog::debug("hidden");
  const std::string text = capture.text();
  EXPECT_NE(text.find("testlog: hello 42"), std::string::npos) << text;
  EXPECT_NE(text.find("info"), std::string::npos) << text;
  EXPECT_EQ(text.find('\x1b'), std::string::npos) << "colour escape in: " << text;
  EXPECT_EQ(text.find("hidden"), std::string::npos);
}

TEST(Logging, TheJournalGetsSyslogPriorityPrefixes) {
  CapturedStderr capture;
  setenv("JOURNAL_STREAM", capture.journal_stream().c_str(), 1);
  EXPECT_TRUE(metaroom::daemon::stderr_is_journal());
  metaroom::daemon::setup_logging("debug");
  spdlog::info("started");
  spdlog::warn("slow");
  spdlog::error("broken");
  spdlog::debug("detail");
  unsetenv("JOURNAL_STREAM");
  const std::string text = capture.text();
  EXPECT_NE(text.find("<6>started\n"), std::string::npos) << text;
  EXPECT_NE(text.find("<4>slow\n"), std::string::npos) << text;
  EXPECT_NE(text.find("<3>broken\n"), std::string::npos) << text;
  EXPECT_NE(text.find("<7>detail\n"), std::string::npos) << text;
}

TEST(Logging, AJournalStreamOfAnotherFileIsNotTheJournal) {
  CapturedStderr capture;
  setenv("JOURNAL_STREAM", "1:2", 1);
  EXPECT_FALSE(metaroom::daemon::stderr_is_journal());
  setenv("JOURNAL_STREAM", "garbage", 1);
  EXPECT_FALSE(metaroom::daemon::stderr_is_journal());
  unsetenv("JOURNAL_STREAM");
}

TEST(Logging, LevelChangesTakeEffectAndUnknownLevelsAreRejected) {
  CapturedStderr capture;
  metaroom::daemon::setup_logging("warn", "lv");
  spdlog::info("quiet");
  metaroom::daemon::set_log_level("info");
  spdlog::info("loud");
  const std::string text = capture.text();
  EXPECT_EQ(text.find("quiet"), std::string::npos);
  EXPECT_NE(text.find("loud"), std::string::npos);
  EXPECT_THROW(metaroom::daemon::setup_logging("verbose"), std::invalid_argument);
  EXPECT_THROW(metaroom::daemon::set_log_level(""), std::invalid_argument);
  metaroom::daemon::set_log_level("off");
}

}  // namespace
