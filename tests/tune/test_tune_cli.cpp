// `dtppo tune` through the CLI: a reward search SIGKILLed after its first trial
// resumes without training the logged trials again and ends with the same
// trials as a run that was never killed; bad input is a one-line error, exit 2.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "../support/run_dtppo.h"
#include "../support/temp_dir.h"

namespace fs = std::filesystem;

namespace {

// One or two updates of a very small config: a trial takes about a second.
const char* kTiny =
    "threads: 1\nseed: 3\nmodel: {preset: mcu}\n"
    "sim:\n  decision_hz: 12\n  speed_limit: 1.0\n  drones: 2\n  arena: {size: [6.0, 6.0, 3.0]}\n"
    "  episode: {max_seconds: 2.0}\n  map: {train: [I-10, III-25], test: [II-10-test]}\n"
    "train: {updates: 40, checkpoint_every: 100}\nppo: {epochs: 1, minibatches: 1}\n";

pid_t spawn(const std::vector<std::string>& args, const std::string& err_file) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string exe = DTPPO_BIN_DIR "/dtppo";
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(err, 2);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

using dtppo_test::wait_exit;

std::string read_text(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

using dtppo_test::lines_of;

std::string setup_dir(const std::string& name) {
  return dtppo_test::fresh_dir_with_file(name, "tiny.yaml", kTiny);
}

std::vector<std::string> reward_args(const std::string& base, const std::string& run, int trials) {
  return {"tune",       "reward",
          "--config",   base + "/tiny.yaml",
          "--trials",   std::to_string(trials),
          "--updates",  "1",
          "--episodes", "1",
          "--log",      base + "/" + run + "/trials.jsonl",
          "--quiet"};
}

// Everything a trial logged except its wall time.
nlohmann::json without_seconds(const std::string& line) {
  auto j = nlohmann::json::parse(line);
  j.erase("seconds");
  return j;
}

TEST(TuneCli, KilledRewardSearchResumesWithoutRetrainingLoggedTrials) {
  const auto base = setup_dir("dtppo_tune_kill");
  const int kTrials = 4;
  ASSERT_EQ(wait_exit(spawn(reward_args(base, "full", kTrials), base + "/full.err")), 0)
      << read_text(base + "/full.err");
  const auto full = lines_of(base + "/full/trials.jsonl");
  ASSERT_EQ(full.size(), static_cast<std::size_t>(kTrials));

  // Killed as soon as the first trial is in the log.
  const std::string log = base + "/killed/trials.jsonl";
  const pid_t pid = spawn(reward_args(base, "killed", kTrials), base + "/killed.err");
  for (int i = 0; i < 6000 && lines_of(log).empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGKILL);
  ASSERT_EQ(wait_exit(pid), -SIGKILL) << "the search finished before it could be killed";
  const auto at_kill = lines_of(log);
  ASSERT_GE(at_kill.size(), 1u);
  ASSERT_LT(at_kill.size(), static_cast<std::size_t>(kTrials));

  ASSERT_EQ(wait_exit(spawn(reward_args(base, "killed", kTrials), base + "/resumed.err")), 0)
      << read_text(base + "/resumed.err");
  const std::string err = read_text(base + "/resumed.err");
  EXPECT_NE(err.find(std::to_string(at_kill.size()) + " trial(s) replayed from the log, " +
                     std::to_string(kTrials - static_cast<int>(at_kill.size())) + " trained"),
            std::string::npos)
      << err;
  const auto resumed = lines_of(log);
  ASSERT_EQ(resumed.size(), full.size());  // no trial twice
  for (std::size_t i = 0; i < at_kill.size(); ++i) EXPECT_EQ(resumed[i], at_kill[i]) << "logged trial " << i;
  for (std::size_t i = 0; i < full.size(); ++i)
    EXPECT_EQ(without_seconds(resumed[i]), without_seconds(full[i])) << "trial " << i;
  EXPECT_TRUE(fs::exists(base + "/killed/trial_000/checkpoint.safetensors"));
  EXPECT_TRUE(fs::exists(log + ".csv"));
}

// Exit 2 and one line on stderr that contains `want`.
void expect_usage_error(const std::vector<std::string>& args, const std::string& want) {
  const auto base = fs::temp_directory_path() / "dtppo_tune_bad";
  fs::create_directories(base);
  const std::string err_file = (base / "err.txt").string();
  const int code = wait_exit(spawn(args, err_file));
  const std::string err = read_text(err_file);
  EXPECT_EQ(code, 2) << err;
  EXPECT_NE(err.find(want), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

TEST(TuneCli, BadInputIsAOneLineErrorWithExitCode2) {
  const auto base = setup_dir("dtppo_tune_badin");
  auto args = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = {"tune",  "reward",         "--config", base + "/tiny.yaml",
                                  "--log", base + "/t.jsonl"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_usage_error(args({"--trials", "0"}), "--trials must be positive");
  expect_usage_error(args({"--updates", "0"}), "--updates must be positive");
  expect_usage_error(args({"--bounds", "w_col=0.7:0.2"}), "w_col must be lo < hi");
  expect_usage_error(args({"--bounds", "w_trans=0.5:0.9"}), "outside its bounds");
  expect_usage_error(args({"--bounds", "gamma=0:1"}), "unknown bound 'gamma'");
  expect_usage_error(args({"--bounds", "w_col=a:1"}), "must be numbers");
  expect_usage_error(args({"--maps", "IV-10"}), "unknown map 'IV-10'");
  expect_usage_error({"tune", "reward", "--config", base + "/missing.yaml"}, "no such config");
  EXPECT_FALSE(fs::exists(base + "/t.jsonl"));  // nothing was trained
  {  // a trial log of some other search (the NaN and missing-field rows: test_reward_search)
    std::ofstream(base + "/nan.jsonl") << "{\"trial\":0,\"score\":null,\"fingerprint\":\"x\"}\n{}\n";
  }
  const auto code_err = [&](std::vector<std::string> a) {
    const std::string f = base + "/err2.txt";
    const int c = wait_exit(spawn(a, f));
    return std::make_pair(c, read_text(f));
  };
  const auto [code, err] =
      code_err({"tune", "reward", "--config", base + "/tiny.yaml", "--log", base + "/nan.jsonl"});
  EXPECT_EQ(code, 1) << err;  // a broken log: the work cannot go on, not a usage error
  EXPECT_NE(err.find("another search"), std::string::npos) << err;

  expect_usage_error({"tune", "map", "--maps", "IV-10"}, "unknown map 'IV-10'");
  expect_usage_error({"tune", "map", "--maps", "I-10", "--evals", "0"}, "budget must be positive");
  // sysid: a log with missing columns (NaN rows: test_sysid)
  std::ofstream(base + "/cols.csv") << "t,x,y,z\n0,0,0,1\n";
  expect_usage_error({"tune", "sysid", "--log", base + "/cols.csv"}, "column");
}

}  // namespace
