// The reward search library with a synthetic trial (no training): the trial
// log, resumption by replay (no logged trial runs again), a kill mid-write,
// logs of another search, and bad definitions.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../support/run_dtppo.h"
#include "tune/reward_search.h"

namespace fs = std::filesystem;
using namespace dtppo::tune;

namespace {

// A smooth score with its optimum inside the bounds, away from the paper's point.
TrialMetrics synthetic(const RewardParams& p, int) {
  TrialMetrics m;
  m.success_rate = 0.9 - std::pow(p.w_trans - 0.6, 2) - std::pow(p.w_col - 0.2, 2) -
                   std::pow(p.free_reward - 0.08, 2) - 0.1 * std::pow(p.free_distance - 0.5, 2);
  m.abs_r_col = 2.0 + p.w_trans;
  m.seed = 7;
  return m;
}

RewardSearchDef def_for(const std::string& log, int trials) {
  RewardSearchDef d = DefaultRewardSearchDef();
  d.log_path = log;
  d.trials = trials;
  d.fingerprint = "test";
  return d;
}

using dtppo_test::lines_of;

std::string fresh(const std::string& name) {
  const auto p = fs::temp_directory_path() / name;
  fs::remove(p);
  fs::remove(p.string() + ".csv");
  return p.string();
}

TEST(RewardSearch, LogsEveryTrialAndImprovesOnThePaperStart) {
  const std::string log = fresh("dtppo_rs_full.jsonl");
  int calls = 0;
  const auto r = run_reward_search(
      def_for(log, 20),
      [&](const RewardParams& p, int i) {
        ++calls;
        return synthetic(p, i);
      },
      nullptr);
  ASSERT_EQ(r.trials.size(), 20u);
  EXPECT_EQ(calls, 20);
  EXPECT_EQ(r.replayed, 0);
  // Trial 0 is the start: the paper's weights.
  EXPECT_EQ(r.trials[0].params.w_trans, 0.45);
  EXPECT_EQ(r.trials[0].params.w_col, 0.30);
  EXPECT_NEAR(r.trials[0].params.w_free, 0.25, 1e-15);
  EXPECT_GT(r.trials[static_cast<std::size_t>(r.best)].score, r.trials[0].score + 0.01);
  for (const auto& t : r.trials) {
    EXPECT_NEAR(t.params.w_trans + t.params.w_col + t.params.w_free, 1.0, 1e-9);
    EXPECT_GE(t.params.w_free, 0.05 - 1e-6);  // the constraint (COBYLA may graze it)
  }
  const auto lines = lines_of(log);
  ASSERT_EQ(lines.size(), 20u);
  for (const char* key : {"\"w_trans\"", "\"w_col\"", "\"w_free\"", "\"free_reward\"", "\"free_distance\"",
                          "\"score\"", "\"success_rate\"", "\"abs_r_col\"", "\"seed\"", "\"fingerprint\""})
    EXPECT_NE(lines[0].find(key), std::string::npos) << key;
  EXPECT_EQ(lines_of(log + ".csv").size(), 21u);  // header + trials
}

TEST(RewardSearch, ResumeReplaysTheLogAndRunsOnlyTheMissingTrials) {
  const std::string full_log = fresh("dtppo_rs_ref.jsonl"), log = fresh("dtppo_rs_resume.jsonl");
  const auto full = run_reward_search(def_for(full_log, 12), synthetic, nullptr);
  // A run killed after 5 trials, in the middle of writing the 6th line.
  auto lines = lines_of(full_log);
  {
    std::ofstream o(log);
    for (int i = 0; i < 5; ++i) o << lines[static_cast<std::size_t>(i)] << "\n";
    o << lines[5].substr(0, lines[5].size() / 2);
  }
  std::vector<int> ran;
  const auto resumed = run_reward_search(
      def_for(log, 12),
      [&](const RewardParams& p, int i) {
        ran.push_back(i);
        return synthetic(p, i);
      },
      nullptr);
  EXPECT_EQ(resumed.replayed, 5);
  ASSERT_EQ(ran.size(), 7u);
  EXPECT_EQ(ran.front(), 5);
  ASSERT_EQ(resumed.trials.size(), full.trials.size());
  for (std::size_t i = 0; i < full.trials.size(); ++i) {
    EXPECT_EQ(resumed.trials[i].params.w_trans, full.trials[i].params.w_trans) << i;
    EXPECT_EQ(resumed.trials[i].params.free_distance, full.trials[i].params.free_distance) << i;
    EXPECT_EQ(resumed.trials[i].score, full.trials[i].score) << i;
  }
  EXPECT_EQ(lines_of(log), lines_of(full_log));  // the same log, line for line
  // A finished search resumed again trains nothing; a larger budget extends it.
  int more = 0;
  const auto again = run_reward_search(
      def_for(log, 12),
      [&](const RewardParams& p, int i) {
        ++more;
        return synthetic(p, i);
      },
      nullptr);
  EXPECT_EQ(more, 0);
  EXPECT_EQ(again.replayed, 12);
  const auto extended = run_reward_search(
      def_for(log, 15),
      [&](const RewardParams& p, int i) {
        ++more;
        return synthetic(p, i);
      },
      nullptr);
  EXPECT_EQ(more, 3);
  EXPECT_EQ(extended.trials.size(), 15u);
}

std::string error_of(const RewardSearchDef& d) {
  try {
    run_reward_search(d, synthetic, nullptr);
  } catch (const std::exception& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << "one line: " << m;
    return m;
  }
  return "no error";
}

TEST(RewardSearch, ALogOfAnotherSearchOrABrokenLogIsAnError) {
  const std::string log = fresh("dtppo_rs_other.jsonl");
  run_reward_search(def_for(log, 6), synthetic, nullptr);
  RewardSearchDef other = def_for(log, 6);
  other.fingerprint = "another config";
  EXPECT_NE(error_of(other).find("another search"), std::string::npos) << error_of(other);
  other = def_for(log, 6);
  other.hi[0] = 0.8;
  EXPECT_NE(error_of(other).find("another search"), std::string::npos);

  auto lines = lines_of(log);
  {  // a broken line that is not the last one
    std::ofstream o(log, std::ios::trunc);
    o << lines[0] << "\n{not json\n" << lines[2] << "\n";
  }
  EXPECT_NE(error_of(def_for(log, 6)).find("not a JSON line"), std::string::npos);
  {  // a missing column and a NaN score (JSON null)
    std::string l = lines[0];
    const auto k = l.find("\"score\":");
    const auto end = l.find(',', k);
    std::ofstream o(log, std::ios::trunc);
    o << l.substr(0, k) + "\"score\":null" + l.substr(end) << "\n";
  }
  EXPECT_NE(error_of(def_for(log, 6)).find("'score' is not a finite number"), std::string::npos)
      << error_of(def_for(log, 6));
  {
    std::string l = lines[0];
    const auto k = l.find("\"w_col\":");
    const auto end = l.find(',', k);
    std::ofstream o(log, std::ios::trunc);
    o << l.substr(0, k) + l.substr(end + 1) << "\n";
  }
  EXPECT_NE(error_of(def_for(log, 6)).find("missing field 'w_col'"), std::string::npos);
}

TEST(RewardSearch, BadDefinitionsAreOneLineErrors) {
  const std::string log = fresh("dtppo_rs_bad.jsonl");
  auto d = def_for(log, 0);
  EXPECT_NE(error_of(d).find("budget must be positive"), std::string::npos) << error_of(d);
  d = def_for(log, 5);
  d.lo[1] = 0.7;  // lo > hi
  EXPECT_NE(error_of(d).find("w_col must be lo < hi"), std::string::npos) << error_of(d);
  d = def_for(log, 5);
  d.hi[2] = std::nan("");
  EXPECT_NE(error_of(d).find("free_reward"), std::string::npos);
  d = def_for(log, 5);
  d.lo[0] = 0.5;  // the paper's 0.45 is outside
  EXPECT_NE(error_of(d).find("outside its bounds"), std::string::npos);
  d = def_for(log, 5);
  d.lo = {0.1, 0.2};
  EXPECT_NE(error_of(d).find("one value per parameter"), std::string::npos);
  d = def_for(log, 5);
  d.log_path.clear();
  EXPECT_NE(error_of(d).find("log path"), std::string::npos);
  EXPECT_FALSE(fs::exists(log));  // nothing ran
}

TEST(RewardSearch, AFailedTrialScoresLowAndIsLogged) {
  const std::string log = fresh("dtppo_rs_failed.jsonl");
  const auto r = run_reward_search(
      def_for(log, 6),
      [](const RewardParams& p, int i) {
        TrialMetrics m = synthetic(p, i);
        m.failed = i == 2;
        return m;
      },
      nullptr);
  EXPECT_EQ(r.trials[2].score, kFailedScore);
  EXPECT_NE(r.best, 2);
  EXPECT_NE(lines_of(log)[2].find("\"failed\":true"), std::string::npos);
}

}  // namespace
