/* The name macros of the C drivers of the tests (c_driver.c, cross_driver.c,
 * cross_controller.c): they are compiled with -DARMDYN_NAME=<generated name> -DARMDYN_NQ=<n>
 * -DARMDYN_NP=<p> and the generated header -include'd; FN(_torque) names <name>_torque. For
 * a generated controller the name is its prefix (FN(_step) names ur5_spong_fuzzy_step,
 * FN(_ctx) its context type). */
#ifndef ARMDYN_FN_H
#define ARMDYN_FN_H

#if !defined(ARMDYN_NAME) || !defined(ARMDYN_NQ) || !defined(ARMDYN_NP)
#error "define ARMDYN_NAME, ARMDYN_NQ and ARMDYN_NP and -include the generated header"
#endif

#define ARMDYN_CAT_(a, b) a##b
#define ARMDYN_CAT(a, b) ARMDYN_CAT_(a, b)
#define FN(suffix) ARMDYN_CAT(ARMDYN_NAME, suffix)

#endif
