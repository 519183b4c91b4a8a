/*
 * armdyn fuzzy gain: Mamdani min-max inference with exact centroid defuzzification
 * for the 7x7 rule table of Ozguney & Burkan (Table 1).
 *
 * Seven triangular sets NONE, NB, NS, Z, PS, PB, PONE with peaks at k/6 (k = 0..6) and
 * half-width 1/6 on the normalized universe [0, 1], for both inputs and the output.
 * The rule table is data: fill an armdyn_fuzzy from sim/fuzzy_table1.json (the Python
 * module sim.fuzzy does this) and pass it in. No dynamic allocation, no global state:
 * every function is reentrant and thread-safe.
 *
 * Embedding: a generated controller (controller/emit.py) pastes this header and fuzzy.c into
 * its own C file with ARMDYN_FUZZY_EMBEDDED defined, armdyn_fuzzy typedef'd to its rule
 * struct and ARMDYN_FUZZY_API defined as static: the one inference, private to the file.
 */
#ifndef ARMDYN_FUZZY_H
#define ARMDYN_FUZZY_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Number of fuzzy sets on each axis and on the output. */
#define ARMDYN_FUZZY_NSETS 7

#ifndef ARMDYN_FUZZY_API
#define ARMDYN_FUZZY_API
#endif

#ifndef ARMDYN_FUZZY_EMBEDDED
/** Rule base: rule[i][j] is the output set index (0 = NONE .. 6 = PONE) of the rule
 *  "IF x1 is set i AND x2 is set j". */
typedef struct armdyn_fuzzy {
    int rule[ARMDYN_FUZZY_NSETS][ARMDYN_FUZZY_NSETS];
} armdyn_fuzzy;

/** sizeof(armdyn_fuzzy), so that a foreign caller can check its layout. */
size_t armdyn_fuzzy_sizeof(void);
#endif

/** 0 if every rule entry is in 0..ARMDYN_FUZZY_NSETS-1, else 1 + the flat index of the
 *  first bad entry. Call once after filling the struct. */
ARMDYN_FUZZY_API int armdyn_fuzzy_check(const armdyn_fuzzy *f);

/** Crisp output in [1/18, 17/18] for normalized inputs x1, x2. Inputs are clipped to
 *  [0, 1] (so +-inf saturate); a NaN input, or a bad rule entry, gives NaN. */
ARMDYN_FUZZY_API double armdyn_fuzzy_infer(const armdyn_fuzzy *f, double x1, double x2);

#ifndef ARMDYN_FUZZY_EMBEDDED
/** out[k] = armdyn_fuzzy_infer(f, x1[k], x2[k]) for k < n (batch and benchmark helper). */
void armdyn_fuzzy_infer_n(const armdyn_fuzzy *f, size_t n, const double *x1,
                          const double *x2, double *out);
#endif

#ifdef __cplusplus
}
#endif

#endif /* ARMDYN_FUZZY_H */
