// metaroomd as a user meets it: a real process, its exit codes and its messages.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace {

struct ProcessRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

ProcessRun run(const std::string& args) {
  const std::string cmd = std::string(METAROOMD_PATH) + " " + args + " 2>&1";
  ProcessRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = std::string(METAROOM_BINARY_DIR) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(MetaroomdCli, CheckConfigLogsEveryResolvedValueOfTheShippedFile) {
  const ProcessRun r =
      run("--check-config --config " + std::string(METAROOM_SOURCE_DIR) + "/config/metaroomd.toml");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("store.path = \"var/metaroom.db\""), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("difference.distance = 0.01"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("config OK"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find('\x1b'), std::string::npos) << "colour codes on a pipe";
}

TEST(MetaroomdCli, ABadConfigExitsWithEXConfigNamingKeyAndLine) {
  const std::string path =
      write_temp("bad_metaroomd.toml", "[clustering]\ntolerance = 0.02\nmin_point = 3\n");
  const ProcessRun r = run("--check-config --config " + path);
  EXPECT_EQ(r.exit_code, 78) << r.output;
  EXPECT_NE(r.output.find("bad_metaroomd.toml:3: clustering.min_point unknown key"),
            std::string::npos)
      << r.output;
}

TEST(MetaroomdCli, TheLogLevelFlagOverridesTheConfigAndIsValidated) {
  ProcessRun r = run("--check-config --log-level warn");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("store.path"), std::string::npos) << "info lines printed at warn level";
  r = run("--check-config --log-level loud");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("unknown log level 'loud'"), std::string::npos) << r.output;
}

TEST(MetaroomdCli, SetOverridesTheConfigFileAndABadSetExitsWithEXConfig) {
  const std::string path = write_temp("set_metaroomd.toml", "[occlusion]\nrange_margin = 0.3\n");
  ProcessRun r = run("--check-config --config " + path +
                     " --set occlusion.furniture_hole=0.02 --set store.path=other.db");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("occlusion.range_margin = 0.3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("occlusion.furniture_hole = 0.02"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("store.path = \"other.db\""), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--set occlusion.furniture_hole=0.02"), std::string::npos)
      << "the start-up log names the overrides: " << r.output;
  r = run("--check-config --set occlusion.range_margin=-1");
  EXPECT_EQ(r.exit_code, 78) << r.output;
  EXPECT_NE(r.output.find("--set:1: occlusion.range_margin is -1, must be in ["), std::string::npos)
      << r.output;
}

TEST(MetaroomdCli, AMissingConfigFileAndUnknownFlagsAreUsageErrors) {
  ProcessRun r = run("--config /nonexistent.toml");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("/nonexistent.toml"), std::string::npos) << r.output;
  r = run("--frobnicate");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("frobnicate"), std::string::npos) << r.output;
}

}  // namespace
