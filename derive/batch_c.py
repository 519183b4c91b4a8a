"""``NAME_regressor_batch``: the regressor over N samples, a C loop around ``NAME_regressor``."""

from __future__ import annotations

BATCH_KEY = "regressor_batch"
"""The batch entry point's key (its C symbol ``NAME_regressor_batch``)."""


STREAM_MIN_DOUBLES = 1 << 20
"""A batch call writes Y with non-temporal (streaming) stores when it has more doubles than
this (8 MiB, twice the L2 here): a W that large goes to memory anyway, and streaming skips
the read-for-ownership of every line (docs/identification.md, "Batch regressor")."""

STREAM_MAX_SAMPLE = 4096
"""Doubles of one sample's Y up to which it is built in a stack buffer and streamed out
(32 KiB: L1-resident, and small for a thread's stack); larger models write directly."""


def batch_entry(name: str, n: int, p: int, nq: int | None = None) -> tuple[str, str]:
    """Prototype and definition of ``NAME_regressor_batch``, a loop around ``NAME_regressor``.

    Sample k reads ``q + k nq`` and ``dq + k n`` (likewise v, a: (N, n) row-major) and writes
    ``Y + k n p`` (Y: (N, n, p) row-major, i.e. the N regressors stacked into an (N n, p)
    matrix). nq is n unless the base floats. Above :data:`STREAM_MIN_DOUBLES` of output,
    each sample's Y is built in a stack buffer and copied out with SSE2 streaming stores
    (x86-64; elsewhere ``memcpy``); the values are the same either way.
    """
    nq = n if nq is None else nq
    m = n * p
    q_at = "q + i" if nq == n else f"q + k * {nq}u"
    proto = (
        f"int {name}_{BATCH_KEY}(size_t N, const double *q, const double *dq, "
        "const double *v, const double *a, double *Y)"
    )

    def loop(dest: str, after: str = "", pad: str = "  ") -> str:
        """The loop over the samples, indented by ``pad``; ``after`` runs after each call."""
        body = (
            [f"if ({name}_regressor(q + i, dq + i, v + i, a + i, {dest})) return -1;"]
            if nq == n
            # the status tells a bad quaternion from a NULL pointer
            else [
                f"const int s = {name}_regressor({q_at}, dq + i, v + i, a + i, {dest});",
                "if (s) return s;",
            ]
        )
        lines = [f"const size_t i = k * {n}u;", *body, *([after] if after else [])]
        return (
            f"{pad}for (k = 0; k < N; ++k) {{\n"
            + "".join(f"{pad}  {x}\n" for x in lines)
            + f"{pad}}}\n"
        )

    stream = ""
    helper = ""
    if m <= STREAM_MAX_SAMPLE:
        helper = (
            f"/* dst[0..m) = src[0..m) with streaming stores (no read-for-ownership of dst). */\n"
            f"static void {name}__stream(double *dst, const double *src, size_t m)\n{{\n"
            "#if defined(__SSE2__)\n"
            "  size_t j = 0;\n"
            "  if (((uintptr_t)dst & 15u) != 0) { dst[0] = src[0]; j = 1; }\n"
            "  for (; j + 2 <= m; j += 2) _mm_stream_pd(dst + j, _mm_loadu_pd(src + j));\n"
            "  for (; j < m; ++j) dst[j] = src[j];\n"
            "#else\n"
            "  memcpy(dst, src, m * sizeof(double));\n"
            "#endif\n}\n\n"
        )
        stream = (
            f"  if (N > {STREAM_MIN_DOUBLES}u / {m}u) {{ /* larger than the caches: stream */\n"
            f"    double y[{m}];\n"
            + loop("y", f"{name}__stream(Y + i * {p}u, y, {m}u);", pad="    ")
            + "#if defined(__SSE2__)\n    _mm_sfence();\n#endif\n    return 0;\n  }\n"
        )
    definition = (
        f"{helper}/* Y(q, dq, v, a) for N samples: inputs (N, {n}), Y (N, {n}, {p}), "
        f"row-major. */\n{proto}\n{{\n  size_t k;\n"
        "  if (N == 0) return 0;\n"
        "  if (!q || !dq || !v || !a || !Y) return -1;\n"
        + stream
        + loop(f"Y + i * {p}u")
        + "  return 0;\n}\n"
    )
    return proto, definition
