/* The book's brick (Listing 6.2) written as a pattern file: the same
 * functions as the built-in --pattern brick (kernels/brick.cl), from the
 * pulse-train helpers, with its vector path, so it bakes as fast and as
 * exactly.  Parameters as the built-in's flags.
 *
 * @pattern brickwork
 * @dim 2
 * @param brick_color  colour 1,0.3,0.2                   brick colour, display values
 * @param mortar_color colour 0.85,0.86,0.84              mortar colour
 * @param brick_size   vec2   0.3,0.15     [1e-9, 1e9]    brick-to-brick distance incl. mortar, x and y
 * @param brick_pct    vec2   0.9,0.85     [0, 1]         fraction of brick_size that is brick
 * @feature brick_size.x
 * @period brick_size.x, 2 * brick_size.y, 0
 */
#ifndef BRICKWORK_CL
#include <pulse2.h>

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

/* the first and second moments of the footprint's brick part, for lit --aa analytic */
#define PATTERN_MOMENT 1
inline real4 pattern_moment(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = brick_size(P);
    return pulse2_moment(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT);
}

/* the weight and those moments from one clipping: lit --aa analytic's
 * texels whose footprint may cross an edge take both from it */
#define PATTERN_ANALYTIC_MOMENT 1
inline real pattern_analytic_moment(real3 mc, real3 qi, real3 qj, __constant real *P,
                                    real4 *moment)
{
    real2 bs = brick_size(P);
    return pulse2_analytic_moment(mc.xy / bs, qi.xy / bs, qj.xy / bs, brick_pct(P), BRICK_SHIFT,
                                  moment);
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
