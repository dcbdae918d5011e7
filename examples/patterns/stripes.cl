/* Stripes along x: colour_a for the first `fill` of every `period`, then
 * colour_b.  A 2D pulse train (kernels/pulse2.h) with fractions (fill, 1)
 * and no row shift, so --aa analytic is exact.
 *
 * @pattern stripes
 * @dim 2
 * @param period   float  0.2              [1e-6, 1e6]  stripe-to-stripe distance, pattern units
 * @param fill     float  0.5              [0, 1]       fraction of the period in colour_a
 * @param colour_a colour 0.75,0.22,0.17                the stripes
 * @param colour_b colour 0.93,0.9,0.82                 between them
 * @feature period
 * @period period, 2 * period, 0
 */
#include <pulse2.h>

#define STRIPES_SHIFT ((real)0)

inline real2 stripes_pct(__constant real *P)
{
    return (real2)(P[P_FILL], (real)1);
}

inline real pattern_point(real3 p, __constant real *P)
{
    return pulse2_point(p.xy / P[P_PERIOD], stripes_pct(P), STRIPES_SHIFT);
}

inline real pattern_analytic(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real s = P[P_PERIOD];
    return pulse2_analytic(p.xy / s, qi.xy / s, qj.xy / s, stripes_pct(P), STRIPES_SHIFT);
}

inline real pattern_smooth(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real s = P[P_PERIOD];
    return pulse2_smooth(p.xy / s, qi.xy / s, qj.xy / s, stripes_pct(P), STRIPES_SHIFT);
}

inline int pattern_may_cross(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real s = P[P_PERIOD];
    return pulse2_may_cross(p.xy / s, qi.xy / s, qj.xy / s, stripes_pct(P), STRIPES_SHIFT);
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_COLOUR_B, P_COLOUR_A);
}
