// Times Pinocchio's C++ algorithms on one URDF and, in the same process and the same
// alternating blocks, kernels of shared libraries (armdyn's entry points: bench_kernels.h), with
// the timing of bench_timing.h: every ratio armdyn / Pinocchio is one process, one method.
// benchmarks/build.py compiles it through armdyn's compile cache with the flags the pin wheel's
// CMake package exports (benchmarks/cxx_config.py).
//
//   pinocchio_bench URDF [--pinocchio LABEL]... [options of bench_kernels.h]
//       [--blocks B] [--block-ms T] [--seed S] [--fixed LABEL N]
//
// The kernels alternate in the order of the options. Pinocchio's (LABEL):
//   pinocchio_regressor         computeJointTorqueRegressor(q, dq, a)
//   pinocchio_rnea              rnea(q, dq, a)
//   pinocchio_crba              crba(q)
//   pinocchio_coriolis          computeCoriolisMatrix(q, dq)
//   pinocchio_aba               aba(q, dq, tau)
//   pinocchio_rnea_derivatives  computeRNEADerivatives(q, dq, a)
//   pinocchio_aba_derivatives   computeABADerivatives(q, dq, tau)
//
// Inputs: the sets of bench_kernels.h, the numbers the library kernels get. Pinocchio's q is
// integrate(model, neutral(model), the set's first nv numbers of q): the same angles for
// revolute and prismatic joints, (cos, sin) of them for continuous ones; dq, a, tau are the
// sets' first nv numbers. One coefficient of each result goes into the volatile sink.

#include <pinocchio/parsers/urdf.hpp>

#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <exception>
#include <string>
#include <vector>

#include "bench_kernels.h"

namespace
{
  const char * const kProg = "pinocchio_bench";
  constexpr int kPinocchio = 7;
  const char * const kLabels[kPinocchio] = {
    "pinocchio_regressor", "pinocchio_rnea", "pinocchio_crba", "pinocchio_coriolis",
    "pinocchio_aba", "pinocchio_rnea_derivatives", "pinocchio_aba_derivatives"};

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data;
    std::vector<Eigen::VectorXd> q, dq, a, tau; // one per input set
    bench_plan plan;
  } g;

  void call(int which, long i)
  {
    const bench_kernel & k = g.plan.k[which];
    if (k.fn)
    {
      bench_plan_call(&g.plan, which, i, kProg);
      return;
    }
    const pinocchio::Model & m = g.model;
    pinocchio::Data & d = g.data;
    const long s = i & (BENCH_SETS - 1);
    const int n = m.nv - 1;
    switch (k.tag)
    {
    case 0: {
      const Eigen::MatrixXd & Y =
        pinocchio::computeJointTorqueRegressor(m, d, g.q[s], g.dq[s], g.a[s]);
      bench_acc += Y(0, Y.cols() - 1);
      break;
    }
    case 1:
      bench_acc += pinocchio::rnea(m, d, g.q[s], g.dq[s], g.a[s])(n);
      break;
    case 2:
      bench_acc += pinocchio::crba(m, d, g.q[s])(0, n);
      break;
    case 3:
      bench_acc += pinocchio::computeCoriolisMatrix(m, d, g.q[s], g.dq[s])(n, 0);
      break;
    case 4:
      bench_acc += pinocchio::aba(m, d, g.q[s], g.dq[s], g.tau[s])(n);
      break;
    case 5:
      pinocchio::computeRNEADerivatives(m, d, g.q[s], g.dq[s], g.a[s]);
      bench_acc += d.dtau_dq(n, 0) + d.dtau_dv(n, 0);
      break;
    default:
      pinocchio::computeABADerivatives(m, d, g.q[s], g.dq[s], g.tau[s]);
      bench_acc += d.ddq_dq(n, 0) + d.ddq_dv(n, 0) + d.Minv(0, n);
    }
  }
} // namespace

int main(int argc, char ** argv)
{
  if (argc < 2 || argv[1][0] == '-')
    bench_die(kProg, "usage: pinocchio_bench URDF [--pinocchio LABEL]... [--library LIB "
                     "--kernel LABEL SYMBOL INPUTS OUTPUTS]... [options]", nullptr);
  bench_options o;
  bench_options_init(&o);
  for (int i = 2; i < argc; ++i)
  {
    if (std::strcmp(argv[i], "--pinocchio") == 0 && i + 1 < argc)
    {
      const int tag = bench_find(argv[++i], kPinocchio, kLabels);
      if (tag < 0)
        bench_die(kProg, "not a Pinocchio kernel of this driver: ", argv[i]);
      bench_plan_add(&g.plan, argv[i], tag, kProg);
    }
    else if (!bench_option(argc, argv, &i, &o, kProg)
             && !bench_plan_option(argc, argv, &i, &g.plan, kProg))
      bench_die(kProg, "unknown option: ", argv[i]);
  }
  try
  {
    pinocchio::urdf::buildModel(argv[1], g.model);
  }
  catch (const std::exception & e)
  {
    bench_die(kProg, "cannot load the URDF: ", e.what());
  }
  g.data = pinocchio::Data(g.model);
  bench_plan_states(&g.plan, o.seed, g.model.nv, kProg);
  const Eigen::VectorXd neutral = pinocchio::neutral(g.model);
  for (int s = 0; s < BENCH_SETS; ++s)
  {
    auto state = [&](int input) {
      return Eigen::Map<const Eigen::VectorXd>(g.plan.state[s][input], g.model.nv);
    };
    g.q.push_back(pinocchio::integrate(g.model, neutral, state(BENCH_Q)));
    g.dq.push_back(state(BENCH_DQ));
    g.a.push_back(state(BENCH_A));
    g.tau.push_back(state(BENCH_TAU));
  }

  std::printf("{\"driver\": \"pinocchio_bench\", \"sizes\": {\"nq\": %d, \"nv\": %d, "
              "\"np\": %d}, \"pinocchio\": {\"version\": ",
              g.plan.nq, g.plan.nv, g.plan.np);
  bench_print_string(PINOCCHIO_VERSION);
  std::printf(", \"urdf\": ");
  bench_print_string(argv[1]);
  std::printf(", \"model\": ");
  bench_print_string(g.model.name.c_str());
  std::printf(", \"nq\": %d, \"nv\": %d, \"njoints\": %d, \"regressor_shape\": [%ld, %ld]}",
              g.model.nq, g.model.nv, g.model.njoints - 1,
              static_cast<long>(g.data.jointTorqueRegressor.rows()),
              static_cast<long>(g.data.jointTorqueRegressor.cols()));
  bench_run(call, g.plan.n, g.plan.names, &o, kProg);
  return 0;
}
