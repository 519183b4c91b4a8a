// Times generated controller steps (armdyn controller: PREFIX_step) against the same law written
// with Pinocchio's C++, in one process, with the timing of bench_timing.h (alternating blocks)
// or one call at a time (--tail: the latency distribution). benchmarks/bench_controller.py
// builds it through armdyn's compile cache with the pin wheel's flags (as pinocchio_bench.cpp)
// and runs it.
//
//   controller_bench URDF [kernels in the order they alternate] [options]
//
// Kernels:
//   --pinocchio LABEL     pinocchio_rnea       rnea(q, dq, a)
//                         pinocchio_aba        aba(q, dq, tau)
//                         pinocchio_ct         computed torque with rnea:
//                                              tau = clamp(rnea(q, dq, ddq_d - 2 Lam de - Lam^2 e))
//                         pinocchio_ct_period  pinocchio_ct, then the plant's ddq =
//                                              aba(q, dq, tau) (its own Data)
//   --controller LABEL LIB PREFIX
//                         PREFIX_step(ctx, q, dq, q_d, dq_d, ddq_d, tau) of the generated
//                         controller library LIB, its context set by PREFIX_default_params and
//                         PREFIX_init (status 1, clamped, is a success; < 0 ends the program)
//   --period LABEL LIB PREFIX FD_LIB FD_SYMBOL
//                         one simulation period: the step as above (a context of its own), then
//                         FD_SYMBOL(q, dq, tau, theta, ddq) of FD_LIB (NAME_forward_dynamics)
//   and the library kernels of bench_kernels.h (--library, --kernel: NAME_torque ...).
//
// Inputs: the 16 sets of bench_kernels.h; the reference of set s is
//   q_d = q - E r, dq_d = dq - D v, ddq_d = a       (--error-scale E, --rate-scale D)
// so e = E r, de = D v. Pinocchio's q is q itself (the driver refuses a model with nq != nv).
// Every generated context is restored to its state after init every 4096 calls (outside the
// timed call in --tail mode): the adaptive laws' state would otherwise drift over 10^8 calls
// of 16 cycling input sets.
//
// Other options:
//   --lam X,...           Lambda of pinocchio_ct (nv numbers; default 1)
//   --tau-max X,...       its torque limits (nv numbers, inf allowed; default inf)
//   --cpu C               pin this process to CPU C (sched_setaffinity)
//   --fifo P              run it SCHED_FIFO at priority P (sched_setscheduler)
//   --check A B           print the largest difference of the outputs of kernels A and B on
//                         every input set (repeatable) instead of timing
//   --tail N              time N calls of every kernel one by one (clock_gettime
//                         CLOCK_MONOTONIC before and after each call), kernel after kernel,
//                         after 10^4 warm-up calls; print percentiles of the call times and
//                         those of an empty timed region (the clock's own cost). After every
//                         100 ms of calls the driver sleeps 10 ms, untimed, as a control loop
//                         sleeps between periods: a SCHED_FIFO process that never sleeps is
//                         stopped by the kernel for 50 ms a second (sched_rt_runtime_us)
//   and --blocks, --block-ms, --seed, --fixed of bench_timing.h.

#include <pinocchio/parsers/urdf.hpp>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "bench_kernels.h"

namespace
{
  const char * const kProg = "controller_bench";
  constexpr int kPinocchio = 4;
  const char * const kLabels[kPinocchio] = {
    "pinocchio_rnea", "pinocchio_aba", "pinocchio_ct", "pinocchio_ct_period"};
  constexpr int kControllerTag = 100; // tag of controller k: kControllerTag + k
  constexpr long kRestoreMask = 4095;
  constexpr long kTailWarmup = 10000;
  constexpr int64_t kTailRunNs = 100000000; // --tail: after 100 ms of calls,
  constexpr int64_t kTailRestNs = 10000000; // sleep 10 ms (untimed)

  typedef int (*step_fn)(void *, const double *, const double *, const double *, const double *,
                         const double *, double *);
  typedef int (*fd_fn)(const double *, const double *, const double *, const double *, double *);
  typedef size_t (*size_fn)(void);
  typedef void (*defaults_fn)(void *);
  typedef int (*init_fn)(void *, const void *, long *);

  struct Controller
  {
    step_fn step = nullptr;
    fd_fn fd = nullptr; // a period: the plant's forward dynamics after the step
    std::vector<unsigned char> ctx, start;
    std::vector<double> tau, ddq;
  };

  struct Bench
  {
    pinocchio::Model model;
    pinocchio::Data data, plant; // the law's and the plant's
    std::vector<Eigen::VectorXd> q, dq, qd, dqd, ddqd, a, tau_in; // one per input set
    std::vector<double *> qd_raw, dqd_raw;                        // the same, for the C side
    Eigen::VectorXd two_lam, lam2, tau_max, acc, tau, ddq;
    std::vector<Controller> ctrl;
    bench_plan plan;
    bool restore_in_call = true;
    const char * lam = nullptr;
    const char * tau_max_text = nullptr;
    double error_scale = 1e-3, rate_scale = 1e-2;
  } g;

  void * symbol(void * lib, const std::string & name)
  {
    void * s = dlsym(lib, name.c_str());
    if (!s)
      bench_die(kProg, "symbol not in the library: ", name.c_str());
    return s;
  }

  template<typename F>
  F as(void * p)
  {
    F f;
    std::memcpy(&f, &p, sizeof p); // POSIX: a data pointer holds a function's
    return f;
  }

  // A generated controller's context, set by PREFIX_default_params and PREFIX_init.
  Controller open_controller(const char * lib_path, const std::string & pre)
  {
    void * lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib)
      bench_die(kProg, "cannot open the library: ", dlerror());
    Controller c;
    c.step = as<step_fn>(symbol(lib, pre + "_step"));
    const size_t ctx_size = as<size_fn>(symbol(lib, pre + "_ctx_size"))();
    const size_t params_size = as<size_fn>(symbol(lib, pre + "_params_size"))();
    std::vector<double> params(params_size / sizeof(double) + 1);
    as<defaults_fn>(symbol(lib, pre + "_default_params"))(params.data());
    c.ctx.assign(ctx_size, 0);
    long bad = -1;
    if (as<init_fn>(symbol(lib, pre + "_init"))(c.ctx.data(), params.data(), &bad) != 0)
      bench_die(kProg, "init refused the default parameters of ", pre.c_str());
    c.start = c.ctx;
    return c;
  }

  void add_controller(const char * label, Controller && c)
  {
    bench_plan_add(&g.plan, label, kControllerTag + static_cast<int>(g.ctrl.size()), kProg);
    g.ctrl.push_back(std::move(c));
  }

  void restore(int which, long i)
  {
    const int tag = g.plan.k[which].tag;
    if (g.plan.k[which].fn || tag < kControllerTag || (i & kRestoreMask) != 0)
      return;
    Controller & c = g.ctrl[tag - kControllerTag];
    std::memcpy(c.ctx.data(), c.start.data(), c.ctx.size());
  }

  void step(Controller & c, long s)
  {
    double * const * st = g.plan.state[s];
    const int status =
      c.step(c.ctx.data(), st[BENCH_Q], st[BENCH_DQ], g.qd_raw[s], g.dqd_raw[s], st[BENCH_A],
             c.tau.data());
    if (status < 0)
    {
      std::fprintf(stderr, "%s: a step returned %d\n", kProg, status);
      std::exit(2);
    }
    if (c.fd)
    {
      const int fd = c.fd(st[BENCH_Q], st[BENCH_DQ], c.tau.data(), st[BENCH_THETA], c.ddq.data());
      if (fd != 0)
      {
        std::fprintf(stderr, "%s: the forward dynamics returned %d\n", kProg, fd);
        std::exit(2);
      }
      bench_acc += c.ddq.back();
    }
    else
      bench_acc += c.tau.back();
  }

  void computed_torque(long s)
  {
    g.acc = g.ddqd[s] - g.two_lam.cwiseProduct(g.dq[s] - g.dqd[s])
            - g.lam2.cwiseProduct(g.q[s] - g.qd[s]);
    g.tau = pinocchio::rnea(g.model, g.data, g.q[s], g.dq[s], g.acc)
              .cwiseMax(-g.tau_max)
              .cwiseMin(g.tau_max);
  }

  void call_now(int which, long i)
  {
    const bench_kernel & k = g.plan.k[which];
    if (k.fn)
    {
      bench_plan_call(&g.plan, which, i, kProg);
      return;
    }
    const long s = i & (BENCH_SETS - 1);
    if (k.tag >= kControllerTag)
    {
      step(g.ctrl[k.tag - kControllerTag], s);
      return;
    }
    const pinocchio::Model & m = g.model;
    const int n = m.nv - 1;
    switch (k.tag)
    {
    case 0:
      bench_acc += pinocchio::rnea(m, g.data, g.q[s], g.dq[s], g.a[s])(n);
      break;
    case 1:
      bench_acc += pinocchio::aba(m, g.plant, g.q[s], g.dq[s], g.tau_in[s])(n);
      break;
    case 2:
      computed_torque(s);
      bench_acc += g.tau(n);
      break;
    default:
      computed_torque(s);
      g.ddq = pinocchio::aba(m, g.plant, g.q[s], g.dq[s], g.tau);
      bench_acc += g.ddq(n);
    }
  }

  void call(int which, long i)
  {
    if (g.restore_in_call)
      restore(which, i);
    call_now(which, i);
  }

  // The first output of kernel `which` after its call on set s (nv numbers).
  const double * output(int which, long s)
  {
    const bench_kernel & k = g.plan.k[which];
    if (k.fn)
      return k.args[s][k.n_in];
    if (k.tag >= kControllerTag)
    {
      const Controller & c = g.ctrl[k.tag - kControllerTag];
      return c.fd ? c.ddq.data() : c.tau.data();
    }
    switch (k.tag)
    {
    case 0:
      return g.data.tau.data();
    case 1:
      return g.plant.ddq.data();
    case 2:
      return g.tau.data();
    default:
      return g.ddq.data();
    }
  }

  void read_vector(const char * text, Eigen::VectorXd & out, const char * option)
  {
    const char * t = text;
    for (Eigen::Index j = 0; j < out.size(); ++j)
    {
      char * end;
      out(j) = std::strtod(t, &end);
      if (end == t || (*end != ',' && (*end || j != out.size() - 1)))
        bench_die(kProg, option, " takes nv numbers separated by commas");
      t = end + (*end == ',');
    }
    if (*t)
      bench_die(kProg, option, " takes nv numbers separated by commas");
  }

  int64_t now_ns()
  {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
  }

  void print_percentiles(std::vector<int64_t> & d)
  {
    std::sort(d.begin(), d.end());
    const size_t n = d.size();
    auto rank = [&](double p) {
      size_t r = static_cast<size_t>(std::ceil(p * static_cast<double>(n)));
      return d[std::min(n, std::max<size_t>(r, 1)) - 1];
    };
    double sum = 0;
    for (int64_t x : d)
      sum += static_cast<double>(x);
    const int64_t p50 = rank(0.5);
    const size_t over3 = static_cast<size_t>(
      d.end() - std::upper_bound(d.begin(), d.end(), 3 * p50));
    std::printf("{\"calls\": %zu, \"mean\": %.3f, \"p50\": %lld, \"p90\": %lld, \"p99\": %lld, "
                "\"p99_9\": %lld, \"p99_99\": %lld, \"max\": %lld, \"over_3x_p50\": %zu, "
                "\"largest\": [",
                n, sum / static_cast<double>(n), static_cast<long long>(p50),
                static_cast<long long>(rank(0.9)), static_cast<long long>(rank(0.99)),
                static_cast<long long>(rank(0.999)), static_cast<long long>(rank(0.9999)),
                static_cast<long long>(d.back()), over3);
    for (size_t j = 0; j < std::min<size_t>(n, 20); ++j)
      std::printf("%s%lld", j ? ", " : "", static_cast<long long>(d[n - 1 - j]));
    std::printf("]}");
  }

  void rest()
  {
    struct timespec ts = {0, static_cast<long>(kTailRestNs)};
    while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) != 0)
    {
    }
  }

  void run_tail(long calls)
  {
    g.restore_in_call = false;
    std::vector<int64_t> d(static_cast<size_t>(calls));
    std::printf(", \"mode\": \"tail\", \"clock\": \"CLOCK_MONOTONIC\", \"warmup\": %ld, "
                "\"rest\": {\"after_ms\": %g, \"ms\": %g}, \"clock_floor\": ",
                kTailWarmup, static_cast<double>(kTailRunNs) * 1e-6,
                static_cast<double>(kTailRestNs) * 1e-6);
    for (long i = 0; i < calls; ++i)
    {
      const int64_t t0 = now_ns();
      d[static_cast<size_t>(i)] = now_ns() - t0;
    }
    print_percentiles(d);
    std::printf(", \"kernels\": {");
    for (int w = 0; w < g.plan.n; ++w)
    {
      for (long i = 0; i < kTailWarmup; ++i)
      {
        restore(w, i);
        call_now(w, i);
      }
      int64_t rest_at = now_ns() + kTailRunNs;
      for (long i = 0; i < calls; ++i)
      {
        restore(w, i);
        const int64_t t0 = now_ns();
        call_now(w, i);
        const int64_t t1 = now_ns();
        d[static_cast<size_t>(i)] = t1 - t0;
        if (t1 > rest_at)
        {
          rest();
          rest_at = now_ns() + kTailRunNs;
        }
      }
      bench_sink = bench_acc;
      std::printf("%s", w ? ", " : "");
      bench_print_string(g.plan.names[w]);
      std::printf(": ");
      print_percentiles(d);
    }
    std::printf("}, \"cpu\": %d, \"checksum\": %.17g}\n", sched_getcpu(), bench_acc);
  }

  void run_checks(const std::vector<std::pair<const char *, const char *>> & checks)
  {
    const int nv = g.model.nv;
    std::printf(", \"mode\": \"check\", \"checks\": [");
    for (size_t c = 0; c < checks.size(); ++c)
    {
      const int a = bench_find(checks[c].first, g.plan.n, g.plan.names);
      const int b = bench_find(checks[c].second, g.plan.n, g.plan.names);
      if (a < 0 || b < 0)
        bench_die(kProg, "--check takes the labels of two kernels, not ", checks[c].first);
      double max_abs = 0, max_ref = 0;
      std::vector<double> out_a(static_cast<size_t>(nv));
      for (long s = 0; s < BENCH_SETS; ++s)
      {
        call(a, s);
        std::memcpy(out_a.data(), output(a, s), sizeof(double) * out_a.size());
        call(b, s);
        const double * out_b = output(b, s);
        for (int j = 0; j < nv; ++j)
        {
          max_abs = std::max(max_abs, std::fabs(out_a[j] - out_b[j]));
          max_ref = std::max(max_ref, std::fabs(out_b[j]));
        }
      }
      std::printf("%s{\"a\": ", c ? ", " : "");
      bench_print_string(checks[c].first);
      std::printf(", \"b\": ");
      bench_print_string(checks[c].second);
      std::printf(", \"max_abs\": %.17g, \"max_abs_b\": %.17g}", max_abs, max_ref);
    }
    std::printf("], \"checksum\": %.17g}\n", bench_acc);
  }
} // namespace

int main(int argc, char ** argv)
{
  if (argc < 2 || argv[1][0] == '-')
    bench_die(kProg, "usage: controller_bench URDF [--pinocchio LABEL]... [--controller LABEL "
                     "LIB PREFIX]... [--period LABEL LIB PREFIX FD_LIB FD_SYMBOL]... [options]",
              nullptr);
  bench_options o;
  bench_options_init(&o);
  std::vector<std::pair<const char *, const char *>> checks;
  long tail = 0;
  int cpu = -1, fifo = 0;
  for (int i = 2; i < argc; ++i)
  {
    const std::string arg = argv[i];
    auto values = [&](int n) {
      if (i + n >= argc)
        bench_die(kProg, "missing value after ", argv[i]);
    };
    if (arg == "--pinocchio")
    {
      values(1);
      const int tag = bench_find(argv[++i], kPinocchio, kLabels);
      if (tag < 0)
        bench_die(kProg, "not a Pinocchio kernel of this driver: ", argv[i]);
      bench_plan_add(&g.plan, argv[i], tag, kProg);
    }
    else if (arg == "--controller")
    {
      values(3);
      add_controller(argv[i + 1], open_controller(argv[i + 2], argv[i + 3]));
      i += 3;
    }
    else if (arg == "--period")
    {
      values(5);
      Controller c = open_controller(argv[i + 2], argv[i + 3]);
      void * fd_lib = dlopen(argv[i + 4], RTLD_NOW | RTLD_LOCAL);
      if (!fd_lib)
        bench_die(kProg, "cannot open the library: ", dlerror());
      c.fd = as<fd_fn>(symbol(fd_lib, argv[i + 5]));
      add_controller(argv[i + 1], std::move(c));
      i += 5;
    }
    else if (arg == "--check")
    {
      values(2);
      checks.emplace_back(argv[i + 1], argv[i + 2]);
      i += 2;
    }
    else if (arg == "--lam" || arg == "--tau-max" || arg == "--error-scale"
             || arg == "--rate-scale" || arg == "--tail" || arg == "--cpu" || arg == "--fifo")
    {
      values(1);
      const char * v = argv[++i];
      if (arg == "--lam")
        g.lam = v;
      else if (arg == "--tau-max")
        g.tau_max_text = v;
      else if (arg == "--error-scale")
        g.error_scale = std::atof(v);
      else if (arg == "--rate-scale")
        g.rate_scale = std::atof(v);
      else if (arg == "--tail")
        tail = std::atol(v);
      else if (arg == "--cpu")
        cpu = std::atoi(v);
      else
        fifo = std::atoi(v);
    }
    else if (!bench_option(argc, argv, &i, &o, kProg)
             && !bench_plan_option(argc, argv, &i, &g.plan, kProg))
      bench_die(kProg, "unknown option: ", argv[i]);
  }
  if (cpu >= 0)
  {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      bench_die(kProg, "sched_setaffinity failed for --cpu ", std::to_string(cpu).c_str());
  }
  if (fifo > 0)
  {
    sched_param param{};
    param.sched_priority = fifo;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0)
      bench_die(kProg, "sched_setscheduler(SCHED_FIFO) refused", nullptr);
  }
  try
  {
    pinocchio::urdf::buildModel(argv[1], g.model);
  }
  catch (const std::exception & e)
  {
    bench_die(kProg, "cannot load the URDF: ", e.what());
  }
  if (g.model.nq != g.model.nv)
    bench_die(kProg, "a model with nq != nv (continuous or free joints) is not supported",
              nullptr);
  g.data = pinocchio::Data(g.model);
  g.plant = pinocchio::Data(g.model);
  const int nv = g.model.nv;
  bench_plan_states(&g.plan, o.seed, nv, kProg);
  if (g.plan.nv != nv)
    bench_die(kProg, "--nv differs from the URDF's", nullptr);
  Eigen::VectorXd lam = Eigen::VectorXd::Ones(nv);
  g.tau_max = Eigen::VectorXd::Constant(nv, HUGE_VAL);
  if (g.lam)
    read_vector(g.lam, lam, "--lam");
  if (g.tau_max_text)
    read_vector(g.tau_max_text, g.tau_max, "--tau-max");
  g.two_lam = 2.0 * lam;
  g.lam2 = lam.cwiseProduct(lam);
  g.acc = g.tau = g.ddq = Eigen::VectorXd::Zero(nv);
  for (Controller & c : g.ctrl)
  {
    c.tau.assign(static_cast<size_t>(nv), 0.0);
    c.ddq.assign(static_cast<size_t>(nv), 0.0);
  }
  for (int s = 0; s < BENCH_SETS; ++s)
  {
    auto state = [&](int input) {
      return Eigen::Map<const Eigen::VectorXd>(g.plan.state[s][input], nv);
    };
    g.q.push_back(state(BENCH_Q));
    g.dq.push_back(state(BENCH_DQ));
    g.qd.push_back(state(BENCH_Q) - g.error_scale * state(BENCH_R));
    g.dqd.push_back(state(BENCH_DQ) - g.rate_scale * state(BENCH_V));
    g.ddqd.push_back(state(BENCH_A));
    g.a.push_back(state(BENCH_A));
    g.tau_in.push_back(state(BENCH_TAU));
  }
  for (int s = 0; s < BENCH_SETS; ++s)
  {
    g.qd_raw.push_back(g.qd[static_cast<size_t>(s)].data());
    g.dqd_raw.push_back(g.dqd[static_cast<size_t>(s)].data());
  }

  int policy = sched_getscheduler(0);
  std::printf("{\"driver\": \"controller_bench\", \"sizes\": {\"nq\": %d, \"nv\": %d, "
              "\"np\": %d}, \"pinocchio\": {\"version\": ",
              g.plan.nq, g.plan.nv, g.plan.np);
  bench_print_string(PINOCCHIO_VERSION);
  std::printf(", \"urdf\": ");
  bench_print_string(argv[1]);
  std::printf(", \"model\": ");
  bench_print_string(g.model.name.c_str());
  std::printf(", \"nq\": %d, \"nv\": %d}, \"inputs\": {\"error_scale\": %.17g, "
              "\"rate_scale\": %.17g}, \"pinned_cpu\": %d, \"policy\": \"%s\"",
              g.model.nq, g.model.nv, g.error_scale, g.rate_scale, cpu,
              policy == SCHED_FIFO ? "SCHED_FIFO" : "SCHED_OTHER");
  if (!checks.empty())
  {
    for (int w = 0; w < g.plan.n; ++w)
      call(w, 0);
    run_checks(checks);
    return 0;
  }
  if (tail > 0)
  {
    run_tail(tail);
    return 0;
  }
  bench_run(call, g.plan.n, g.plan.names, &o, kProg);
  return 0;
}
