// Nothing lost, nothing silent (issue 20): run directories, resume, checkpoint integrity, outputs over
// inputs, stale temporaries, the policy's contract, calibration data and the fixed-point budget, option
// validation. Every refusal is one line, exit 2, and the files it must not touch are byte-identical after.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "../support/run_dtppo.h"
#include "convert.h"
#include "model/checkpoint.h"
#include "safetensors/safetensors.h"

namespace fs = std::filesystem;
using dtppo_test::lines;
using dtppo_test::run;

namespace {

// configs/quick.yaml as checked in (random starts on), made small: 2 maps, 2 s episodes, 1 epoch.
std::string quick(const std::string& run_dir) {
  return "--config " DTPPO_SOURCE_DIR
         "/configs/quick.yaml --set threads=1 --set 'sim.map.train=[I-10, II-25]' --set sim.drones=2 "
         "--set sim.episode.max_seconds=2 --set ppo.epochs=1 --set ppo.minibatches=2 --set train.updates=4 "
         "--set train.checkpoint_every=2 --quiet --set run.dir=" +
         run_dir;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void spit(const std::string& p, const std::string& s) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << s;
}

// A one-line refusal with exit 2 that mentions `word`.
void expect_refusal(const dtppo_test::Result& r, const std::string& word) {
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find(word), std::string::npos) << "expected '" << word << "' in: " << r.out;
}

class NoLostWork : public ::testing::Test {
 protected:
  static std::string base, full;  // full: an uninterrupted 4-update run

  static void SetUpTestSuite() {
    // One directory per process: ctest runs each test in its own process, in parallel.
    base = (fs::temp_directory_path() / ("dtppo_no_lost_work." + std::to_string(::getpid()))).string();
    fs::remove_all(base);
    fs::create_directories(base);
    full = base + "/full";
    const auto r = run("train " + quick(full));
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() { fs::remove_all(base); }
  static std::string ckpt(const std::string& dir) { return dir + "/checkpoint.safetensors"; }
};
std::string NoLostWork::base, NoLostWork::full;

// 2 + 2 updates with --resume equal 4 updates, every tensor and the trainer state (episode counters of
// the random starts, the random stream), with the default config's random starts on.
TEST_F(NoLostWork, ResumeIsBitIdenticalWithRandomStarts) {
  const std::string split = base + "/split";
  ASSERT_EQ(run("train " + quick(split) + " --updates 2").code, 0);
  const auto r = run("train --resume " + split + " --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto a = dtppo::formats::read_safetensors(ckpt(full));
  const auto b = dtppo::formats::read_safetensors(ckpt(split));
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  int differ = 0;
  for (std::size_t i = 0; i < a.tensors.size(); ++i) {
    ASSERT_EQ(a.tensors[i].name, b.tensors[i].name);
    if (a.tensors[i].data != b.tensors[i].data) ++differ;
  }
  EXPECT_EQ(differ, 0) << "of " << a.tensors.size() << " tensors";
  EXPECT_EQ(a.metadata.at("trainer_state"), b.metadata.at("trainer_state"));
  EXPECT_NE(a.metadata.at("trainer_state").find("env_episodes"), std::string::npos);
  EXPECT_NE(slurp(split + "/resume.log").find("update 2: resumed, config unchanged"), std::string::npos);
}

// A fresh run refuses a directory that holds a run (or anything else); --overwrite replaces the run.
TEST_F(NoLostWork, FreshRunRefusesANonEmptyRunDir) {
  const std::string before = slurp(ckpt(full));
  expect_refusal(run("train " + quick(full) + " --updates 1"), "--resume");
  EXPECT_EQ(slurp(ckpt(full)), before);
  const std::string other = base + "/other";
  fs::create_directories(other);
  spit(other + "/notes.txt", "mine");
  expect_refusal(run("train " + quick(other) + " --updates 1"), "not empty");
  EXPECT_EQ(slurp(other + "/notes.txt"), "mine");
  EXPECT_FALSE(fs::exists(ckpt(other)));
  // --overwrite removes the run files only.
  const auto r = run("train " + quick(other) + " --updates 1 --overwrite");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(other + "/notes.txt"), "mine");
  EXPECT_TRUE(fs::exists(ckpt(other)));
  expect_refusal(run("train --resume " + other + " --overwrite"), "--overwrite");
}

// One writer per run directory: a held lock refuses a second writer; a SIGKILLed holder leaves none.
TEST_F(NoLostWork, OneWriterPerRunDirAndNoStuckLock) {
  const std::string before = slurp(ckpt(full));
  const int fd = ::open((full + "/.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  expect_refusal(run("train --resume " + full + " --quiet"), "in use");
  ::close(fd);
  EXPECT_EQ(slurp(ckpt(full)), before);
  const pid_t child = fork();
  if (child == 0) {
    const int f = ::open((full + "/.lock").c_str(), O_RDWR);
    ::flock(f, LOCK_EX);
    ::pause();
    _exit(0);
  }
  usleep(200000);
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  const auto r = run("train --resume " + full + " --quiet");  // already at its last update
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(ckpt(full)), before);
}

// --resume may change the update count, the checkpoint interval and the threads (recorded), nothing else.
TEST_F(NoLostWork, ResumeRefusesConfigChangesOutsideTheAllowedKeys) {
  const std::string dir = base + "/changes";
  fs::create_directories(dir);
  fs::copy_file(ckpt(full), ckpt(dir));
  spit(dir + "/config.yaml", slurp(full + "/config.yaml"));
  const std::string before = slurp(ckpt(dir)), cfg_before = slurp(dir + "/config.yaml");
  expect_refusal(run("train --resume " + dir + " --set ppo.lr=0.1"), "ppo.lr");
  expect_refusal(run("train --resume " + dir + " --set sim.speed_limit=0.25"), "sim.speed_limit");
  expect_refusal(run("train --resume " + dir + " --set run.dir=" + base + "/elsewhere"), "run.dir");
  EXPECT_EQ(slurp(ckpt(dir)), before);
  EXPECT_EQ(slurp(dir + "/config.yaml"), cfg_before);
  EXPECT_FALSE(fs::exists(dir + "/resume.log"));
  const auto r = run("train --resume " + dir + " --set train.updates=6 --updates 4 --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(slurp(dir + "/config.yaml").find("updates: 6"), std::string::npos);
  EXPECT_NE(slurp(dir + "/resume.log").find("train.updates 4 -> 6 (--set)"), std::string::npos);
  // The checkpoint carries the new value: the next resume needs no --set to keep it.
  const auto c = dtppo::trainer::load_checkpoint(ckpt(dir));
  EXPECT_NE(c.meta.config_json.find("\"train.updates\":6"), std::string::npos);
}

// A flipped bit in a weight, or an edited header value, is caught at load; nothing is written.
TEST_F(NoLostWork, CheckpointChecksumCatchesAFlippedBitAndAnEditedHeader) {
  const std::string good = slurp(ckpt(full));
  const std::string dir = base + "/crc";
  fs::create_directories(dir);
  std::string flipped = good;
  flipped[flipped.size() - 101] ^= 0x10;
  spit(dir + "/flipped.safetensors", flipped);
  expect_refusal(run("convert " + dir + "/flipped.safetensors -o " + dir + "/a.blob"), "checksum");
  expect_refusal(run("inspect " + dir + "/flipped.safetensors"), "checksum");
  EXPECT_FALSE(fs::exists(dir + "/a.blob"));
  std::string edited = good;
  const auto k = edited.find("\"decision_hz\":\"");
  ASSERT_NE(k, std::string::npos);
  edited[k + 15] = '7';
  spit(dir + "/edited.safetensors", edited);
  expect_refusal(run("eval " + dir + "/edited.safetensors --maps I-10 --episodes 1"), "checksum");
  fs::create_directories(dir + "/run");
  spit(dir + "/run/checkpoint.safetensors", edited);
  expect_refusal(run("train --resume " + dir + "/run"), "checksum");
  EXPECT_EQ(slurp(dir + "/run/checkpoint.safetensors"), edited);
  // A checkpoint from before checksums (no dtppo_crc32 entry) still loads, with a warning.
  std::string old = good;
  const auto c = old.find("\"dtppo_crc32\"");
  ASSERT_NE(c, std::string::npos);
  old[c + 11] = 'X';  // "dtppo_crc3X": an unknown metadata entry, no checksum
  spit(dir + "/old.safetensors", old);
  const auto r = run("convert " + dir + "/old.safetensors -o " + dir + "/old.blob");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("no checksum"), std::string::npos) << r.out;
}

// No command writes over its own input.
TEST_F(NoLostWork, NoCommandWritesOverItsInput) {
  const std::string dir = base + "/self";
  fs::create_directories(dir);
  const std::string c = dir + "/c.safetensors";
  fs::copy_file(ckpt(full), c, fs::copy_options::overwrite_existing);
  const std::string before = slurp(c);
  expect_refusal(run("convert " + c + " -o " + c), "also an input");
  expect_refusal(run("convert " + c + " -o " + dir + "/../self/c.safetensors"), "also an input");
  expect_refusal(run("eval " + c + " --maps I-10 --episodes 1 --csv " + c), "also an input");
  expect_refusal(run("eval " + c + " --maps I-10 --episodes 1 --record-calib " + c), "also an input");
  EXPECT_EQ(slurp(c), before);
  spit(dir + "/m.csv", slurp(full + "/metrics.csv"));
  const std::string metrics = slurp(dir + "/m.csv");
  expect_refusal(run("plot " + dir + "/m.csv -o " + dir + "/m.csv"), "also an input");
  EXPECT_EQ(slurp(dir + "/m.csv"), metrics);
  expect_refusal(run("convert " + c + " -o " + dir), "directory");
}

// Temporaries of dead writers are removed by the next writer in their directory; a live one's stays.
TEST_F(NoLostWork, StaleTemporariesOfDeadWritersAreRemoved) {
  const std::string dir = base + "/tmp";
  fs::create_directories(dir);
  const pid_t dead = fork();
  if (dead == 0) _exit(0);
  waitpid(dead, nullptr, 0);
  const std::string stale = dir + "/policy.blob.tmp." + std::to_string(dead);
  const std::string live = dir + "/policy.blob.tmp." + std::to_string(::getpid());
  spit(stale, "half a blob");
  spit(live, "being written");
  const auto r = run("convert " + ckpt(full) + " -o " + dir + "/policy.blob");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
}

// A policy flown with sim settings other than its training settings is refused, naming the key, in eval
// and in hil.
TEST_F(NoLostWork, PolicyContractIsCheckedInEvalAndHil) {
  const std::string dir = base + "/contract";
  fs::create_directories(dir);
  ASSERT_EQ(run("convert " + ckpt(full) + " -o " + dir + "/p.blob").code, 0);
  const std::string cfg = full + "/config.yaml";
  expect_refusal(run("eval " + ckpt(full) + " --maps I-10 --episodes 1 --set sim.speed_limit=0.25"),
                 "sim.speed_limit");
  expect_refusal(run("eval " + ckpt(full) + " --maps I-10 --episodes 1 --set sim.sensing.ray_range=3"),
                 "sim.sensing.ray_range");
  // Trained behind the range shield (quick's default): flying it without the shield is refused.
  expect_refusal(run("eval " + ckpt(full) + " --maps I-10 --episodes 1 --set sim.shield.enabled=false"),
                 "sim.shield.enabled");
  expect_refusal(
      run("eval " + dir + "/p.blob --config " + cfg + " --maps I-10 --episodes 1 --set sim.decision_hz=12"),
      "sim.decision_hz");
  expect_refusal(run("hil --blob " + dir + "/p.blob --fw host --max-steps 2"), "sim.decision_hz");
  expect_refusal(
      run("hil --blob " + dir + "/p.blob --config " + cfg + " --set sim.speed_limit=0.25 --fw host"),
      "sim.speed_limit");
  expect_refusal(
      run("hil --blob " + dir + "/p.blob --config " + cfg + " --fw host --fw-host /nonexistent/fw_host"),
      "missing");
  // The blob carries the shield the policy was trained behind (formats/SPEC.md, "Range shield"): inspect
  // says so, a flight without one is refused, and hil leaves it to the firmware.
  const auto inspect = run("inspect " + dir + "/p.blob");
  EXPECT_NE(inspect.out.find("shield: range"), std::string::npos) << inspect.out;
  expect_refusal(run("eval " + dir + "/p.blob --config " + cfg +
                     " --maps I-10 --episodes 1 --set sim.shield.enabled=false"),
                 "sim.shield.enabled");
  expect_refusal(
      run("hil --blob " + dir + "/p.blob --config " + cfg + " --set sim.shield.enabled=false --fw host"),
      "sim.shield.enabled");
  expect_refusal(run("eval " + dir + "/p.blob --config " + cfg +
                     " --maps I-10 --episodes 1 --set sim.sensing.ray_tilt=10"),
                 "ray directions");
  // The firmware flies the blob's shield parameters: a sim with other ones would measure another flight.
  expect_refusal(run("eval " + dir + "/p.blob --config " + cfg +
                     " --maps I-10 --episodes 1 --set sim.shield.face_tolerance=0.5"),
                 "sim.shield.face_tolerance");
  expect_refusal(run("eval " + dir + "/p.blob --config " + cfg +
                     " --maps I-10 --episodes 1 --set sim.shield.circle_tolerance=0.5"),
                 "sim.shield.circle_tolerance");
  expect_refusal(
      run("eval " + dir + "/p.blob --config " + cfg + " --maps I-10 --episodes 1 --set sim.shield.lag=0.1"),
      "sim.shield.lag");
  const auto hil =
      run("hil --blob " + dir + "/p.blob --config " + cfg + " --fw host --drones 2 --max-steps 6 --compare");
  EXPECT_EQ(hil.code, 0) << hil.out;
  EXPECT_NE(hil.out.find("shield: the firmware's"), std::string::npos) << hil.out;
}

// Calibration data that cannot describe flights, and a fixed-point blob beyond its budget, are refused.
TEST_F(NoLostWork, FixedPointBudgetAndCalibrationData) {
  const std::string dir = base + "/fixed";
  fs::create_directories(dir);
  const std::string calib = dir + "/calib.safetensors";
  ASSERT_EQ(run("eval " + ckpt(full) + " --maps I-10 --episodes 1 --record-calib " + calib).code, 0);
  const auto st = dtppo::formats::read_safetensors(calib);
  auto tensor = [&](const char* n) { return dtppo::formats::to_f32(*st.find(n)); };
  dtppo::formats::CalibData d;
  d.obs = tensor("obs");
  d.rel = tensor("rel");
  d.prev_action = tensor("prev_action");
  d.prev_reward = tensor("prev_reward");
  d.exists = tensor("exists");
  d.episode_start = tensor("episode_start");
  d.n = static_cast<std::uint32_t>(d.episode_start.size());
  d.agents = static_cast<std::uint32_t>(d.exists.size() / d.n);
  d.obs_dim = static_cast<std::uint32_t>(d.obs.size() / d.n / d.agents);
  auto bad = d;
  bad.obs[7] = std::nanf("");
  dtppo::formats::write_safetensors(dir + "/nan.safetensors", dtppo::formats::calib_to_safetensors(bad));
  bad = d;
  for (std::uint32_t t = 1; t < d.n; ++t)
    std::copy_n(d.obs.begin(), d.agents * d.obs_dim, bad.obs.begin() + t * d.agents * d.obs_dim);
  dtppo::formats::write_safetensors(dir + "/const.safetensors", dtppo::formats::calib_to_safetensors(bad));
  bad = d;
  bad.rel[3] = 1e9f;
  dtppo::formats::write_safetensors(dir + "/huge.safetensors", dtppo::formats::calib_to_safetensors(bad));
  const std::string conv = "convert " + ckpt(full) + " --dtype fixed -o " + dir + "/f.blob --calib ";
  expect_refusal(run(conv + dir + "/nan.safetensors"), "non-finite");
  expect_refusal(run(conv + dir + "/const.safetensors"), "same observation");
  expect_refusal(run(conv + dir + "/huge.safetensors"), "beyond any flight");
  expect_refusal(run(conv + calib + " --weights i8 --budget 1e-9"), "exceeds the budget");
  expect_refusal(run(conv + calib + " --budget nan"), "--budget");
  EXPECT_FALSE(fs::exists(dir + "/f.blob"));
  const auto r = run(conv + calib + " --weights i8 --budget 1e-9 --allow-over-budget");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(dir + "/f.blob"));
}

// A run whose estimated peak memory exceeds the machine's is refused before anything is built or written,
// naming the keys that bound it; configs/paper.yaml as checked in passes the check.
TEST_F(NoLostWork, MemoryEstimateRefusesARunThatCannotFit) {
  const std::string dir = base + "/mem";
  const auto r = run("train --config " DTPPO_SOURCE_DIR
                     "/configs/paper.yaml --set sim.episode.max_seconds=36000 "
                     "--set ppo.minibatch_samples=0 --set ppo.chunk_steps=0 --set run.dir=" +
                     dir);
  expect_refusal(r, "ppo.minibatch_samples");
  EXPECT_NE(r.out.find("estimated peak memory"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir));
}

// Options and config values out of range are one-line errors naming the option, exit 2.
TEST_F(NoLostWork, OptionsAndConfigValuesAreValidated) {
  const std::string dir = base + "/opts";
  fs::create_directories(dir);
  spit(dir + "/dup.yaml", "seed: 1\nseed: 2\n");
  spit(dir + "/dup2.yaml", "sim:\n  ctrl_hz: 48\nsim.ctrl_hz: 240\n");
  expect_refusal(run("train --config " + dir + "/dup.yaml --set run.dir=" + dir + "/r"),
                 "duplicate key 'seed'");
  expect_refusal(run("train --config " + dir + "/dup2.yaml --set run.dir=" + dir + "/r"), "duplicate key");
  expect_refusal(run("train --config " + dir + " --set run.dir=" + dir + "/r"), "is a directory");
  expect_refusal(run("train " + quick(dir + "/r") + " --updates -1"), "--updates");
  expect_refusal(run("train " + quick(dir + "/r") + " --set ppo.minibatches=1000"), "ppo.minibatches");
  expect_refusal(run("train " + quick(dir + "/r") + " --set sim.drones=-1"), "sim.drones");
  EXPECT_FALSE(fs::exists(dir + "/r"));
  const std::string blob = base + "/contract/p.blob";
  expect_refusal(run("hil --drop nan --fw host --blob x.blob"), "--drop");
  expect_refusal(run("hil --timeout-s nan --fw host --blob x.blob"), "--timeout-s");
  expect_refusal(run("hil --episodes -1 --fw host --blob x.blob"), "--episodes");
  expect_refusal(run("hil --kill-drone 9@1 --config " + full + "/config.yaml --fw host --blob " + blob),
                 "--kill-drone");
  expect_refusal(run("eval " + ckpt(full) + " --episodes -3"), "--episodes");
  expect_refusal(run("demo --updates -1 --out " + dir + "/demo"), "--updates");
  expect_refusal(run("train " + quick(dir + "/r") + " --set seed=-1"), "seed");
  expect_refusal(run("train " + quick(dir + "/r") + " --set 'sim.arena.size=[1, -1, 3]'"), "sim.arena.size");
  expect_refusal(run("eval " + ckpt(full) + " --maps I-10 --episodes 1 --set threads=0"), "threads");
  expect_refusal(run("eval " + full + " --maps I-10 --episodes 1"), "is a directory");
  expect_refusal(run("sim run --map I-10 --seed -5"), "--seed");
  expect_refusal(run("hil --seed -4 --fw host --blob x.blob"), "--seed");
  expect_refusal(run("bench --suite sim --min-time nan"), "--min-time");
  expect_refusal(run("tune sysid --log " + full + "/metrics.csv --mass nan"), "--mass");
  expect_refusal(run("convert " + ckpt(full) + " -o " + dir + "/p.c --emit c --name 1bad"), "--name");
  EXPECT_FALSE(fs::exists(dir + "/p.c"));
  EXPECT_FALSE(fs::exists(dir + "/r"));
  EXPECT_FALSE(fs::exists(dir + "/demo"));
}

}  // namespace
