/* A checkerboard of `square`-sized squares in colour_a and colour_b: the
 * 2D pulse train (kernels/pulse2.h) with fractions (1/2, 1) and a row shift
 * of 1/2, so --aa analytic is exact.
 *
 * @pattern checker
 * @dim 2
 * @param square   vec2   0.1,0.1          [1e-6, 1e6]  a square's width and height, pattern units
 * @param colour_a colour 0.1,0.1,0.12                  the squares at the origin's right
 * @param colour_b colour 0.92,0.92,0.9                 the others
 * @feature square.x
 * @period 2 * square.x, 2 * square.y, 0
 */
#include <pulse2.h>

#define CHECKER_PCT ((real2)((real)0.5, (real)1))
#define CHECKER_SHIFT ((real)0.5)

/* pattern space: one cell (two squares wide, one high) is the unit square */
inline real2 checker_cell(__constant real *P)
{
    return (real2)((real)2 * P[P_SQUARE], P[P_SQUARE + 1]);
}

inline real pattern_point(real3 p, __constant real *P)
{
    return pulse2_point(p.xy / checker_cell(P), CHECKER_PCT, CHECKER_SHIFT);
}

inline real pattern_analytic(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_analytic(p.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline real pattern_smooth(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_smooth(p.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline int pattern_may_cross(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real2 s = checker_cell(P);
    return pulse2_may_cross(p.xy / s, qi.xy / s, qj.xy / s, CHECKER_PCT, CHECKER_SHIFT);
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_COLOUR_B, P_COLOUR_A);
}
