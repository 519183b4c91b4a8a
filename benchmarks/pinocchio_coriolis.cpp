// Times Pinocchio's C++ computeCoriolisMatrix against crba on one URDF, in one run
// (benchmarks/bench_coriolis.py builds it with the flags of the pin wheel's CMake package).
//
//   pinocchio_coriolis URDF [--blocks B] [--block-ms T] [--seed S]
//       Timing: the two functions in alternating blocks of about T ms; one JSON line with the
//       median, min and max ns per call of each.
//   pinocchio_coriolis URDF --fixed coriolis|mass_matrix N [--seed S]
//       For callgrind: the same start-up, then exactly N calls of one function.
//
// Inputs: 16 sets, q from randomConfiguration within the joint limits clipped to [-pi, pi],
// dq uniform in [-1, 1] (std::srand(seed)); one coefficient per call goes into a volatile sink.

#include <pinocchio/parsers/urdf.hpp>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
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
  volatile double g_sink = 0.0;
  double g_acc = 0.0;

  [[noreturn]] void die(const std::string & message)
  {
    std::fprintf(stderr, "pinocchio_coriolis: %s\n", message.c_str());
    std::exit(2);
  }

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data;
    std::vector<Eigen::VectorXd> q, dq;

    void call(int which, long i)
    {
      const long s = i & (kSets - 1);
      if (which)
        g_acc += pinocchio::crba(model, data, q[s])(0, model.nv - 1);
      else
        g_acc += pinocchio::computeCoriolisMatrix(model, data, q[s], dq[s])(model.nv - 1, 0);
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
} // namespace

int main(int argc, char ** argv)
{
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
      const std::string f = argv[i + 1];
      fixed = f == "mass_matrix" ? 1 : f == "coriolis" ? 0 : -2;
      fixed_calls = std::atol(argv[i + 2]);
      i += 2;
    }
    else if ((arg == "--blocks" || arg == "--block-ms" || arg == "--seed") && i + 1 < argc)
    {
      const char * v = argv[++i];
      if (arg == "--blocks")
        blocks = std::atoi(v);
      else if (arg == "--block-ms")
        block_ms = std::atof(v);
      else
        seed = static_cast<unsigned>(std::strtoul(v, nullptr, 10));
    }
    else if (!arg.empty() && arg[0] != '-' && urdf.empty())
      urdf = arg;
    else
      die("usage: pinocchio_coriolis URDF [--blocks B] [--block-ms T] [--seed S] "
          "[--fixed coriolis|mass_matrix N]");
  }
  if (urdf.empty() || fixed == -2 || blocks < 1 || block_ms <= 0.0)
    die("usage: pinocchio_coriolis URDF [--blocks B] [--block-ms T] [--seed S] "
        "[--fixed coriolis|mass_matrix N]");

  Bench b;
  pinocchio::urdf::buildModel(urdf, b.model);
  b.data = pinocchio::Data(b.model);
  std::srand(seed);
  const Eigen::VectorXd lower = b.model.lowerPositionLimit.cwiseMax(-M_PI);
  const Eigen::VectorXd upper = b.model.upperPositionLimit.cwiseMin(M_PI);
  for (long s = 0; s < kSets; ++s)
  {
    b.q.push_back(pinocchio::randomConfiguration(b.model, lower, upper));
    b.dq.push_back(Eigen::VectorXd::Random(b.model.nv));
  }

  if (fixed >= 0)
  {
    for (long i = 0; i < fixed_calls; ++i)
      b.call(fixed, i);
    g_sink = g_acc;
    std::printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", fixed_calls);
    return 0;
  }
  long calls[2];
  for (int w = 0; w < 2; ++w)
  {
    long c = 1;
    while (b.block(w, c) * static_cast<double>(c) < block_ms * 1e6 / 8.0 && c < (1L << 40))
      c *= 2;
    calls[w] = std::max(1L, static_cast<long>(block_ms * 1e6 / b.block(w, c)));
  }
  std::vector<double> t[2];
  for (int k = 0; k < blocks; ++k)
    for (int w = 0; w < 2; ++w)
      t[w].push_back(b.block(w, calls[w]));
  std::printf("{\"nq\": %d, \"nv\": %d", b.model.nq, b.model.nv);
  for (int w = 0; w < 2; ++w)
  {
    std::sort(t[w].begin(), t[w].end());
    std::printf(", \"%s\": {\"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
                "\"ns_per_call_max\": %.3f}",
                w ? "mass_matrix" : "coriolis", t[w][blocks / 2], t[w][0], t[w][blocks - 1]);
  }
  std::printf(", \"checksum\": %.17g}\n", g_acc);
  return 0;
}
