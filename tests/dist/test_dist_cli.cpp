// `mpiexec -n 2 dtppo train` end to end (ctest gives it MPIEXEC and the Open MPI settings of this
// machine): a rank killed with SIGKILL ends the whole job within seconds with a non-zero exit, the last
// checkpoint stays intact and the run resumes on 2 ranks and on 1; bad input (more ranks than maps,
// ranks with different configs or executables) is one line, exit 2, nothing written.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "../support/temp_dir.h"
#include "model/checkpoint.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const char* kTiny =
    "threads: 1\nseed: 3\nmodel: {preset: mcu}\n"
    "sim:\n  decision_hz: 12\n  speed_limit: 1.0\n  drones: 2\n  arena: {size: [6.0, 6.0, 3.0]}\n"
    "  episode: {max_seconds: 2.0}\n  map: {train: [I-10, II-25, III-25]}\n"
    "train: {updates: 400, checkpoint_every: 2}\n";

std::string dtppo_exe() {
  return DTPPO_BIN_DIR "/dtppo";
}

// Runs argv with stderr to `err_file`; returns the pid.
pid_t spawn(std::vector<std::string> args, const std::string& err_file) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);  // its own group: the test can end the whole job if it hangs
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(err, 2);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// Exit code (or -signal) within `limit`, else kills the process group and returns -1000.
int wait_exit(pid_t pid, std::chrono::seconds limit) {
  const auto t0 = Clock::now();
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (Clock::now() - t0 > limit) {
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1000;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::vector<std::string> mpiexec(int n, std::vector<std::string> args) {
  std::vector<std::string> v{MPIEXEC, "-n", std::to_string(n), dtppo_exe()};
  v.insert(v.end(), args.begin(), args.end());
  return v;
}

std::string read_file(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Lines of `text` that start with `prefix` (the CLI's own lines; mpiexec adds banners of its own).
int count_lines(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) n += line.rfind(prefix, 0) == 0;
  return n;
}

// The pid of the process under `ancestor` whose environment says it is MPI rank `rank` (-1 if none).
pid_t find_rank(pid_t ancestor, int rank) {
  std::map<pid_t, pid_t> parent;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string s;
    std::getline(stat, s);
    const auto close = s.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(s.substr(close + 2));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    parent[std::stoi(name)] = ppid;
  }
  const std::string want = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
  for (const auto& [pid, ppid] : parent) {
    pid_t p = ppid;
    while (p > 1 && p != ancestor) p = parent.count(p) ? parent[p] : 0;
    if (p != ancestor) continue;
    const std::string env = read_file("/proc/" + std::to_string(pid) + "/environ");
    std::string exe;
    std::error_code ec;
    exe = fs::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec).filename();
    if (exe != "dtppo") continue;
    std::size_t k = 0;
    while ((k = env.find(want, k)) != std::string::npos) {
      const bool starts = k == 0 || env[k - 1] == '\0';
      const bool ends = k + want.size() == env.size() || env[k + want.size()] == '\0';
      if (starts && ends) return pid;
      k += want.size();
    }
  }
  return -1;
}

// Alive and not a zombie (an orphan's zombie may wait for a reaper that never comes in a container).
bool running(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string s;
  if (!std::getline(stat, s)) return false;
  const auto close = s.rfind(')');
  return close != std::string::npos && close + 2 < s.size() && s[close + 2] != 'Z' && s[close + 2] != 'X';
}

std::string setup_dir(const std::string& name) {
  return dtppo_test::fresh_dir_with_file(name, "tiny.yaml", kTiny);
}

long last_update(const std::string& csv) {
  std::ifstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return std::atol(last.c_str());
}

}  // namespace

TEST(DistCli, KilledRankEndsTheJobAndTheRunResumes) {
  const auto base = setup_dir("dtppo_dist_kill");
  const std::string run = base + "/run", ckpt = run + "/checkpoint.safetensors";
  const pid_t job =
      spawn(mpiexec(2, {"train", "--config", base + "/tiny.yaml", "--set", "run.dir=" + run, "--quiet"}),
            base + "/err1.txt");
  // Kill rank 1 once a checkpoint exists (the run has hundreds of updates to go).
  for (int i = 0; i < 3000 && !fs::exists(ckpt); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(ckpt)) << read_file(base + "/err1.txt");
  const pid_t rank1 = find_rank(job, 1), rank0 = find_rank(job, 0);
  ASSERT_GT(rank1, 0);
  ASSERT_GT(rank0, 0);
  const auto t_kill = Clock::now();
  ASSERT_EQ(kill(rank1, SIGKILL), 0);
  const int rc = wait_exit(job, std::chrono::seconds(30));
  const double seconds = std::chrono::duration<double>(Clock::now() - t_kill).count();
  EXPECT_NE(rc, 0);
  EXPECT_NE(rc, -1000) << "the job did not end within 30 s";
  EXPECT_LT(seconds, 10.0);
  EXPECT_FALSE(running(rank0)) << "rank 0 outlived the job";
  // The checkpoint is whole (its checksum verifies) and behind the end of the run.
  const auto c = dtppo::trainer::load_checkpoint(ckpt);
  EXPECT_TRUE(c.checksummed);
  const long at_kill = last_update(run + "/metrics.csv");
  EXPECT_LT(at_kill, 400);

  // Resume on 2 ranks for two more updates past the checkpoint, then on 1 rank for one more.
  const long saved = std::stol(
      c.meta.extra.at("trainer_state").substr(c.meta.extra.at("trainer_state").find("\"update\":") + 9));
  const auto upto = std::to_string(saved + 2);
  EXPECT_EQ(wait_exit(spawn(mpiexec(2, {"train", "--resume", run, "--updates", upto, "--quiet"}),
                            base + "/err2.txt"),
                      std::chrono::seconds(120)),
            0)
      << read_file(base + "/err2.txt");
  EXPECT_EQ(last_update(run + "/metrics.csv"), saved + 2);
  EXPECT_NE(read_file(run + "/resume.log").find("resumed on 2 ranks"), std::string::npos);
  const auto one_more = std::to_string(saved + 3);
  EXPECT_EQ(wait_exit(spawn({dtppo_exe(), "train", "--resume", run, "--updates", one_more, "--quiet"},
                            base + "/err3.txt"),
                      std::chrono::seconds(120)),
            0)
      << read_file(base + "/err3.txt");
  EXPECT_EQ(last_update(run + "/metrics.csv"), saved + 3);
  fs::remove_all(base);
}

TEST(DistCli, BadInputIsOneLineExitTwoAndWritesNothing) {
  const auto base = setup_dir("dtppo_dist_bad");
  const std::string cfg = base + "/tiny.yaml";
  // More ranks than maps: 3 maps cannot be split across 4 ranks.
  {
    const std::string run = base + "/split";
    const int rc =
        wait_exit(spawn(mpiexec(4, {"train", "--config", cfg, "--set", "run.dir=" + run}), base + "/err.txt"),
                  std::chrono::seconds(60));
    const std::string err = read_file(base + "/err.txt");
    EXPECT_EQ(rc, 2) << err;
    EXPECT_EQ(count_lines(err, "dtppo: "), 1) << err;
    EXPECT_NE(err.find("cannot be split across 4 ranks"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(run));
  }
  // Ranks that resolved different configs (MPMD: rank 1 gets another seed).
  {
    const std::string run = base + "/mismatch";
    std::vector<std::string> args{
        MPIEXEC, "-n",    "1", dtppo_exe(), "train", "--config", cfg, "--set", "run.dir=" + run,
        ":",     "-n",    "1", dtppo_exe(), "train", "--config", cfg, "--set", "run.dir=" + run,
        "--set", "seed=4"};
    const int rc = wait_exit(spawn(args, base + "/err.txt"), std::chrono::seconds(60));
    const std::string err = read_file(base + "/err.txt");
    EXPECT_EQ(rc, 2) << err;
    EXPECT_EQ(count_lines(err, "dtppo: "), 1) << err;
    EXPECT_NE(err.find("rank(s) 1 resolved a different config than rank 0"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(run));
  }
  // Ranks running different executables: a copy of dtppo with one byte appended (it still runs).
  {
    const std::string run = base + "/binary", other = base + "/dtppo_other";
    fs::copy_file(dtppo_exe(), other);
    std::ofstream(other, std::ios::app | std::ios::binary) << '\0';
    fs::permissions(other, fs::perms::owner_all);
    std::vector<std::string> args{
        MPIEXEC, "-n", "1", dtppo_exe(), "train", "--config", cfg, "--set", "run.dir=" + run,
        ":",     "-n", "1", other,       "train", "--config", cfg, "--set", "run.dir=" + run};
    const int rc = wait_exit(spawn(args, base + "/err.txt"), std::chrono::seconds(60));
    const std::string err = read_file(base + "/err.txt");
    EXPECT_EQ(rc, 2) << err;
    EXPECT_EQ(count_lines(err, "dtppo: "), 1) << err;
    EXPECT_NE(err.find("rank(s) 1 run a different dtppo executable than rank 0"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(run));
  }
  fs::remove_all(base);
}
