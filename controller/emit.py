"""C99 of a generated controller: ``NAME_LAW.h`` and ``NAME_LAW.c``.

The law's kernel (and, for the fuzzy L, its features) is printed by
:func:`derive.cemit.emit_function` after common-subexpression elimination; around it a fixed
frame written once here: the parameter and context structs (fixed size, no pointers),
``init`` (checks every parameter, sets the state), ``step`` (checks its inputs, runs the
fuzzy inference of sim/csrc/fuzzy.c pasted in as private functions, the kernel, checks its
outputs, clamps τ, advances the state) and ``void *`` forms for loaders. Nothing allocates,
nothing calls the system, every loop has a trip count fixed here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..derive.cemit import emit_function, with_cse
from .law_spec import CHECKS, LawSpec
from .laws import MONITOR, LawFunctions

FUZZY_DIR = Path(__file__).resolve().parent.parent / "sim" / "csrc"
"""sim/csrc: fuzzy.h and fuzzy.c, the one fuzzy inference (installed as armdyn.sim.csrc)."""

STATUS = (
    ("OK", 0, "tau computed, within the limits"),
    ("CLAMPED", 1, "tau computed; at least one entry clamped to +-tau_max"),
    ("NULL", -1, "a NULL pointer argument; nothing done"),
    ("NONFINITE_INPUT", -2, "an input is NaN or infinite: tau = 0, the state is kept"),
    ("NONFINITE_OUTPUT", -3, "tau or the next state is not finite: tau = 0, the state is kept"),
    ("NOT_INITIALIZED", -4, "step before a successful init: tau = 0"),
    ("BAD_PARAMS", -5, "init: a parameter is out of range (the context is not usable)"),
)
"""The status codes of init and step: (suffix, value, meaning)."""

READY = 0x41524D44  # "ARMD": the context was set by a successful init


@dataclass(frozen=True)
class ControllerCode:
    """The two files of a generated controller.

    Attributes:
        prefix: ``NAME_LAW``, the C prefix of every symbol.
        header, source: file names and texts.
        work: the kernel's work registers (doubles on the step's stack).
    """

    prefix: str
    header: tuple[str, str]
    source: tuple[str, str]
    work: int


def _dims(spec: LawSpec, shape: tuple[str, ...]) -> str:
    sizes = {"n": spec.n, "p": spec.p}
    return "".join(f"[{sizes[d]}]" for d in shape)


def _fuzzy_text(prefix: str) -> str:
    """fuzzy.h and fuzzy.c as private functions of this file (see fuzzy.h, "Embedding")."""
    header = (FUZZY_DIR / "fuzzy.h").read_text()
    source = (FUZZY_DIR / "fuzzy.c").read_text()
    source = source.replace('#include "fuzzy.h"\n', "")
    return (
        "#define ARMDYN_FUZZY_EMBEDDED\n#define ARMDYN_FUZZY_API static\n"
        f"typedef {prefix}_rules armdyn_fuzzy;\n"
        "/* ---- sim/csrc/fuzzy.h ---- */\n"
        + header
        + "/* ---- sim/csrc/fuzzy.c ---- */\n"
        + source
    )


def _by_arrays(definition: str, name: str, ins: list[str], outs: list[str]) -> str:
    """The emitted function, private, taking its arguments as two arrays of pointers.

    Eleven pointer arguments would pass five on the stack (x86-64 has six argument
    registers), and GCC then reports the caller's frame as dynamic (bounded); two arrays
    keep every frame static. The body reads the same names, now locals.
    """
    head, body = definition.split("\n{\n", 1)
    proto = f"static int {name}(const double *const *in, double *const *out)"
    head = re.sub(rf"^int {name}\(.*", proto, head, count=1, flags=re.M | re.S)
    unpack = [f"  const double *{a} = in[{i}];" for i, a in enumerate(ins)]
    unpack += [f"  double *{o} = out[{i}];" for i, o in enumerate(outs)]
    return head + "\n{\n" + "\n".join(unpack) + "\n" + body


def _static(definition: str, name: str) -> str:
    return re.sub(rf"^int {name}\(", f"static int {name}(", definition, count=1, flags=re.M)


def emit_controller(law: LawFunctions, name: str, banner: str) -> ControllerCode:
    """The C files of ``law`` for the model called ``name``.

    Args:
        law: the symbolic law (:func:`controller.laws.build_law`).
        name: the model's C identifier.
        banner: the generated-file comment (what, from which input, by which command).
    """
    spec = law.spec
    pre = f"{name}_{spec.c_name}"
    n, ns, npar = spec.n, spec.n_state, spec.n_context
    kernel = with_cse(law.kernel)
    k_in = list(kernel.name_in())
    k_out = list(kernel.name_out())
    _, k_def = emit_function(
        kernel, f"{pre}_kernel", k_in, k_out, f"{spec.title}: the symbolic kernel"
    )
    parts = [_by_arrays(k_def, f"{pre}_kernel", k_in, k_out)]
    work = kernel.sz_w()
    if law.features is not None:
        feats = with_cse(law.features)
        _, f_def = emit_function(
            feats, f"{pre}_features", list(feats.name_in()), ["xf"], "fuzzy inputs x1, x2"
        )
        parts.append(_static(f_def, f"{pre}_features"))
        work = max(work, feats.sz_w())
    if law.prepare is not None:
        prep = with_cse(law.prepare)
        _, p_def = emit_function(
            prep, f"{pre}_prepare", ["fields"], ["derived"], "the derived parameters"
        )
        parts.append(_static(p_def, f"{pre}_prepare"))
    H = pre.upper()
    fields = "\n".join(
        f"    double {f.name}{_dims(spec, f.shape)}; /* {f.unit}: {f.doc} */" for f in spec.fields
    )
    rules = (
        f"    {pre}_rules fuzzy; /* Table 1's rule table: output set (0..6) per (x1, x2) set */\n"
        if spec.fuzzy
        else ""
    )
    statuses = ",\n".join(f"    {H}_{s} = {v} /* {doc} */" for s, v, doc in STATUS)
    state_doc = ", ".join(f"{s} ({size})" for s, size, _ in spec.state) or "none"
    rules_type = (
        f"\ntypedef struct {pre}_rules {{\n    int rule[7][7];\n}} {pre}_rules;\n"
        if spec.fuzzy
        else ""
    )
    ctx_rules = f"    {pre}_rules fuzzy;\n" if spec.fuzzy else ""
    header = f"""{banner}
#ifndef {H}_H
#define {H}_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {{
#endif

/* {spec.title}.
 * Joints {n}, parameters {spec.p}; state: {state_doc}. Units SI (rad, rad/s, rad/s^2, N m).
 * Every call is reentrant on its own context (but for errno, where libm's exp or sqrt
 * may set it: newlib keeps one per program); nothing allocates or calls the system. */
#define {H}_N {n}
#define {H}_P {spec.p}
#define {H}_NSTATE {ns}
#define {H}_NPARAMS {spec.n_params}
#define {H}_NMONITOR {len(MONITOR)}

enum {{
{statuses}
}};
{rules_type}
/* Gains and limits; fill every field, then call {pre}_init. */
typedef struct {pre}_params {{
{fields}
{rules}}} {pre}_params;

/* The controller's whole memory: parameters, state, the last step's monitor. Fixed size,
 * no pointers: copy it, put it in static storage or on a stack. */
typedef struct {pre}_ctx {{
    double P[{npar}]; /* the parameters, then those init derives from them */
    double x[{max(ns, 1)}]; /* state: {state_doc} */
    double monitor[{len(MONITOR)}]; /* last step: {", ".join(MONITOR)} */
{ctx_rules}    long ready;
}} {pre}_ctx;

/* Checks params and starts the state. Returns {H}_OK or {H}_BAD_PARAMS (the first bad
 * entry's index in the flat order of the fields, from 0, is in *bad when bad != NULL). */
int {pre}_init({pre}_ctx *ctx, const {pre}_params *params, long *bad);

/* One control period: q, dq measured ({n}); q_d, dq_d, ddq_d the reference ({n}); tau ({n})
 * out, N m. Advances the state by dt. Returns a status ({H}_OK, {H}_CLAMPED or < 0). */
int {pre}_step({pre}_ctx *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *tau);

/* The parameters armdyn derived for this robot ({pre}_defaults.c). */
void {pre}_default_params({pre}_params *out);

/* The run they were derived for ({pre}_defaults.c; for examples and tests, never read by
 * the controller): control period and horizon, the simulated plant's parameters (the URDF
 * with the scenario's payload) and the reference q_d,i(t) = c_i + A_i sin(w_i t + phi_i). */
typedef struct {pre}_scenario {{
    double dt, t_end; /* s */
    double theta_true[{spec.p}];
    double traj_c[{n}], traj_A[{n}], traj_w[{n}], traj_phi[{n}]; /* rad, rad, rad/s, rad */
    double q0[{n}], dq0[{n}]; /* initial state, rad, rad/s */
    double substeps, integrator; /* plant steps per period; 0 RK4, 1 semi-implicit Euler */
    double q_limit, dq_limit; /* divergence: |q_i| > q_limit rad or |dq_i| > dq_limit rad/s */
}} {pre}_scenario;
extern const {pre}_scenario {pre}_scenario_run;

/* The same through void pointers, for loaders (Python, the simulator). */
size_t {pre}_ctx_size(void);
size_t {pre}_params_size(void);
int {pre}_init_v(void *ctx, const void *params, long *bad);
int {pre}_step_v(void *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *tau);
/* The step for a caller that holds the context as an array of doubles (armdyn's fast call
 * path from Python): out ({n + 1}) = tau, then the status; returns 0 (-1: a NULL pointer). */
int {pre}_step_fast(const double *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *out);
/* out ({len(MONITOR)}) = the last step's {", ".join(MONITOR)}; x ({ns}) = the state. */
void {pre}_monitor_v(const void *ctx, double *out);
void {pre}_state_v(const void *ctx, double *x);

#ifdef __cplusplus
}}
#endif

#endif /* {H}_H */
"""
    source = _source(law, pre, H, parts, banner)
    return ControllerCode(pre, (f"{pre}.h", header), (f"{pre}.c", source), work)


def _source(law: LawFunctions, pre: str, H: str, parts: list[str], banner: str) -> str:
    spec = law.spec
    n, ns = spec.n, spec.n_state
    copy, checks = [], []
    flat = 0
    for f, start, size in spec.offsets():
        src = f"params->{f.name}" if f.shape else f"&params->{f.name}"
        copy.append(f"    memcpy(ctx->P + {start}, {src}, sizeof(double) * {size});")
        cond = CHECKS[f.check][0].format(x="P[i]")
        checks.append(
            f"    for (i = {start}; i < {start + size}; ++i) {{ /* {f.name} */\n"
            f"        if (!({cond})) {{\n"
            "            return bad_at(ctx, bad, i);\n        }\n    }"
        )
        flat += size
    offsets = {f.name: start for f, start, _ in spec.offsets()}
    starts = []
    pos = 0
    for _, size, src in spec.state:
        starts.append(
            f"    memcpy(ctx->x + {pos}, ctx->P + {offsets[src]}, sizeof(double) * {size});"
        )
        pos += size
    args = "q, dq, q_d, dq_d, ddq_d"
    k_args = [args]
    if ns:
        k_args.append("ctx->x")
    k_args.append("ctx->P")
    if spec.fuzzy:
        k_args.append("&y")
    k_outs = ["t"] + (["xn"] if ns else []) + ["mon"]
    rest = k_args[1:]
    kin_rest = "".join(f"    kin[{5 + i}] = {a};\n" for i, a in enumerate(rest))
    kin_decl = (
        f"    const double *kin[{5 + len(rest)}];\n"
        f"    double *const kout[] = {{{', '.join(k_outs)}}};\n"
    )
    fuzzy = _fuzzy_text(pre) if spec.fuzzy else ""
    prepare = (
        f"    if ({pre}_prepare(ctx->P, ctx->P + {spec.n_params}) != 0) {{\n"
        f"        return bad_at(ctx, bad, 0);\n    }}\n"
        if law.prepare is not None
        else ""
    )
    fuzzy_init = (
        "    if (armdyn_fuzzy_check(&params->fuzzy) != 0) {\n"
        f"        return bad_at(ctx, bad, {flat});\n    }}\n    ctx->fuzzy = params->fuzzy;\n"
        if spec.fuzzy
        else ""
    )
    fuzzy_step = (
        f"    if ({pre}_features(q, dq, q_d, dq_d, ctx->P, xf) != 0) {{\n"
        f"        return {H}_NULL;\n    }}\n"
        "    y = armdyn_fuzzy_infer(&ctx->fuzzy, xf[0], xf[1]);\n"
        if spec.fuzzy
        else ""
    )
    lim = offsets["tau_max"]
    nl = "\n"
    fuzzy_locals = "    double xf[2], y;\n" if spec.fuzzy else ""
    return f"""{banner}
#include "{pre}.h"

#include <float.h>
#include <math.h>
#include <string.h>

{fuzzy}
{nl.join(parts)}
/* A refused parameter: the context is cleared (all zeros: not ready, and finite for the
 * fast call path) and the entry's flat index reported. */
static int bad_at({pre}_ctx *ctx, long *bad, long i)
{{
    memset(ctx, 0, sizeof *ctx);
    if (bad != NULL) {{
        *bad = i;
    }}
    return {H}_BAD_PARAMS;
}}

int {pre}_init({pre}_ctx *ctx, const {pre}_params *params, long *bad)
{{
    const double *P;
    long i;
    if (ctx == NULL || params == NULL) {{
        return {H}_NULL;
    }}
    ctx->ready = 0;
{nl.join(copy)}
    P = ctx->P;
{nl.join(checks)}
{fuzzy_init}{prepare}{nl.join(starts)}
    for (i = {lim}; i < {lim + n}; ++i) {{ /* no limit: the largest double, so that the
                                         context holds finite numbers only */
        if (ctx->P[i] > DBL_MAX) {{
            ctx->P[i] = DBL_MAX;
        }}
    }}
    memset(ctx->monitor, 0, sizeof ctx->monitor);
    ctx->ready = {READY};
    return {H}_OK;
}}

static int all_finite(const double *x, int m)
{{
    int i;
    for (i = 0; i < m; ++i) {{
        if (!isfinite(x[i])) {{
            return 0;
        }}
    }}
    return 1;
}}

static int zero_tau(double *tau, int status)
{{
    memset(tau, 0, sizeof(double) * {n});
    return status;
}}

/* The step of the three public forms; the inputs q, dq, q_d, dq_d, ddq_d as one array, so
 * that no call passes arguments on the stack (every frame static). */
static int step_core({pre}_ctx *ctx, const double *const *in, double *tau)
{{
    const double *q = in[0], *dq = in[1], *q_d = in[2], *dq_d = in[3], *ddq_d = in[4];
    double t[{n}], xn[{max(ns, 1)}] = {{0.0}}, mon[{len(MONITOR)}];
{fuzzy_locals}{kin_decl}    int i, status = {H}_OK;
    if (ctx == NULL || q == NULL || dq == NULL || q_d == NULL || dq_d == NULL
        || ddq_d == NULL || tau == NULL) {{
        return {H}_NULL;
    }}
    if (ctx->ready != {READY}) {{
        return zero_tau(tau, {H}_NOT_INITIALIZED);
    }}
    if (!all_finite(q, {n}) || !all_finite(dq, {n}) || !all_finite(q_d, {n})
        || !all_finite(dq_d, {n}) || !all_finite(ddq_d, {n})) {{
        return zero_tau(tau, {H}_NONFINITE_INPUT);
    }}
{fuzzy_step}    for (i = 0; i < 5; ++i) {{
        kin[i] = in[i];
    }}
{kin_rest}    if ({pre}_kernel(kin, kout) != 0) {{
        return zero_tau(tau, {H}_NULL);
    }}
    if (!all_finite(t, {n}) || !all_finite(xn, {ns})) {{
        return zero_tau(tau, {H}_NONFINITE_OUTPUT);
    }}
    for (i = 0; i < {n}; ++i) {{
        const double lim = ctx->P[{lim} + i];
        if (t[i] > lim) {{
            t[i] = lim;
            status = {H}_CLAMPED;
        }} else if (t[i] < -lim) {{
            t[i] = -lim;
            status = {H}_CLAMPED;
        }}
        tau[i] = t[i];
    }}
    memcpy(ctx->x, xn, sizeof(double) * {ns});
    memcpy(ctx->monitor, mon, sizeof mon);
    return status;
}}

int {pre}_step({pre}_ctx *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *tau)
{{
    const double *in[5];
    in[0] = q, in[1] = dq, in[2] = q_d, in[3] = dq_d, in[4] = ddq_d;
    return step_core(ctx, in, tau);
}}

size_t {pre}_ctx_size(void) {{ return sizeof({pre}_ctx); }}
size_t {pre}_params_size(void) {{ return sizeof({pre}_params); }}

int {pre}_init_v(void *ctx, const void *params, long *bad)
{{
    return {pre}_init(({pre}_ctx *)ctx, (const {pre}_params *)params, bad);
}}

int {pre}_step_v(void *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *tau)
{{
    const double *in[5];
    in[0] = q, in[1] = dq, in[2] = q_d, in[3] = dq_d, in[4] = ddq_d;
    return step_core(({pre}_ctx *)ctx, in, tau);
}}

int {pre}_step_fast(const double *ctx, const double *q, const double *dq, const double *q_d,
    const double *dq_d, const double *ddq_d, double *out)
{{
    const double *in[5];
    if (ctx == NULL || out == NULL) {{
        return -1;
    }}
    in[0] = q, in[1] = dq, in[2] = q_d, in[3] = dq_d, in[4] = ddq_d;
    out[{n}] = (double)step_core(({pre}_ctx *)(void *)ctx, in, out);
    return 0;
}}

void {pre}_monitor_v(const void *ctx, double *out)
{{
    memcpy(out, ((const {pre}_ctx *)ctx)->monitor, sizeof(double) * {len(MONITOR)});
}}

void {pre}_state_v(const void *ctx, double *x)
{{
    memcpy(x, ((const {pre}_ctx *)ctx)->x, sizeof(double) * {ns});
}}
"""
