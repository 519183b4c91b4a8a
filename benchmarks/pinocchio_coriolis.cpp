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

#include <cmath>
#include <string>
#include <vector>

#include "bench_blocks.h"

namespace
{
  constexpr long kSets = 16;
  const char * const kNames[] = {"coriolis", "mass_matrix"};
  const char * const kUsage = "usage: pinocchio_coriolis URDF [--blocks B] [--block-ms T] "
                              "[--seed S] [--fixed coriolis|mass_matrix N]";

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data;
    std::vector<Eigen::VectorXd> q, dq;
  } g_bench;

  void call(int which, long i)
  {
    Bench & b = g_bench;
    const long s = i & (kSets - 1);
    if (which)
      bench_acc += pinocchio::crba(b.model, b.data, b.q[s])(0, b.model.nv - 1);
    else
      bench_acc +=
        pinocchio::computeCoriolisMatrix(b.model, b.data, b.q[s], b.dq[s])(b.model.nv - 1, 0);
  }
} // namespace

int main(int argc, char ** argv)
{
  if (argc < 2 || argv[1][0] == '-')
    bench_die("pinocchio_coriolis", kUsage, nullptr);
  bench_options o;
  bench_parse(argc, argv, 2, "pinocchio_coriolis", &o);
  const int fixed = o.fixed ? bench_find(o.fixed, 2, kNames) : -1;
  if (o.fixed && fixed < 0)
    bench_die("pinocchio_coriolis", kUsage, nullptr);

  Bench & b = g_bench;
  pinocchio::urdf::buildModel(argv[1], b.model);
  b.data = pinocchio::Data(b.model);
  std::srand(static_cast<unsigned>(o.seed));
  const Eigen::VectorXd lower = b.model.lowerPositionLimit.cwiseMax(-M_PI);
  const Eigen::VectorXd upper = b.model.upperPositionLimit.cwiseMin(M_PI);
  for (long s = 0; s < kSets; ++s)
  {
    b.q.push_back(pinocchio::randomConfiguration(b.model, lower, upper));
    b.dq.push_back(Eigen::VectorXd::Random(b.model.nv));
  }

  if (fixed >= 0)
  {
    bench_fixed(call, fixed, o.fixed_calls);
    std::printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", o.fixed_calls);
    return 0;
  }
  std::printf("{\"nq\": %d, \"nv\": %d", b.model.nq, b.model.nv);
  bench_timing(call, 2, kNames, &o, "pinocchio_coriolis");
  std::printf(", \"checksum\": %.17g}\n", bench_acc);
  return 0;
}
