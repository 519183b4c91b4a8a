// Times Pinocchio's C++ aba, computeRNEADerivatives, computeABADerivatives (and crba, rnea for
// scale) on one URDF, in one run (benchmarks/bench_dynamics.py builds it with the flags of
// the pin wheel's CMake package).
//
//   pinocchio_dynamics URDF [--blocks B] [--block-ms T] [--seed S]
//       Timing: the functions in alternating blocks of about T ms; one JSON line with the
//       median, min and max ns per call of each.
//   pinocchio_dynamics URDF --fixed LABEL N [--seed S]
//       For callgrind: the same start-up, then exactly N calls of one function.
//
// Inputs: 16 sets, q from randomConfiguration within the joint limits clipped to [-pi, pi],
// v, a and tau uniform in [-1, 1] (std::srand(seed)); one coefficient per call goes into a
// volatile sink.

#include <pinocchio/parsers/urdf.hpp>

#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace
{
  constexpr long kSets = 16;
  constexpr int kLabels = 5;
  const char * const kNames[kLabels] = {"aba", "rnea_derivatives", "aba_derivatives", "crba",
                                        "rnea"};
  volatile double g_sink = 0.0;
  double g_acc = 0.0;

  [[noreturn]] void die(const std::string & message)
  {
    std::fprintf(stderr, "pinocchio_dynamics: %s\n", message.c_str());
    std::exit(2);
  }

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data;
    std::vector<Eigen::VectorXd> q, v, a, tau;

    void call(int which, long i)
    {
      const long s = i & (kSets - 1);
      const int n = model.nv - 1;
      switch (which)
      {
      case 0:
        g_acc += pinocchio::aba(model, data, q[s], v[s], tau[s])(n);
        break;
      case 1:
        pinocchio::computeRNEADerivatives(model, data, q[s], v[s], a[s]);
        g_acc += data.dtau_dq(n, 0) + data.dtau_dv(n, 0);
        break;
      case 2:
        pinocchio::computeABADerivatives(model, data, q[s], v[s], tau[s]);
        g_acc += data.ddq_dq(n, 0) + data.ddq_dv(n, 0) + data.Minv(0, n);
        break;
      case 3:
        g_acc += pinocchio::crba(model, data, q[s])(0, n);
        break;
      default:
        g_acc += pinocchio::rnea(model, data, q[s], v[s], a[s])(n);
      }
    }

    double block(int which, long calls)
    {
      const auto t0 = std::chrono::steady_clock::now();
      for (long i = 0; i < calls; ++i)
        call(which, i);
      g_sink = g_acc;
      const std::chrono::duration<double, std::nano> dt = std::chrono::steady_clock::now() - t0;
      return dt.count() / static_cast<double>(calls);
    }
  };

  int label_index(const std::string & name)
  {
    for (int k = 0; k < kLabels; ++k)
      if (name == kNames[k])
        return k;
    return -2;
  }
} // namespace

int main(int argc, char ** argv)
{
  const char * usage = "usage: pinocchio_dynamics URDF [--blocks B] [--block-ms T] [--seed S] "
                       "[--fixed aba|rnea_derivatives|aba_derivatives|crba|rnea N]";
  std::string urdf;
  int blocks = 21, fixed = -1;
  double block_ms = 20.0;
  unsigned seed = 42;
  long fixed_calls = 0;
  for (int i = 1; i < argc; ++i)
  {
    const std::string arg = argv[i];
    if (arg == "--fixed" && i + 2 < argc)
    {
      fixed = label_index(argv[i + 1]);
      fixed_calls = std::atol(argv[i + 2]);
      i += 2;
    }
    else if ((arg == "--blocks" || arg == "--block-ms" || arg == "--seed") && i + 1 < argc)
    {
      const char * val = argv[++i];
      if (arg == "--blocks")
        blocks = std::atoi(val);
      else if (arg == "--block-ms")
        block_ms = std::atof(val);
      else
        seed = static_cast<unsigned>(std::strtoul(val, nullptr, 10));
    }
    else if (!arg.empty() && arg[0] != '-' && urdf.empty())
      urdf = arg;
    else
      die(usage);
  }
  if (urdf.empty() || fixed == -2 || blocks < 1 || block_ms <= 0.0)
    die(usage);

  Bench b;
  pinocchio::urdf::buildModel(urdf, b.model);
  b.data = pinocchio::Data(b.model);
  std::srand(seed);
  const Eigen::VectorXd lower = b.model.lowerPositionLimit.cwiseMax(-M_PI);
  const Eigen::VectorXd upper = b.model.upperPositionLimit.cwiseMin(M_PI);
  for (long s = 0; s < kSets; ++s)
  {
    b.q.push_back(pinocchio::randomConfiguration(b.model, lower, upper));
    b.v.push_back(Eigen::VectorXd::Random(b.model.nv));
    b.a.push_back(Eigen::VectorXd::Random(b.model.nv));
    b.tau.push_back(Eigen::VectorXd::Random(b.model.nv));
  }

  if (fixed >= 0)
  {
    for (long i = 0; i < fixed_calls; ++i)
      b.call(fixed, i);
    g_sink = g_acc;
    std::printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", fixed_calls);
    return 0;
  }
  long calls[kLabels];
  for (int w = 0; w < kLabels; ++w)
  {
    long c = 1;
    while (b.block(w, c) * static_cast<double>(c) < block_ms * 1e6 / 8.0 && c < (1L << 40))
      c *= 2;
    calls[w] = std::max(1L, static_cast<long>(block_ms * 1e6 / b.block(w, c)));
  }
  std::vector<double> t[kLabels];
  for (int k = 0; k < blocks; ++k)
    for (int w = 0; w < kLabels; ++w)
      t[w].push_back(b.block(w, calls[w]));
  std::printf("{\"nq\": %d, \"nv\": %d", b.model.nq, b.model.nv);
  for (int w = 0; w < kLabels; ++w)
  {
    std::sort(t[w].begin(), t[w].end());
    std::printf(", \"%s\": {\"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
                "\"ns_per_call_max\": %.3f}",
                kNames[w], t[w][blocks / 2], t[w][0], t[w][blocks - 1]);
  }
  std::printf(", \"checksum\": %.17g}\n", g_acc);
  return 0;
}
