/* The book's brick (Listing 6.2): the first pattern.  kernels/shade.cl
 * includes it (-DPATTERN_SOURCE=brick.cl) and calls the pattern contract
 * below (see baker/patterns/__init__.py); the filters are kernels/pulse2.h's
 * with BrickPct as the fractions and half a brick as the row shift.
 *
 * P is the pattern's vector: offsets -DP_<NAME> from baker/patterns/brick.py
 * PARAMS (BrickColor, MortarColor, BrickSize, BrickPct).  Pattern space is
 * q = MCposition.xy / BrickSize.  NumPy twin and ground truth:
 * baker/patterns/brick.py.
 */
#ifndef BRICK_CL
#define BRICK_CL

#include <baker.h>
#include <pulse2.h>

#if !defined(P_BRICK_COLOR) || !defined(P_MORTAR_COLOR) || !defined(P_BRICK_SIZE) || \
    !defined(P_BRICK_PCT)
#error "brick vector layout missing: build with baker/patterns kernel_defines"
#endif

#define BRICK_SHIFT ((real)0.5) /* odd rows shift by half a brick */

inline real2 brick_size(__constant real *P)
{
    return (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
}

inline real2 brick_pct(__constant real *P)
{
    return (real2)(P[P_BRICK_PCT], P[P_BRICK_PCT + 1]);
}

inline real pattern_point(real3 mc, __constant real *P)
{
    real2 q = (real2)(mc.x / P[P_BRICK_SIZE], mc.y / P[P_BRICK_SIZE + 1]);
    return pulse2_point(q, brick_pct(P), BRICK_SHIFT);
}

inline real pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_smooth(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT);
}

inline real pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_analytic(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT);
}

#define PATTERN_MOMENT 1
inline real4 pattern_moment(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_moment(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT);
}

#define PATTERN_ANALYTIC_MOMENT 1
inline real pattern_analytic_moment(real3 mc, real3 qi, real3 qj, __constant real *P,
                                    real4 *moment)
{
    real2 bs = brick_size(P);
    return pulse2_analytic_moment(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT, moment);
}

inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_may_cross(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT);
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_MORTAR_COLOR, P_BRICK_COLOR);
}

#ifdef SHADE_VECTOR_TYPES
/* The vector path's contract (kernels/shade.cl): runs of texels. */
#define PATTERN_POINT_V 1
inline realv pattern_point_v(realv x, realv y, realv z, __constant real *P)
{
    realv qx = x / P[P_BRICK_SIZE], qy = y / P[P_BRICK_SIZE + 1];
    return pulse2_point_v(qx, qy, brick_pct(P), BRICK_SHIFT);
}

#define PATTERN_MAY_CROSS_V 1
inline intv pattern_may_cross_v(realv x, realv y, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_may_cross_v(x / bs.x, y / bs.y, qi.xy / bs, qj.xy / bs, brick_pct(P),
                              BRICK_SHIFT);
}

/* pattern_albedo's channel c for a run */
#define PATTERN_ALBEDO_V(w, P, c) \
    mix_v((realv)((P)[P_MORTAR_COLOR + (c)]), (realv)((P)[P_BRICK_COLOR + (c)]), (w))
#endif

#endif
