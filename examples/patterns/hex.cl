/* Hexagonal tiles: tiles on a triangular lattice of `spacing` (centre to
 * centre), `grout` between neighbours.  A point is tile when its hexagonal
 * distance to the nearest centre (the largest of its distances along the
 * three directions to the neighbours) is at most (spacing - grout) / 2.
 * Weight form: 1 tile, 0 grout.  It says where its edges can be
 * (pattern_may_cross), so --aa adaptive:N samples only texels near them.
 *
 * @pattern hex
 * @dim 2
 * @param spacing      float  0.2             [1e-6, 1e6]  centre-to-centre distance of neighbouring tiles
 * @param grout        float  0.02            [0, 1e6]     grout width between two tiles
 * @param tile         colour 0.18,0.42,0.55               the tiles
 * @param grout_colour colour 0.86,0.85,0.8                the grout
 * @feature spacing
 * @period spacing, spacing * sqrt(3), 0
 */
#include <pulse.h> /* mix_colours */

#define HEX_S3 ((real)0.86602540378443865) /* sqrt(3) / 2 */

/* the hexagonal norm: max |v . u| over u at 0, 60 and 120 degrees */
inline real hex_norm(real2 v)
{
    real a = fabs(v.x);
    real b = fabs((real)0.5 * v.x + HEX_S3 * v.y);
    real c = fabs((real)0.5 * v.x - HEX_S3 * v.y);
    return fmax(a, fmax(b, c));
}

/* hexagonal distance from p to the nearest tile centre (i + j/2, j sqrt(3)/2) d:
 * the nearest is a corner of the lattice parallelogram holding p */
inline real hex_distance(real2 p, real d)
{
    real jr = p.y / (d * HEX_S3);
    real j = floor(jr);
    real i = floor(p.x / d - (real)0.5 * jr);
    real best = INFINITY;
    for (int dj = 0; dj < 2; ++dj)
        for (int di = 0; di < 2; ++di) {
            real cj = j + (real)dj, ci = i + (real)di;
            real2 c = (real2)((ci + (real)0.5 * cj) * d, cj * d * HEX_S3);
            best = fmin(best, hex_norm(p - c));
        }
    return best;
}

inline real pattern_point(real3 p, __constant real *P)
{
    real d = P[P_SPACING];
    return hex_distance(p.xy, d) <= (real)0.5 * (d - P[P_GROUT]) ? (real)1 : (real)0;
}

/* The footprint lies within (|qi| + |qj|) / 2 of its centre, and the
 * hexagonal distance changes by at most the distance moved: it is constant
 * unless the centre is that close to the tile's edge (with a margin for
 * float rounding). */
inline int pattern_may_cross(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real d = P[P_SPACING];
    real r = (real)0.5 * (length(qi.xy) + length(qj.xy));
    real edge = (real)0.5 * (d - P[P_GROUT]);
    return fabs(hex_distance(p.xy, d) - edge) <= r * (real)1.001 + (real)1e-5 * d;
}

inline real3 pattern_albedo(real w, __constant real *P)
{
    return mix_colours(w, P, P_GROUT_COLOUR, P_TILE);
}
