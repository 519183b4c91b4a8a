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

#include <cmath>
#include <string>
#include <vector>

#include "bench_blocks.h"

namespace
{
  constexpr long kSets = 16;
  constexpr int kLabels = 5;
  const char * const kNames[kLabels] = {"aba", "rnea_derivatives", "aba_derivatives", "crba",
                                        "rnea"};
  const char * const kUsage = "usage: pinocchio_dynamics URDF [--blocks B] [--block-ms T] "
                              "[--seed S] [--fixed aba|rnea_derivatives|aba_derivatives|crba|rnea N]";

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data;
    std::vector<Eigen::VectorXd> q, v, a, tau;
  } g_bench;

  void call(int which, long i)
  {
    Bench & b = g_bench;
    const long s = i & (kSets - 1);
    const int n = b.model.nv - 1;
    switch (which)
    {
    case 0:
      bench_acc += pinocchio::aba(b.model, b.data, b.q[s], b.v[s], b.tau[s])(n);
      break;
    case 1:
      pinocchio::computeRNEADerivatives(b.model, b.data, b.q[s], b.v[s], b.a[s]);
      bench_acc += b.data.dtau_dq(n, 0) + b.data.dtau_dv(n, 0);
      break;
    case 2:
      pinocchio::computeABADerivatives(b.model, b.data, b.q[s], b.v[s], b.tau[s]);
      bench_acc += b.data.ddq_dq(n, 0) + b.data.ddq_dv(n, 0) + b.data.Minv(0, n);
      break;
    case 3:
      bench_acc += pinocchio::crba(b.model, b.data, b.q[s])(0, n);
      break;
    default:
      bench_acc += pinocchio::rnea(b.model, b.data, b.q[s], b.v[s], b.a[s])(n);
    }
  }
} // namespace

int main(int argc, char ** argv)
{
  if (argc < 2 || argv[1][0] == '-')
    bench_die("pinocchio_dynamics", kUsage, nullptr);
  bench_options o;
  bench_parse(argc, argv, 2, "pinocchio_dynamics", &o);
  const int fixed = o.fixed ? bench_find(o.fixed, kLabels, kNames) : -1;
  if (o.fixed && fixed < 0)
    bench_die("pinocchio_dynamics", kUsage, nullptr);

  Bench & b = g_bench;
  pinocchio::urdf::buildModel(argv[1], b.model);
  b.data = pinocchio::Data(b.model);
  std::srand(static_cast<unsigned>(o.seed));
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
    bench_fixed(call, fixed, o.fixed_calls);
    std::printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", o.fixed_calls);
    return 0;
  }
  std::printf("{\"nq\": %d, \"nv\": %d", b.model.nq, b.model.nv);
  bench_timing(call, kLabels, kNames, &o, "pinocchio_dynamics");
  std::printf(", \"checksum\": %.17g}\n", bench_acc);
  return 0;
}
