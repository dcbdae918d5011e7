/* The 3D brick (docs/conventions.md "The 3D brick", the book's section 6.4
 * exercise): z decides brick or mortar in depth too, and odd rows shift by
 * half a brick in x and z.
 * kernels/shade.cl includes it (-DPATTERN_SOURCE=brick3d.cl) and calls the
 * pattern contract below (baker/patterns/__init__.py); the filters are
 * kernels/pulse3.h's with BrickPct.xyz as the fractions and half a brick as
 * the row shift.
 *
 * P is the pattern's vector: offsets -DP_<NAME> from baker/patterns/brick3d.py
 * VECTOR (BrickColor, MortarColor, BrickSize.xyz, BrickPct.xyz).  Pattern
 * space is q = position / BrickSize: a brick cell is the unit cube.
 * NumPy twin and ground truth: baker/patterns/brick3d.py.
 */
#ifndef BRICK3D_CL
#define BRICK3D_CL

#include <baker.h>
#include <pulse3.h>

#if !defined(P_BRICK_COLOR) || !defined(P_MORTAR_COLOR) || !defined(P_BRICK_SIZE) || \
    !defined(P_BRICK_PCT)
#error "brick3d vector layout missing: build with baker/patterns kernel_defines"
#endif

#define BRICK_SHIFT ((real)0.5) /* odd rows shift by half a brick in x and z */

inline real3 brick_size3(__constant real *P)
{
    return (real3)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1], P[P_BRICK_SIZE + 2]);
}

inline real3 brick_pct3(__constant real *P)
{
    return (real3)(P[P_BRICK_PCT], P[P_BRICK_PCT + 1], P[P_BRICK_PCT + 2]);
}

inline real pattern_point(real3 mc, __constant real *P)
{
    return pulse3_point(mc / brick_size3(P), brick_pct3(P), BRICK_SHIFT);
}

inline real pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return pulse3_smooth(mc / bs, qi / bs, qj / bs, brick_pct3(P), BRICK_SHIFT);
}

inline real pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return pulse3_analytic(mc / bs, qi / bs, qj / bs, brick_pct3(P), BRICK_SHIFT);
}

#define PATTERN_MOMENT 1
inline real4 pattern_moment(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return pulse3_moment(mc / bs, qi / bs, qj / bs, brick_pct3(P), BRICK_SHIFT);
}

#define PATTERN_ANALYTIC_MOMENT 1
inline real pattern_analytic_moment(real3 mc, real3 qi, real3 qj, __constant real *P,
                                    real4 *moment)
{
    real3 bs = brick_size3(P);
    return pulse3_analytic_moment(mc / bs, qi / bs, qj / bs, brick_pct3(P), BRICK_SHIFT, moment);
}

inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return pulse3_may_cross(mc / bs, qi / bs, qj / bs, brick_pct3(P), BRICK_SHIFT);
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_MORTAR_COLOR, P_BRICK_COLOR);
}

#endif
