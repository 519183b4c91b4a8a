// Times Pinocchio's C++ pinocchio::computeJointTorqueRegressor and pinocchio::rnea on one URDF.
//
// Built and run by benchmarks/harness.py (which supplies the compile flags Pinocchio's CMake
// package exports). Usage:
//
//   pinocchio_regressor URDF [--blocks B] [--block-ms T] [--seed S]
//       Timing mode: for each function, picks N calls so that a block takes about T ms
//       (default 20), runs B blocks (default 21) and prints one JSON line with the median,
//       min and max ns per call over the blocks.
//
//   pinocchio_regressor URDF --fixed {regressor|rnea} N [--seed S]
//       Fixed mode (for callgrind): the same start-up, then exactly N calls of one function and
//       no timing or calibration. Instructions per call follow from two runs as
//       (count(N2) - count(N1)) / (N2 - N1), which cancels the start-up cost.
//
// Inputs: kInputSets random (q, v, a) triples drawn once at start-up with std::srand(seed)
// (Pinocchio's randomConfiguration and Eigen's setRandom both use std::rand); q is uniform within
// the joint limits clipped to [-pi, pi], v and a uniform in [-1, 1]. Call i uses set
// i % kInputSets, so consecutive calls see different inputs and nothing can be hoisted out of the
// loop; one coefficient of each result is summed into a volatile sink.

#include <pinocchio/parsers/urdf.hpp>

#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

namespace
{
  constexpr long kInputSets = 16; // power of two: call i uses set i & (kInputSets - 1)

  volatile double g_sink = 0.0;

  struct Inputs
  {
    Eigen::VectorXd q, v, a;
  };

  struct Options
  {
    std::string urdf;
    int blocks = 21;
    double block_ms = 20.0;
    unsigned seed = 42;
    std::string fixed_function; // empty: timing mode
    long fixed_calls = 0;
  };

  struct Stats
  {
    long calls_per_block = 0;
    double median_ns = 0.0, min_ns = 0.0, max_ns = 0.0;
  };

  [[noreturn]] void die(const std::string & message)
  {
    std::fprintf(stderr, "pinocchio_regressor: %s\n", message.c_str());
    std::exit(2);
  }

  Options parse_args(int argc, char ** argv)
  {
    Options opt;
    for (int i = 1; i < argc; ++i)
    {
      const std::string arg = argv[i];
      auto value = [&](int k) -> const char * {
        if (i + k >= argc)
          die("missing value after " + arg);
        return argv[i + k];
      };
      if (arg == "--blocks")
        opt.blocks = std::atoi(value(1)), ++i;
      else if (arg == "--block-ms")
        opt.block_ms = std::atof(value(1)), ++i;
      else if (arg == "--seed")
        opt.seed = static_cast<unsigned>(std::strtoul(value(1), nullptr, 10)), ++i;
      else if (arg == "--fixed")
      {
        opt.fixed_function = value(1);
        opt.fixed_calls = std::atol(value(2));
        i += 2;
      }
      else if (!arg.empty() && arg[0] == '-')
        die("unknown option " + arg);
      else if (opt.urdf.empty())
        opt.urdf = arg;
      else
        die("more than one URDF given");
    }
    if (opt.urdf.empty())
      die("usage: pinocchio_regressor URDF [--blocks B] [--block-ms T] [--seed S] "
          "[--fixed regressor|rnea N]");
    if (opt.blocks < 1 || opt.block_ms <= 0.0)
      die("--blocks must be >= 1 and --block-ms > 0");
    if (!opt.fixed_function.empty() && opt.fixed_function != "regressor"
        && opt.fixed_function != "rnea")
      die("--fixed takes 'regressor' or 'rnea', not '" + opt.fixed_function + "'");
    if (!opt.fixed_function.empty() && opt.fixed_calls < 0)
      die("--fixed call count must be >= 0");
    return opt;
  }

  std::vector<Inputs> make_inputs(const pinocchio::Model & model, unsigned seed)
  {
    std::srand(seed);
    // Finite bounds for randomConfiguration: joint limits clipped to [-pi, pi] (URDF continuous
    // joints have infinite limits; rotations ignore the bounds anyway).
    const Eigen::VectorXd lower = model.lowerPositionLimit.cwiseMax(-M_PI);
    const Eigen::VectorXd upper = model.upperPositionLimit.cwiseMin(M_PI);
    std::vector<Inputs> sets(kInputSets);
    for (Inputs & in : sets)
    {
      in.q.resize(model.nq);
      pinocchio::randomConfiguration(model, lower, upper, in.q);
      in.v = Eigen::VectorXd::Random(model.nv);
      in.a = Eigen::VectorXd::Random(model.nv);
    }
    return sets;
  }

  double now_ns()
  {
    using clock = std::chrono::steady_clock;
    return std::chrono::duration<double, std::nano>(clock::now().time_since_epoch()).count();
  }

  // Runs `calls` calls of f(i) and returns the elapsed ns per call.
  template<typename F>
  double block_ns_per_call(F & f, long calls)
  {
    const double t0 = now_ns();
    for (long i = 0; i < calls; ++i)
      f(i);
    return (now_ns() - t0) / static_cast<double>(calls);
  }

  template<typename F>
  Stats time_function(F & f, const Options & opt)
  {
    const double target_ns = opt.block_ms * 1e6;
    // Calibrate: double N until a block takes at least 1/8 of the target, then scale.
    long calls = 1;
    double per_call = block_ns_per_call(f, calls);
    while (per_call * static_cast<double>(calls) < target_ns / 8.0 && calls < (1L << 40))
    {
      calls *= 2;
      per_call = block_ns_per_call(f, calls);
    }
    calls = std::max(1L, static_cast<long>(target_ns / per_call));
    block_ns_per_call(f, calls); // warm-up block at the final size

    std::vector<double> samples(static_cast<size_t>(opt.blocks));
    for (double & s : samples)
      s = block_ns_per_call(f, calls);
    std::sort(samples.begin(), samples.end());
    Stats st;
    st.calls_per_block = calls;
    st.median_ns = samples[samples.size() / 2];
    st.min_ns = samples.front();
    st.max_ns = samples.back();
    return st;
  }

  std::string json_string(const std::string & s)
  {
    std::string out = "\"";
    for (const char c : s)
    {
      if (c == '"' || c == '\\')
        out += '\\', out += c;
      else if (static_cast<unsigned char>(c) < 0x20)
      {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
        out += buf;
      }
      else
        out += c;
    }
    return out + "\"";
  }

  std::string json_stats(const Stats & st)
  {
    char buf[256];
    std::snprintf(
      buf, sizeof buf,
      "{\"calls_per_block\": %ld, \"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
      "\"ns_per_call_max\": %.3f}",
      st.calls_per_block, st.median_ns, st.min_ns, st.max_ns);
    return buf;
  }
} // namespace

int main(int argc, char ** argv)
{
  const Options opt = parse_args(argc, argv);

  pinocchio::Model model;
  try
  {
    pinocchio::urdf::buildModel(opt.urdf, model);
  }
  catch (const std::exception & e)
  {
    die("cannot load URDF " + opt.urdf + ": " + e.what());
  }
  pinocchio::Data data(model);
  const std::vector<Inputs> inputs = make_inputs(model, opt.seed);

  double acc = 0.0;
  auto regressor = [&](long i) {
    const Inputs & in = inputs[static_cast<size_t>(i & (kInputSets - 1))];
    const Eigen::MatrixXd & Y =
      pinocchio::computeJointTorqueRegressor(model, data, in.q, in.v, in.a);
    acc += Y(0, Y.cols() - 1);
  };
  auto rnea = [&](long i) {
    const Inputs & in = inputs[static_cast<size_t>(i & (kInputSets - 1))];
    const Eigen::VectorXd & tau = pinocchio::rnea(model, data, in.q, in.v, in.a);
    acc += tau[0];
  };

  // One call of each up front, in both modes, so the start-up cost is identical whichever
  // function is then run, and to report the regressor's shape.
  regressor(0);
  rnea(0);
  const long y_rows = data.jointTorqueRegressor.rows();
  const long y_cols = data.jointTorqueRegressor.cols();

  std::string header = "{\"tool\": \"pinocchio\", \"pinocchio_version\": "
                       + json_string(PINOCCHIO_VERSION) + ", \"urdf\": " + json_string(opt.urdf)
                       + ", \"model\": " + json_string(model.name)
                       + ", \"nq\": " + std::to_string(model.nq)
                       + ", \"nv\": " + std::to_string(model.nv)
                       + ", \"njoints\": " + std::to_string(model.njoints - 1)
                       + ", \"regressor_shape\": [" + std::to_string(y_rows) + ", "
                       + std::to_string(y_cols) + "], \"seed\": " + std::to_string(opt.seed);

  if (!opt.fixed_function.empty())
  {
    if (opt.fixed_function == "regressor")
      for (long i = 0; i < opt.fixed_calls; ++i)
        regressor(i);
    else
      for (long i = 0; i < opt.fixed_calls; ++i)
        rnea(i);
    g_sink = acc;
    std::printf(
      "%s, \"mode\": \"fixed\", \"function\": %s, \"calls\": %ld, \"checksum\": %.17g}\n",
      header.c_str(), json_string(opt.fixed_function).c_str(), opt.fixed_calls, acc);
    return 0;
  }

  const Stats st_regressor = time_function(regressor, opt);
  g_sink = acc;
  const Stats st_rnea = time_function(rnea, opt);
  g_sink = acc;
  std::printf(
    "%s, \"mode\": \"timing\", \"blocks\": %d, \"block_ms\": %.3f, \"regressor\": %s, "
    "\"rnea\": %s, \"checksum\": %.17g}\n",
    header.c_str(), opt.blocks, opt.block_ms, json_stats(st_regressor).c_str(),
    json_stats(st_rnea).c_str(), acc);
  return 0;
}
