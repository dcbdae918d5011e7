/* A checkerboard: the 2D pulse train with fractions (1/2, 1) and a row
 * shift of 1/2 (kernels/pulse2.h).  A pattern only the tests know
 * (tests/patterns/checker.py registers it); its squares are BrickSize.x / 2
 * by BrickSize.y, in BrickColor and MortarColor.
 */
#ifndef CHECKER_CL
#define CHECKER_CL

#include <pulse2.h>

#if !defined(P_BRICK_COLOR) || !defined(P_MORTAR_COLOR) || !defined(P_BRICK_SIZE)
#error "checker vector layout missing: build with baker/patterns kernel_defines"
#endif

#define CHECKER_PCT ((real2)((real)0.5, (real)1))
#define CHECKER_SHIFT ((real)0.5)

inline real2 checker_cell(__constant real *P)
{
    return (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
}

inline real pattern_point(real3 mc, __constant real *P)
{
    return pulse2_point(mc.xy / checker_cell(P), CHECKER_PCT, CHECKER_SHIFT);
}

inline real pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_smooth(mc.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline real pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_analytic(mc.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_may_cross(mc.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_MORTAR_COLOR, P_BRICK_COLOR);
}

#endif
