#include "tune/reward_search.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <nlopt.hpp>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "dtppo/formats/primitives.h"

namespace dtppo::tune {
namespace {

using nlohmann::json;

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// What the sequence of trial parameters and their results depend on. The
// budget is not part of it: a finished search can be extended.
std::string search_fingerprint(const RewardSearchDef& d) {
  std::ostringstream o;
  o << std::setprecision(17) << "reward-search-v1";
  for (double v : d.lo) o << ' ' << v;
  for (double v : d.hi) o << ' ' << v;
  o << ' ' << d.start.w_trans << ' ' << d.start.w_col << ' ' << d.start.free_reward << ' '
    << d.start.free_distance << ' ' << d.min_w_free << ' ' << d.initial_step << ' ' << d.collision_weight
    << '\n'
    << d.fingerprint;
  const std::string text = o.str();
  return hex64(formats::fnv1a64(formats::kFnv1aOffset, text.data(), text.size()));
}

RewardParams params_of(const double* x) {
  RewardParams p;
  p.w_trans = x[0];
  p.w_col = x[1];
  p.w_free = std::max(0.0, 1.0 - x[0] - x[1]);  // COBYLA may step just outside w_free >= min_w_free
  p.free_reward = x[2];
  p.free_distance = x[3];
  return p;
}

const char* kCsvHeader =
    "trial,w_trans,w_col,w_free,free_reward,free_distance,score,success_rate,abs_r_col,r_trans,r_free,reward,"
    "time_to_goal,train_success_rate,train_mean_reward,failed,seed,seconds,replayed";

json trial_json(const Trial& t, const std::string& fp) {
  const auto& m = t.metrics;
  return json{{"trial", t.index},
              {"w_trans", t.params.w_trans},
              {"w_col", t.params.w_col},
              {"w_free", t.params.w_free},
              {"free_reward", t.params.free_reward},
              {"free_distance", t.params.free_distance},
              {"score", t.score},
              {"success_rate", m.success_rate},
              {"abs_r_col", m.abs_r_col},
              {"r_trans", m.r_trans},
              {"r_free", m.r_free},
              {"reward", m.reward},
              {"time_to_goal", m.time_to_goal},
              {"train_success_rate", m.train_success_rate},
              {"train_mean_reward", m.train_mean_reward},
              {"failed", m.failed},
              {"seed", m.seed},
              {"seconds", m.seconds},
              {"fingerprint", fp}};
}

double number(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw std::runtime_error(where + ": missing field '" + key + "'");
  const auto& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw std::runtime_error(where + ": field '" + key + "' is not a finite number");
  return v.get<double>();
}

Trial trial_from_json(const json& j, const std::string& where) {
  Trial t;
  t.index = static_cast<int>(number(j, "trial", where));
  t.params.w_trans = number(j, "w_trans", where);
  t.params.w_col = number(j, "w_col", where);
  t.params.w_free = number(j, "w_free", where);
  t.params.free_reward = number(j, "free_reward", where);
  t.params.free_distance = number(j, "free_distance", where);
  t.score = number(j, "score", where);
  auto& m = t.metrics;
  m.success_rate = number(j, "success_rate", where);
  m.abs_r_col = number(j, "abs_r_col", where);
  m.r_trans = number(j, "r_trans", where);
  m.r_free = number(j, "r_free", where);
  m.reward = number(j, "reward", where);
  m.time_to_goal = number(j, "time_to_goal", where);
  m.train_success_rate = number(j, "train_success_rate", where);
  m.train_mean_reward = number(j, "train_mean_reward", where);
  m.failed = j.value("failed", false);
  m.seed = static_cast<std::uint64_t>(number(j, "seed", where));
  m.seconds = number(j, "seconds", where);
  t.replayed = true;
  return t;
}

// Reads the finished trials. A last line cut short by a kill is dropped (and
// the file truncated to the complete lines); anything else malformed is an error.
std::vector<Trial> read_log(const std::string& path, const std::string& fp) {
  std::vector<Trial> out;
  if (!std::filesystem::exists(path)) return out;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("tune reward: cannot read log " + path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  in.close();
  bool truncated = false;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string where = path + ":" + std::to_string(i + 1);
    json j = json::parse(lines[i], nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
      if (i + 1 == lines.size()) {  // cut short by a kill
        truncated = true;
        break;
      }
      throw std::runtime_error(where + ": not a JSON line");
    }
    if (!j.is_object()) throw std::runtime_error(where + ": not a JSON object");
    if (!j.contains("fingerprint") || !j.at("fingerprint").is_string())
      throw std::runtime_error(where + ": missing field 'fingerprint'");
    if (j.at("fingerprint").get<std::string>() != fp)
      throw std::runtime_error(where +
                               ": this log belongs to another search (other bounds, start, config or "
                               "trial budgets); use a new --log");
    Trial t = trial_from_json(j, where);
    if (t.index != static_cast<int>(out.size()))
      throw std::runtime_error(where + ": expected trial " + std::to_string(out.size()) + ", found " +
                               std::to_string(t.index));
    out.push_back(t);
  }
  if (truncated) {
    std::ofstream rewrite(path, std::ios::trunc);
    for (const auto& t : out) rewrite << trial_json(t, fp).dump() << "\n";
  }
  return out;
}

void write_csv(const std::string& path, const std::vector<Trial>& trials) {
  std::ofstream o(path, std::ios::trunc);
  o << kCsvHeader << "\n" << std::setprecision(17);
  for (const auto& t : trials) {
    const auto& m = t.metrics;
    o << t.index << ',' << t.params.w_trans << ',' << t.params.w_col << ',' << t.params.w_free << ','
      << t.params.free_reward << ',' << t.params.free_distance << ',' << t.score << ',' << m.success_rate
      << ',' << m.abs_r_col << ',' << m.r_trans << ',' << m.r_free << ',' << m.reward << ',' << m.time_to_goal
      << ',' << m.train_success_rate << ',' << m.train_mean_reward << ',' << (m.failed ? 1 : 0) << ','
      << m.seed << ',' << m.seconds << ',' << (t.replayed ? 1 : 0) << "\n";
  }
}

struct SearchState {
  const RewardSearchDef* def = nullptr;
  const TrialFn* trial = nullptr;
  std::ostream* progress = nullptr;
  std::string fp;
  std::vector<Trial> logged;
  RewardSearchResult result;
  std::exception_ptr error;
};

double objective(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free
  auto& s = *static_cast<SearchState*>(data);
  try {
    const int i = static_cast<int>(s.result.trials.size());
    Trial t;
    t.index = i;
    t.params = params_of(x);
    if (static_cast<std::size_t>(i) < s.logged.size()) {
      const Trial& l = s.logged[static_cast<std::size_t>(i)];
      if (l.params.w_trans != t.params.w_trans || l.params.w_col != t.params.w_col ||
          l.params.free_reward != t.params.free_reward || l.params.free_distance != t.params.free_distance)
        throw std::runtime_error("tune reward: " + s.def->log_path + ": trial " + std::to_string(i) +
                                 " in the log has other parameters than the search asks for now; "
                                 "the log belongs to another search, use a new --log");
      t = l;
      ++s.result.replayed;
    } else {
      t.metrics = (*s.trial)(t.params, i);
      t.score = trial_score(*s.def, t.metrics);
      std::ofstream log(s.def->log_path, std::ios::app);
      log << trial_json(t, s.fp).dump() << "\n" << std::flush;
      if (!log) throw std::runtime_error("tune reward: cannot write log " + s.def->log_path);
    }
    s.result.trials.push_back(t);
    write_csv(s.def->log_path + ".csv", s.result.trials);
    if (s.progress) {
      std::ostringstream o;
      o << std::fixed << std::setprecision(4) << "trial " << i + 1 << "/" << s.def->trials
        << (t.replayed ? " (from log)" : "") << "  w_trans " << t.params.w_trans << "  w_col "
        << t.params.w_col << "  w_free " << t.params.w_free << "  r_free " << t.params.free_reward
        << "  free_dist " << t.params.free_distance << "  ->  score " << t.score << "  success "
        << 100 * t.metrics.success_rate << "%  collisions " << std::setprecision(2) << t.metrics.abs_r_col
        << std::setprecision(1) << "  " << t.metrics.seconds << " s\n";
      *s.progress << o.str() << std::flush;
    }
    return -t.score;  // NLopt minimises
  } catch (...) {
    s.error = std::current_exception();
    throw nlopt::forced_stop();
  }
}

double constraint_w_free(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;
  const auto& s = *static_cast<const SearchState*>(data);
  return x[0] + x[1] + s.def->min_w_free - 1.0;  // <= 0  <=>  w_free >= min_w_free
}

std::string result_text(nlopt::result r) {
  switch (r) {
    case nlopt::MAXEVAL_REACHED: return "trial budget reached";
    case nlopt::XTOL_REACHED: return "step below the parameter tolerance";
    case nlopt::FTOL_REACHED: return "score change below the tolerance";
    case nlopt::SUCCESS: return "converged";
    case nlopt::FORCED_STOP: return "stopped";
    case nlopt::ROUNDOFF_LIMITED: return "roundoff limited";
    default: return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

}  // namespace

const std::vector<std::string>& reward_search_names() {
  static const std::vector<std::string> names = {"w_trans", "w_col", "free_reward", "free_distance"};
  return names;
}

void validate(const RewardSearchDef& d) {
  const auto& names = reward_search_names();
  if (d.lo.size() != names.size() || d.hi.size() != names.size())
    throw std::invalid_argument(
        "tune reward: bounds need one value per parameter (w_trans, w_col, "
        "free_reward, free_distance)");
  const double x0[4] = {d.start.w_trans, d.start.w_col, d.start.free_reward, d.start.free_distance};
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!std::isfinite(d.lo[i]) || !std::isfinite(d.hi[i]) || !(d.lo[i] < d.hi[i]))
      throw std::invalid_argument("tune reward: bound " + names[i] + " must be lo < hi, both finite (got " +
                                  std::to_string(d.lo[i]) + ":" + std::to_string(d.hi[i]) + ")");
    if (d.lo[i] < 0) throw std::invalid_argument("tune reward: bound " + names[i] + " must be >= 0");
    if (!(x0[i] >= d.lo[i] && x0[i] <= d.hi[i]))
      throw std::invalid_argument("tune reward: the start " + names[i] + " = " + std::to_string(x0[i]) +
                                  " is outside its bounds");
  }
  if (d.hi[3] <= 0) throw std::invalid_argument("tune reward: free_distance must be allowed above 0");
  if (!(d.min_w_free >= 0 && d.min_w_free < 1))
    throw std::invalid_argument("tune reward: min_w_free must be in [0, 1)");
  if (d.lo[0] + d.lo[1] + d.min_w_free > 1)
    throw std::invalid_argument("tune reward: the bounds leave no w_trans + w_col <= 1 - min_w_free");
  if (d.start.w_trans + d.start.w_col + d.min_w_free > 1 + 1e-12)
    throw std::invalid_argument("tune reward: the start has w_free = 1 - w_trans - w_col below min_w_free");
  if (d.trials <= 0)
    throw std::invalid_argument("tune reward: the trial budget must be positive (got " +
                                std::to_string(d.trials) + ")");
  if (!(d.initial_step > 0 && d.initial_step <= 1))
    throw std::invalid_argument("tune reward: initial_step must be in (0, 1] of each range");
  if (!(d.collision_weight >= 0) || !std::isfinite(d.collision_weight))
    throw std::invalid_argument("tune reward: collision weight must be >= 0");
  if (d.log_path.empty()) throw std::invalid_argument("tune reward: a log path is needed");
}

double trial_score(const RewardSearchDef& def, const TrialMetrics& m) {
  if (m.failed || !std::isfinite(m.success_rate) || !std::isfinite(m.abs_r_col)) return kFailedScore;
  return m.success_rate - def.collision_weight * m.abs_r_col;
}

RewardSearchResult run_reward_search(const RewardSearchDef& def, const TrialFn& trial,
                                     std::ostream* progress) {
  validate(def);
  SearchState s;
  s.def = &def;
  s.trial = &trial;
  s.progress = progress;
  s.fp = search_fingerprint(def);
  s.logged = read_log(def.log_path, s.fp);
  if (progress && !s.logged.empty())
    *progress << "tune reward: " << s.logged.size() << " finished trial(s) in " << def.log_path
              << " are replayed, not trained again\n";

  nlopt::opt opt(nlopt::LN_COBYLA, 4);
  opt.set_lower_bounds(def.lo);
  opt.set_upper_bounds(def.hi);
  opt.set_min_objective(objective, &s);
  opt.add_inequality_constraint(constraint_w_free, &s, 0.0);
  std::vector<double> step(4);
  for (std::size_t i = 0; i < 4; ++i) step[i] = def.initial_step * (def.hi[i] - def.lo[i]);
  opt.set_initial_step(step);
  opt.set_xtol_abs(1e-4);
  opt.set_maxeval(def.trials);
  std::vector<double> x = {def.start.w_trans, def.start.w_col, def.start.free_reward,
                           def.start.free_distance};
  double f = 0;
  nlopt::result r = nlopt::FAILURE;
  try {
    r = opt.optimize(x, f);
  } catch (const nlopt::forced_stop&) {
    r = nlopt::FORCED_STOP;
  } catch (const nlopt::roundoff_limited&) {
    r = nlopt::ROUNDOFF_LIMITED;
  }
  if (s.error) std::rethrow_exception(s.error);
  s.result.stop_reason = result_text(r);
  for (std::size_t i = 0; i < s.result.trials.size(); ++i)
    if (s.result.best < 0 ||
        s.result.trials[i].score > s.result.trials[static_cast<std::size_t>(s.result.best)].score)
      s.result.best = static_cast<int>(i);
  return std::move(s.result);
}

}  // namespace dtppo::tune
