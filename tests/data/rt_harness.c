/* The real-time proof of armdyn's generated C: no allocation, no system call, bounded stack.
 *
 * Two modes, one harness: the dynamics entry points of a generated model (default), or the
 * step of a generated controller (-DRT_CONTROLLER).
 *
 * Dynamics. Build (NAME the generated name, e.g. ur5; DIR the generated folder), Linux
 * x86-64, glibc:
 *   cc -std=c99 -O1 -Wall -Wextra -pedantic -Werror -I DIR -DRT_NAME=ur5 -DRT_UPPER=UR5 \
 *      -c rt_harness.c && cc rt_harness.o NAME.o -lm
 * with NAME.o the generated DIR/NAME.c compiled by the same flags (tests/test_realtime.py adds
 * -fstack-usage -fcallgraph-info=su -Wstack-usage=65536 and reads the stack files).
 * Run: ./a.out CALLS TIMED THETA_1 ... THETA_NP
 *   CALLS  calls of each entry point under seccomp strict mode (10^6 in the tests),
 *   TIMED  calls of each entry point timed with clock_gettime before strict mode (0: none),
 *   THETA  the model's NP parameters (the manifest's theta: M(q, theta) positive definite).
 *
 * Controller. Build (PRE the controller's prefix, e.g. ur5_spong_fuzzy; DIR its folder):
 *   cc ... -I DIR -DRT_CONTROLLER -DRT_NAME=ur5_spong_fuzzy -DRT_UPPER=UR5_SPONG_FUZZY \
 *      -c rt_harness.c && cc rt_harness.o PRE.o PRE_defaults.o -lm
 * Run: ./a.out CALLS TIMED
 *   The parameters are PRE_default_params's; the entries are PRE_init (called once in each
 *   loop: it starts the state) and PRE_step (CALLS steps under strict mode, each advancing the
 *   state). The inputs follow PRE_scenario_run's reference q_d = c + A sin(w t + phi), with
 *   its rates, advanced by dt each step (a rotation of (sin, cos) by w dt: no libm in the
 *   loop), and q = q_d + dq_e, dq = dq_d + ddq_e with an LCG perturbation of one joint per step
 *   (|q - q_d| <= 1e-3 rad, |dq - dq_d| <= 1e-2 rad/s): the errors stay small, so 10^6 steps
 *   of the law's state (rho_hat, eps, theta_hat) stay finite. A step's status must be 0 or 1
 *   (clamped: counted), its tau finite (the non-finite steps are counted).
 *
 * Stages:
 *   1. The allocator is primed (one malloc and free through the interposed functions below,
 *      which must count them: exit 3 if not) and every entry point is warmed up on fixed
 *      inputs, its status checked.
 *   2. Stack painting: one call of each entry point runs on a stack of its own, filled with
 *      a pattern; the deepest byte changed gives the stack the call used, libm included
 *      (the compiler's -fstack-usage covers the generated file only).
 *   3. TIMED calls of each entry point are timed (clock_gettime is a vDSO call: timing is
 *      done here, outside strict mode, where a clock falling back to a syscall is harmless),
 *      in batches of BATCH calls: the total and the median batch are reported.
 *   4. The allocation counter is reset and the process enters seccomp strict mode: from
 *      then on only read, write, exit and sigreturn are allowed, any other system call kills
 *      the process with SIGKILL. CALLS calls of each entry point follow, their inputs varied
 *      by a cheap LCG (nothing constant-folds), one output element of each call summed.
 *   5. The report is written with write(1, ...) and the process leaves with
 *      syscall(SYS_exit, code): exit() and _exit() call exit_group, which strict mode kills.
 *
 * Exit codes: 0 all good, 1 allocations under strict mode, 2 an entry point returned a
 * non-zero status (a step: not 0 or 1, or a non-finite tau), 3 the allocator is not
 * interposed, 4 prctl failed, 5 bad arguments.
 * Killed by SIGKILL: a system call was made under strict mode.
 *
 * Controls: -DRT_CANARY_MALLOC makes one malloc and one free in the middle of the first
 * strict loop of CALLS calls (the report must count 2); -DRT_CANARY_SYSCALL makes one getpid
 * system call there (the process must be killed).
 */
#define _DEFAULT_SOURCE /* syscall(), the ucontext functions */
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <time.h>
#include <ucontext.h>
#include <unistd.h>

#include <linux/seccomp.h>

#if !defined(RT_NAME) || !defined(RT_UPPER)
#error "define RT_NAME (the generated name, e.g. ur5) and RT_UPPER (e.g. UR5), -I the folder"
#endif

#define RT_STR_(x) #x
#define RT_STR(x) RT_STR_(x)
#define RT_CAT_(a, b) a##b
#define RT_CAT(a, b) RT_CAT_(a, b)
#include RT_STR(RT_NAME.h)
#define FN(suffix) RT_CAT(RT_NAME, suffix)

#if defined(RT_CONTROLLER)
enum { NQ = RT_CAT(RT_UPPER, _N), NSTATE = RT_CAT(RT_UPPER, _NSTATE) };
#else
enum { NQ = RT_CAT(RT_UPPER, _NQ), NP = RT_CAT(RT_UPPER, _NP) };
#endif
enum { PAINT_BYTES = 16384, WARMUP = 100, BATCH = 1000, MAX_BATCHES = 1000 };

/* ------------------------------------------------------------------ interposed allocator */

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);
extern void __libc_free(void *p);
extern void *__libc_memalign(size_t alignment, size_t size);

enum { A_MALLOC, A_CALLOC, A_REALLOC, A_FREE, A_ALIGNED, A_KINDS };
static const char *const kind_names[A_KINDS] = {"malloc", "calloc", "realloc", "free", "aligned"};
static volatile unsigned long alloc_counts[A_KINDS];

void *malloc(size_t size)
{
  ++alloc_counts[A_MALLOC];
  return __libc_malloc(size);
}

void *calloc(size_t n, size_t size)
{
  ++alloc_counts[A_CALLOC];
  return __libc_calloc(n, size);
}

void *realloc(void *p, size_t size)
{
  ++alloc_counts[A_REALLOC];
  return __libc_realloc(p, size);
}

void free(void *p)
{
  ++alloc_counts[A_FREE];
  __libc_free(p);
}

int posix_memalign(void **out, size_t alignment, size_t size);
int posix_memalign(void **out, size_t alignment, size_t size)
{
  void *p;
  ++alloc_counts[A_ALIGNED];
  if (alignment % sizeof(void *) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  p = __libc_memalign(alignment, size);
  if (p == NULL) return ENOMEM;
  *out = p;
  return 0;
}

void *aligned_alloc(size_t alignment, size_t size);
void *aligned_alloc(size_t alignment, size_t size)
{
  ++alloc_counts[A_ALIGNED];
  return __libc_memalign(alignment, size);
}

void *memalign(size_t alignment, size_t size);
void *memalign(size_t alignment, size_t size)
{
  ++alloc_counts[A_ALIGNED];
  return __libc_memalign(alignment, size);
}

static unsigned long allocations(void)
{
  unsigned long total = 0;
  int k;
  for (k = 0; k < A_KINDS; ++k) total += alloc_counts[k];
  return total;
}

/* ------------------------------------------------- output without stdio (no malloc, no syscall
 * but write) */

static char line[512];
static size_t line_len;

static void put(const char *s)
{
  while (*s && line_len < sizeof line - 1) line[line_len++] = *s++;
}

static void put_u(unsigned long long x)
{
  char digits[24];
  int n = 0;
  do {
    digits[n++] = (char)('0' + x % 10);
    x /= 10;
  } while (x);
  while (n) {
    char one[2];
    one[0] = digits[--n];
    one[1] = '\0';
    put(one);
  }
}

static void put_hex(double x) /* the IEEE bits of x, big-endian hex: exact, without printf */
{
  unsigned long long bits;
  char out[17];
  int k;
  memcpy(&bits, &x, sizeof bits);
  for (k = 15; k >= 0; --k) {
    out[k] = "0123456789abcdef"[bits & 15];
    bits >>= 4;
  }
  out[16] = '\0';
  put(out);
}

static void flush(void)
{
  size_t done = 0;
  line[line_len++] = '\n';
  while (done < line_len) {
    ssize_t n = write(1, line + done, line_len - done);
    if (n <= 0) break;
    done += (size_t)n;
  }
  line_len = 0;
}

static void leave(int code) /* SYS_exit: allowed by strict mode, unlike exit_group */
{
  syscall(SYS_exit, code);
  for (;;) {
  }
}

/* ------------------------------------------------------------------ inputs and entry points */

static unsigned long long lcg = 0x2545F4914F6CDD1DULL;
static unsigned long bad_status;
static void *volatile canary_ptr;
static volatile double sink;

/* once: called once per loop (a controller's init), not CALLS times. */
struct entry {
  const char *name;
  int (*call)(void);
  const double *out;
  size_t n_out;
  int once;
};

#if !defined(RT_CONTROLLER)

static double q[NQ], dq[NQ], v[NQ], a[NQ], r[NQ], tau_in[NQ], theta[NP];
static double Y[NQ * NP], M[NQ * NQ], C[NQ * NQ], G[NQ], tau[NQ], Ytr[NP], ddq[NQ];

static void fixed_inputs(void)
{
  int i;
  for (i = 0; i < NQ; ++i) {
    q[i] = 0.3 - 0.1 * i;
    dq[i] = 0.2 + 0.05 * i;
    v[i] = -0.1 + 0.07 * i;
    a[i] = 0.5 - 0.03 * i;
    r[i] = 0.01 * (i + 1);
    tau_in[i] = 1.0 - 0.2 * i;
  }
}

/* One LCG step per call changes one coordinate of every input: 16 bits each, in [-1, 1). */
static void vary(unsigned long call)
{
  unsigned long long x;
  int j = (int)(call % NQ);
  lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
  x = lcg;
  q[j] = (double)(x >> 48) / 32768.0 - 1.0;
  dq[j] = (double)((x >> 32) & 0xFFFF) / 32768.0 - 1.0;
  v[j] = (double)((x >> 16) & 0xFFFF) / 32768.0 - 1.0;
  a[j] = (double)(x & 0xFFFF) / 32768.0 - 1.0;
  r[j] = a[j] - v[j];
  tau_in[j] = 10.0 * (q[j] + dq[j]);
}

static int call_regressor(void) { return FN(_regressor)(q, dq, v, a, Y); }
static int call_torque(void) { return FN(_torque)(q, dq, v, a, theta, tau); }
static int call_mass_matrix(void) { return FN(_mass_matrix)(q, theta, M); }
static int call_coriolis(void) { return FN(_coriolis)(q, dq, theta, C); }
static int call_gravity(void) { return FN(_gravity)(q, theta, G); }
static int call_regressor_transpose(void) { return FN(_regressor_transpose)(q, dq, v, a, r, Ytr); }
static int call_forward_dynamics(void) { return FN(_forward_dynamics)(q, dq, tau_in, theta, ddq); }

static const struct entry entries[] = {
    {"regressor", call_regressor, Y, NQ * NP, 0},
    {"torque", call_torque, tau, NQ, 0},
    {"mass_matrix", call_mass_matrix, M, NQ * NQ, 0},
    {"coriolis", call_coriolis, C, NQ * NQ, 0},
    {"gravity", call_gravity, G, NQ, 0},
    {"regressor_transpose", call_regressor_transpose, Ytr, NP, 0},
    {"forward_dynamics", call_forward_dynamics, ddq, NQ, 0},
};

#else /* RT_CONTROLLER */

#ifndef RT_ERR_Q
#define RT_ERR_Q 1e-5 /* rad: the largest |q - q_d| */
#endif
#ifndef RT_ERR_DQ
#define RT_ERR_DQ 1e-3 /* rad/s: the largest |dq - dq_d| */
#endif

typedef FN(_ctx) ctx_type;
typedef FN(_params) params_type;
typedef FN(_scenario) scenario_type;

static ctx_type ctx;
static params_type params;
static const scenario_type *const run_of = &FN(_scenario_run);
static double q[NQ], dq[NQ], q_d[NQ], dq_d[NQ], ddq_d[NQ], tau[NQ];
static double ref_sin[NQ], ref_cos[NQ], rot_sin[NQ], rot_cos[NQ], err_q[NQ], err_dq[NQ];
static double state_at_init[sizeof ctx.x / sizeof ctx.x[0]];
static long bad_param = -1;
static unsigned long steps, clamped, nonfinite_tau;

static void set_inputs(void)
{
  int i;
  for (i = 0; i < NQ; ++i) {
    const double A = run_of->traj_A[i], w = run_of->traj_w[i];
    q_d[i] = run_of->traj_c[i] + A * ref_sin[i];
    dq_d[i] = A * w * ref_cos[i];
    ddq_d[i] = -A * w * w * ref_sin[i];
    q[i] = q_d[i] + err_q[i];
    dq[i] = dq_d[i] + err_dq[i];
  }
}

/* The reference at t = 0, no perturbation (libm's sin and cos: before strict mode). */
static void fixed_inputs(void)
{
  int i;
  for (i = 0; i < NQ; ++i) {
    ref_sin[i] = sin(run_of->traj_phi[i]);
    ref_cos[i] = cos(run_of->traj_phi[i]);
    rot_sin[i] = sin(run_of->traj_w[i] * run_of->dt);
    rot_cos[i] = cos(run_of->traj_w[i] * run_of->dt);
    err_q[i] = 0.0;
    err_dq[i] = 0.0;
  }
  set_inputs();
}

/* One step of the reference (t += dt) and one LCG step that redraws joint j's errors. */
static void vary(unsigned long call)
{
  unsigned long long x;
  int i, j = (int)(call % NQ);
  for (i = 0; i < NQ; ++i) {
    const double s = ref_sin[i], c = ref_cos[i];
    ref_sin[i] = s * rot_cos[i] + c * rot_sin[i];
    ref_cos[i] = c * rot_cos[i] - s * rot_sin[i];
  }
  lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
  x = lcg;
  err_q[j] = RT_ERR_Q * ((double)(x >> 48) / 32768.0 - 1.0);
  err_dq[j] = RT_ERR_DQ * ((double)((x >> 32) & 0xFFFF) / 32768.0 - 1.0);
  set_inputs();
}

/* init, and the state it starts (the state the steps then advance is compared with it). */
static int call_init(void)
{
  const int status = FN(_init)(&ctx, &params, &bad_param);
  memcpy(state_at_init, ctx.x, sizeof state_at_init);
  return status;
}

/* 0 for a status of 0 or 1 (clamped: counted) with every tau finite, else non-zero. */
static int call_step(void)
{
  int i, status = FN(_step)(&ctx, q, dq, q_d, dq_d, ddq_d, tau);
  ++steps;
  if (status == RT_CAT(RT_UPPER, _CLAMPED)) {
    ++clamped;
    status = 0;
  }
  for (i = 0; i < NQ; ++i) {
    if (!isfinite(tau[i])) {
      ++nonfinite_tau;
      return status != 0 ? status : 1;
    }
  }
  return status;
}

static const struct entry entries[] = {
    {"init", call_init, ctx.x, sizeof ctx.x / sizeof ctx.x[0], 1},
    {"step", call_step, tau, NQ, 0},
};
#endif /* RT_CONTROLLER */
enum { N_ENTRIES = sizeof entries / sizeof entries[0] };

/* calls calls of one entry point on varied inputs; the sum of one output element per call. */
static double run(const struct entry *e, unsigned long calls, int canary)
{
  double acc = 0.0;
  unsigned long i;
  for (i = 0; i < calls; ++i) {
    vary(i);
    if (e->call() != 0) ++bad_status;
    acc += e->out[(i * 7) % e->n_out];
#if defined(RT_CANARY_MALLOC)
    if (canary && i == calls / 2) {
      canary_ptr = malloc(16);
      free(canary_ptr);
    }
#elif defined(RT_CANARY_SYSCALL)
    if (canary && i == calls / 2) syscall(SYS_getpid);
#else
    (void)canary;
#endif
  }
  return acc;
}

/* ------------------------------------------------------------------ stack painting */

/* One call runs on a stack of its own (swapcontext), a static block painted with a pattern;
 * the deepest byte changed gives the stack the call used, libm and the context's start
 * included. */
static union {
  unsigned char bytes[PAINT_BYTES];
  long double align; /* C99's way to align a static block */
} paint_stack;
static ucontext_t main_ctx, paint_ctx;
static const struct entry *painted;

static void call_painted(void)
{
  if (painted->call() != 0) ++bad_status;
}

/* The bytes of stack one call of e used, or 0 if the context could not be made. */
static size_t stack_of(const struct entry *e)
{
  size_t k = 0;
  memset(paint_stack.bytes, 0xA5, sizeof paint_stack.bytes);
  if (getcontext(&paint_ctx) != 0) return 0;
  paint_ctx.uc_stack.ss_sp = paint_stack.bytes;
  paint_ctx.uc_stack.ss_size = sizeof paint_stack.bytes;
  paint_ctx.uc_link = &main_ctx;
  painted = e;
  makecontext(&paint_ctx, call_painted, 0);
  if (swapcontext(&main_ctx, &paint_ctx) != 0) return 0;
  while (k < sizeof paint_stack.bytes && paint_stack.bytes[k] == 0xA5) ++k; /* grows down */
  return sizeof paint_stack.bytes - k;
}

/* ------------------------------------------------------------------ main */

static double elapsed_ns(const struct timespec *t0, const struct timespec *t1)
{
  return (double)(t1->tv_sec - t0->tv_sec) * 1e9 + (double)(t1->tv_nsec - t0->tv_nsec);
}

int main(int argc, char **argv)
{
  unsigned long calls, timed, before;
  double total = 0.0;
  int k, canary_entry = 0;

#if defined(RT_CONTROLLER)
  if (argc != 3) {
    put("usage: rt_harness CALLS TIMED");
    flush();
    return 5;
  }
  FN(_default_params)(&params);
#else
  int i;
  if (argc != 3 + NP) {
    put("usage: rt_harness CALLS TIMED THETA_1 ... THETA_");
    put_u(NP);
    flush();
    return 5;
  }
  for (i = 0; i < NP; ++i) theta[i] = strtod(argv[3 + i], NULL);
#endif
  calls = strtoul(argv[1], NULL, 10);
  timed = strtoul(argv[2], NULL, 10);
  while (entries[canary_entry].once) ++canary_entry; /* the first loop of CALLS calls */

  /* 1. The allocator primed through the interposed functions, and the warm-up. */
  canary_ptr = malloc(64);
  free(canary_ptr);
  if (alloc_counts[A_MALLOC] < 1 || alloc_counts[A_FREE] < 1) {
    put("error: malloc and free are not interposed: the allocation counter would not count");
    flush();
    return 3;
  }
  fixed_inputs();
  for (k = 0; k < N_ENTRIES; ++k) {
    int w;
    for (w = 0; w < WARMUP; ++w) {
      if (entries[k].call() != 0) {
        put("error: warm-up: ");
        put(RT_STR(RT_NAME) "_");
        put(entries[k].name);
        put(" returned a non-zero status");
#if defined(RT_CONTROLLER)
        if (bad_param >= 0) {
          put(" (the first bad parameter: flat index ");
          put_u((unsigned long long)bad_param);
          put(")");
        }
#endif
        flush();
        return 2;
      }
    }
  }
  put("harness " RT_STR(RT_NAME) " nq ");
  put_u(NQ);
#if defined(RT_CONTROLLER)
  put(" nstate ");
  put_u(NSTATE);
#else
  put(" np ");
  put_u(NP);
#endif
  put(" calls ");
  put_u(calls);
  put(" timed ");
  put_u(timed);
  flush();

  /* 2. Stack painting, one call each on the fixed inputs. */
  for (k = 0; k < N_ENTRIES; ++k) {
    put("stack ");
    put(entries[k].name);
    put(" ");
    put_u(stack_of(&entries[k]));
    put(" of ");
    put_u(PAINT_BYTES);
    flush();
  }

  /* 3. Timing, outside strict mode: batches of BATCH calls, their total and median. */
  if (timed > 0) {
    for (k = 0; k < N_ENTRIES; ++k) {
      static double batch_ns[MAX_BATCHES];
      unsigned long done = 0, n = 0, b;
      double sum = 0.0;
      if (entries[k].once) continue;
      while (done < timed && n < MAX_BATCHES) {
        struct timespec t0, t1;
        unsigned long todo = timed - done < BATCH ? timed - done : BATCH;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        sink = run(&entries[k], todo, 0);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        batch_ns[n] = elapsed_ns(&t0, &t1) / (double)todo;
        sum += elapsed_ns(&t0, &t1);
        done += todo;
        ++n;
      }
      for (b = 1; b < n; ++b) { /* insertion sort: n <= MAX_BATCHES */
        double x = batch_ns[b];
        unsigned long c = b;
        while (c > 0 && batch_ns[c - 1] > x) {
          batch_ns[c] = batch_ns[c - 1];
          --c;
        }
        batch_ns[c] = x;
      }
      put("time ");
      put(entries[k].name);
      put(" ");
      put_u((unsigned long long)sum);
      put(" ns ");
      put_u(done);
      put(" calls");
      flush();
      put("median ");
      put(entries[k].name);
      put(" ");
      put_u((unsigned long long)(1000.0 * batch_ns[n / 2]));
      put(" ps-per-call ");
      put_u(n);
      put(" batches");
      flush();
    }
  }

  /* 4. Strict mode: the counters reset, then only read, write, exit and sigreturn. */
  bad_status = 0;
#if defined(RT_CONTROLLER)
  steps = clamped = nonfinite_tau = 0;
#endif
  before = allocations();
  for (k = 0; k < A_KINDS; ++k) alloc_counts[k] = 0;
  put("warm-up allocations ");
  put_u(before);
  flush();
  if (prctl(PR_SET_SECCOMP, SECCOMP_MODE_STRICT, 0, 0, 0) != 0) {
    put("error: prctl(PR_SET_SECCOMP, SECCOMP_MODE_STRICT) failed, errno ");
    put_u((unsigned long long)errno);
    flush();
    return 4;
  }
  put("seccomp strict");
  flush();
  fixed_inputs();
  for (k = 0; k < N_ENTRIES; ++k) {
    double acc = run(&entries[k], entries[k].once ? 1 : calls, k == canary_entry);
    total += acc;
    sink = acc;
    put("calls ");
    put(entries[k].name);
    put(" ");
    put_u(entries[k].once ? 1 : calls);
    put(" sum ");
    put_hex(acc);
    flush();
  }

  /* 5. The report, and SYS_exit. */
  put("allocations ");
  put_u(allocations());
  for (k = 0; k < A_KINDS; ++k) {
    put(" ");
    put(kind_names[k]);
    put(" ");
    put_u(alloc_counts[k]);
  }
  flush();
  put("bad-status ");
  put_u(bad_status);
  flush();
  put("checksum ");
  put_hex(total);
  flush();
#if defined(RT_CONTROLLER)
  {
    double state_max = 0.0;
    unsigned long nonfinite_state = 0, changed = 0;
    for (k = 0; k < NSTATE; ++k) {
      if (!isfinite(ctx.x[k])) ++nonfinite_state;
      else if (fabs(ctx.x[k]) > state_max) state_max = fabs(ctx.x[k]);
      if (ctx.x[k] != state_at_init[k]) ++changed;
    }
    put("steps ");
    put_u(steps);
    put(" clamped ");
    put_u(clamped);
    put(" nonfinite-tau ");
    put_u(nonfinite_tau);
    flush();
    put("state ");
    put_u(NSTATE);
    put(" nonfinite ");
    put_u(nonfinite_state);
    put(" changed ");
    put_u(changed);
    put(" max-abs ");
    put_hex(state_max);
    flush();
  }
#endif
  if (allocations() != 0) leave(1);
  if (bad_status != 0) leave(2);
  put("ok");
  flush();
  leave(0);
  return 0;
}
