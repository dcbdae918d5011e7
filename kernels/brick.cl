/* The book's brick (Listing 6.2): the first pattern.  kernels/shade.cl
 * includes it (-DPATTERN_SOURCE=brick.cl) and calls the pattern contract at
 * the end of this file (see baker/patterns/__init__.py).
 *
 * P is the pattern's vector: offsets -DP_<NAME> from baker/patterns/brick.py
 * PARAMS (BrickColor, MortarColor, BrickSize, BrickPct).
 * NumPy twin and ground truth: baker/patterns/brick.py.
 */
#ifndef BRICK_CL
#define BRICK_CL

#include <baker.h>
#include <pulse.h>

#if !defined(P_BRICK_COLOR) || !defined(P_MORTAR_COLOR) || !defined(P_BRICK_SIZE) || \
    !defined(P_BRICK_PCT) || !defined(AA_MAX_ROWS)
#error "brick vector layout missing: build with baker/patterns kernel_defines"
#endif

/* Listing 6.2's useBrick.x * useBrick.y at modeling position (x, y), after
 * the row offset: 1 = brick, 0 = mortar. */
inline real brick_point(real2 mc, __constant real *P)
{
    real2 position = (real2)(mc.x / P[P_BRICK_SIZE], mc.y / P[P_BRICK_SIZE + 1]);
    if (fract1(position.y * (real)0.5) > (real)0.5)
        position.x += (real)0.5;
    position.x = fract1(position.x);
    position.y = fract1(position.y);
    return step1(position.x, P[P_BRICK_PCT]) * step1(position.y, P[P_BRICK_PCT + 1]);
}


/* ------------------------------------------------------------------------
 * Antialiasing (brick.cl, -DAA_MODE).  Everything below works in pattern
 * space, q = MCposition / BrickSize: one brick cell is the unit square, rows
 * are y in [k, k+1), odd rows (fract(y/2) > 1/2) shifted by +1/2 in x.  A
 * texel's footprint is the parallelogram c + s*a + t*b, s, t in [-1/2, 1/2],
 * with a = Qi.xy / BrickSize and b = Qj.xy / BrickSize (exact, per triangle).
 * NumPy twins: baker/patterns/brick.py (coverage_* and crosses_edge).
 * ---------------------------------------------------------------------- */

/* Brick fraction of the axis-aligned box [x0, x1] x [y0, y1] (pattern
 * space), exact: sum over the two row parities of (mean of the x pulse
 * train with that parity's offset) * (mean of that parity's bands in y). */
inline real box_coverage(real x0, real x1, real y0, real y1, __constant real *P)
{
    real px = P[P_BRICK_PCT], py = P[P_BRICK_PCT + 1];
    real h = y1 - y0;
    real2 band;
    if (h > (real)BOX_MIN_WIDTH) {
        band = (band_integral(y1, py) - band_integral(y0, py)) / h;
    } else {
        real ym = (real)0.5 * (y0 + y1);
        real in_band = step1(fract1(ym), py);
        band = fract1(ym * (real)0.5) > (real)0.5 ? (real2)(0, in_band) : (real2)(in_band, 0);
    }
    return pulse_mean(x0, x1, (real)0, px) * band.x + pulse_mean(x0, x1, (real)0.5, px) * band.y;
}

/* Mean of pulse_integral (F) over [u, v] (either order): the footprint's
 * cross-section edge sweeps x linearly, and the integral of F(x(y)) dy is
 * dy * (mean of F over the x range).  Small ranges use the kink form
 * mean = F(mid) + sum over kinks k in [lo, hi] of ds_k ((hi-k)^2/(2d) - max(mid-k, 0))
 * (F is piecewise linear: slope 1 on [n, n+p), 0 on [n+p, n+1); kinks
 * ds = -1 at n+p, +1 at n+1), which has no cancellation in float. */
inline real pulse_integral_mean(real u, real v, real p)
{
    real lo = fmin1(u, v), hi = fmax1(u, v);
    real n = floor1(lo);
    lo -= n;
    hi -= n; /* lo in [0, 1) */
    real d = hi - lo;
    real mid = (real)0.5 * (lo + hi);
    real mean;
    if (d > (real)1) {
        /* wide: closed-form second integral, differenced (d >= 1: no cancellation) */
        real nh = floor1(hi), rh = hi - nh, rl = lo;
        real f2h = p * nh * (nh - (real)1) * (real)0.5 + nh * (p - (real)0.5 * p * p) +
                   nh * p * rh + (rh < p ? (real)0.5 * rh * rh : p * (rh - (real)0.5 * p));
        real f2l = rl < p ? (real)0.5 * rl * rl : p * (rl - (real)0.5 * p);
        mean = (f2h - f2l) / d;
    } else {
        mean = pulse_integral(mid, p);
        if (d > (real)BOX_MIN_WIDTH) {
            real k1 = p, k2 = (real)1, k3 = (real)1 + p; /* hi < 2 */
            if (k1 >= lo && k1 <= hi)
                mean -= (hi - k1) * (hi - k1) / ((real)2 * d) - fmax1(mid - k1, (real)0);
            if (k2 >= lo && k2 <= hi)
                mean += (hi - k2) * (hi - k2) / ((real)2 * d) - fmax1(mid - k2, (real)0);
            if (k3 >= lo && k3 <= hi)
                mean -= (hi - k3) * (hi - k3) / ((real)2 * d) - fmax1(mid - k3, (real)0);
        }
    }
    return n * p + mean;
}


/* x offset, at height e above the lowest vertex, of the boundary chain
 * that climbs edge `first` and then edge `second` (both with y >= 0). */
inline real chain_x(real e, real2 first, real2 second)
{
    if (e < first.y)
        return first.x * (e / first.y);
    real t = second.y > (real)0 ? (e - first.y) / second.y : (real)0;
    return first.x + second.x * fmin1(t, (real)1);
}

/* --aa analytic: the brick fraction of the footprint parallelogram
 * (c, a, b), integrated exactly.  Only the brick bands y in [k, k + p.y)
 * contribute; in row k the pattern is the x pulse train shifted by 1/2 for
 * odd k, so the footprint is split at brick-row (and band) boundaries and
 * the half-brick offset is integrated exactly.  Between the heights of its
 * vertices the footprint's cross-section [xl(y), xr(y)] is linear in y, so
 * each piece (band x vertex interval) is
 *     dy * (mean F over xr's range - mean F over xl's range).
 * Axis-aligned footprints take the one-box shortcut; collapsed ones (no
 * area) and ones taller than AA_MAX_ROWS rows use their bounding box. */
inline real analytic_coverage(real2 c, real2 a, real2 b, __constant real *P)
{
    c -= (real2)(floor1(c.x), (real)2 * floor1(c.y * (real)0.5)); /* small numbers, same parity */
    real ax = fabs1(a.x), ay = fabs1(a.y), bx = fabs1(b.x), by = fabs1(b.y);
    real W = ax + bx, H = ay + by;
    real adet = fabs1(a.x * b.y - a.y * b.x);
    real eps = (real)1e-6;
    int aligned = (ay <= eps * H && bx <= eps * W) || (ax <= eps * W && by <= eps * H);
    if (aligned || !(adet > (real)1e-4 * W * H) ||
        floor1(c.y + (real)0.5 * H) - floor1(c.y - (real)0.5 * H) >= (real)AA_MAX_ROWS)
        return box_coverage(c.x - (real)0.5 * W, c.x + (real)0.5 * W,
                            c.y - (real)0.5 * H, c.y + (real)0.5 * H, P);
    real px = P[P_BRICK_PCT], py = P[P_BRICK_PCT + 1];
    /* edges pointing up (A.y, B.y >= 0); lowest vertex lo = c - (A + B)/2;
     * the two chains lo -> lo+A -> top and lo -> lo+B -> top bound it */
    real2 A = a.y < (real)0 ? -a : a, B = b.y < (real)0 ? -b : b;
    real2 lo = c - (real)0.5 * (A + B);
    real h1 = fmin1(A.y, B.y), h2 = fmax1(A.y, B.y);
    real ys[4] = {(real)0, h1, h2, H}; /* vertex heights above lo.y */
    real total = 0;
    real row = floor1(lo.y);
    for (int r = 0; r < AA_MAX_ROWS && row <= lo.y + H; ++r, row += (real)1) {
        real off = (row - (real)2 * floor1(row * (real)0.5)) > (real)0.5 ? (real)0.5 : (real)0;
        real x0 = lo.x + off;
        for (int s = 0; s < 3; ++s) {
            real e0 = fmax1(row - lo.y, ys[s]), e1 = fmin1(row + py - lo.y, ys[s + 1]);
            if (!(e1 > e0))
                continue;
            /* the chains at heights e0, e1 (linear in between) */
            real ua0 = chain_x(e0, A, B), ua1 = chain_x(e1, A, B);
            real ub0 = chain_x(e0, B, A), ub1 = chain_x(e1, B, A);
            /* convex: one chain is left of the other over the whole piece */
            real sgn = (ua0 + ua1) >= (ub0 + ub1) ? (real)1 : (real)-1;
            total += sgn * (e1 - e0) * (pulse_integral_mean(x0 + ua0, x0 + ua1, px) -
                                        pulse_integral_mean(x0 + ub0, x0 + ub1, px));
        }
    }
    return clamp1(total / adet, (real)0, (real)1);
}

/* --aa smooth: the book's suggestion; smoothstep over the footprint's
 * bounding-box width per axis, row offset decided at the texel centre. */
inline real smooth_coverage(real2 c, real2 a, real2 b, __constant real *P)
{
    real2 q = c;
    if (fract1(q.y * (real)0.5) > (real)0.5)
        q.x += (real)0.5;
    real wx = fabs1(a.x) + fabs1(b.x), wy = fabs1(a.y) + fabs1(b.y);
    return smooth_pulse(fract1(q.x), wx, P[P_BRICK_PCT]) *
           smooth_pulse(fract1(q.y), wy, P[P_BRICK_PCT + 1]);
}

/* --aa adaptive: 1 when the footprint (c, a, b) may contain a brick/mortar
 * edge or a row boundary, 0 when the pattern is provably constant on it.
 * Conservative and exact: the footprint's bounding box, widened by a margin
 * larger than the rounding of any sample position, is tested against the
 * row, band and brick intervals. */
inline int crosses_edge(real2 c, real2 a, real2 b, __constant real *P)
{
    real margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (fabs1(c.x) + fabs1(c.y));
    real hw = (real)0.5 * (fabs1(a.x) + fabs1(b.x)) + margin;
    real hh = (real)0.5 * (fabs1(a.y) + fabs1(b.y)) + margin;
    real y0 = c.y - hh, y1 = c.y + hh;
    real row = floor1(y0);
    if (y1 >= row + (real)1)
        return 1;
    real py = P[P_BRICK_PCT + 1];
    if (y0 - row > py)
        return 0; /* all in the mortar band */
    if (y1 - row >= py)
        return 1;
    real off = (row - (real)2 * floor1(row * (real)0.5)) > (real)0.5 ? (real)0.5 : (real)0;
    real x0 = c.x - hw + off, x1 = c.x + hw + off;
    real col = floor1(x0);
    if (x1 >= col + (real)1)
        return 1;
    real px = P[P_BRICK_PCT];
    return !((x1 - col < px) || (x0 - col > px));
}

/* ---------------------------------------------------- pattern contract --
 * mc: modeling position of the texel centre; qi, qj: the texel footprint's
 * edges (exact, per triangle); pattern space is q = mc.xy / BrickSize. */

inline real pattern_point(real3 mc, __constant real *P)
{
    return brick_point(mc.xy, P);
}

inline real pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
    return smooth_coverage(mc.xy / bs, qi.xy / bs, qj.xy / bs, P);
}

inline real pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
    return analytic_coverage(mc.xy / bs, qi.xy / bs, qj.xy / bs, P);
}

inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
    return crosses_edge(mc.xy / bs, qi.xy / bs, qj.xy / bs, P);
}

#ifdef SHADE_VECTOR_TYPES
/* pattern_point for a run of texels (kernels/shade.cl's vector path, which
 * defines realv and intv; other includers, e.g. preview.cl, skip this):
 * brick_point's operations lane by lane, its branch a select. */
#define PATTERN_POINT_V 1
inline realv pattern_point_v(realv x, realv y, realv z, __constant real *P)
{
    realv px = x / P[P_BRICK_SIZE], py = y / P[P_BRICK_SIZE + 1];
    realv half_y = py * (real)0.5;
    px = VSEL(px, px + (real)0.5,
                vmin(half_y - vfloor(half_y), (realv)FRACT_MAX) > (realv)0.5);
    px = vmin(px - vfloor(px), (realv)FRACT_MAX);
    py = vmin(py - vfloor(py), (realv)FRACT_MAX);
    realv bx = VSEL((realv)1, (realv)0, (realv)P[P_BRICK_PCT] < px);
    realv by = VSEL((realv)1, (realv)0, (realv)P[P_BRICK_PCT + 1] < py);
    return bx * by;
}

/* pattern_may_cross for a run (crosses_edge's tests, lane by lane, as
 * selects): the lanes that need the integral.  qi, qj: the triangle's. */
inline intv pattern_may_cross_v(realv x, realv y, real3 qi, real3 qj, __constant real *P)
{
    real2 bs = (real2)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1]);
    realv cx = x / bs.x, cy = y / bs.y;
    real2 a = qi.xy / bs, b = qj.xy / bs;
    realv margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (vabs(cx) + vabs(cy));
    realv hw = (real)0.5 * (fabs1(a.x) + fabs1(b.x)) + margin;
    realv hh = (real)0.5 * (fabs1(a.y) + fabs1(b.y)) + margin;
    realv y0 = cy - hh, y1 = cy + hh;
    realv row = vfloor(y0);
    intv rows = y1 >= row + (real)1;
    real py = P[P_BRICK_PCT + 1];
    intv mortar = y0 - row > (realv)py;
    intv band = y1 - row >= (realv)py;
    realv off = VSEL((realv)0, (realv)0.5, (row - (real)2 * vfloor(row * (real)0.5)) > (real)0.5);
    realv x0 = cx - hw + off, x1 = cx + hw + off;
    realv col = vfloor(x0);
    intv cols = x1 >= col + (real)1;
    real px = P[P_BRICK_PCT];
    intv brick = !((x1 - col < (realv)px) || (x0 - col > (realv)px));
    return rows | (~mortar & (band | cols | brick));
}
#define PATTERN_MAY_CROSS_V 1

/* mix(a, b, t) as PoCL's: a + (b - a) * t, rounded at each step (separate
 * statements: nothing contracted to an fma) */
inline realv mix_v(realv a, realv b, realv t)
{
    realv d = b - a;
    d = d * t;
    return a + d;
}

/* pattern_albedo's channel c for a run */
#define PATTERN_ALBEDO_V(w, P, c) \
    mix_v((realv)((P)[P_MORTAR_COLOR + (c)]), (realv)((P)[P_BRICK_COLOR + (c)]), (w))
#endif

/* Listing 6.2's mix(MortarColor, BrickColor, useBrick) */
inline real3 pattern_albedo(real w, __constant real *P)
{
    real3 brick = (real3)(P[P_BRICK_COLOR], P[P_BRICK_COLOR + 1], P[P_BRICK_COLOR + 2]);
    real3 mortar = (real3)(P[P_MORTAR_COLOR], P[P_MORTAR_COLOR + 1], P[P_MORTAR_COLOR + 2]);
    return mix(mortar, brick, w);
}

#endif
