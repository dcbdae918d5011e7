/* The filters of a 2D pulse-train pattern, for a pattern's source to call
 * (kernels/brick.cl; the contract: baker/patterns/__init__.py).  They take
 * the pattern's fractions and row shift as arguments and read no vector.
 *
 * Pattern space: one cell is the unit square; rows are y in [k, k+1); in
 * row k the weight is pulse(x + off_k, pct.x) * pulse(y, pct.y), pulse = 1
 * on [0, p) mod 1, off_k = shift on odd rows (fract(y/2) > 1/2), else 0.
 * The book's brick is pct = BrickPct, shift 1/2; a checkerboard is
 * pct = (1/2, 1), shift 1/2.  A texel's footprint is the parallelogram
 * c + s*a + t*b, s, t in [-1/2, 1/2] (exact, per triangle).
 * NumPy twins: baker/patterns/_pulse.py (point2, box2, analytic2, smooth2,
 * may_cross2).  Needs -DAA_MAX_ROWS (_pulse.py defines2).
 */
#ifndef PULSE2_H
#define PULSE2_H

#include <baker.h>
#include <pulse.h>
#include <poly.h>

#ifndef AA_MAX_ROWS
#error "AA_MAX_ROWS missing: build with the pattern's defines (baker/patterns/_pulse.py)"
#endif

/* --aa none: the weight at pattern-space point q (1 or 0). */
inline real pulse2_point(real2 q, real2 pct, real shift)
{
    if (fract1(q.y * (real)0.5) > (real)0.5)
        q.x += shift;
    q.x = fract1(q.x);
    q.y = fract1(q.y);
    return step1(q.x, pct.x) * step1(q.y, pct.y);
}

/* The weight's mean over the axis-aligned box [x0, x1] x [y0, y1], exact:
 * sum over the two row parities of (mean of the x pulse train with that
 * parity's shift) * (mean of that parity's bands in y). */
inline real pulse2_box(real x0, real x1, real y0, real y1, real2 pct, real shift)
{
    real2 band = band_means(y0, y1, pct.y);
    return pulse_mean(x0, x1, (real)0, pct.x) * band.x +
           pulse_mean(x0, x1, shift, pct.x) * band.y;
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

/* --aa analytic: the weight's mean over the footprint (c, a, b), exact.
 * Only the bands y in [k, k + pct.y) contribute; in row k the weight is
 * the x pulse train shifted by off_k, so the footprint is split at row
 * (and band) boundaries.  Between the heights of its vertices the
 * footprint's cross-section [xl(y), xr(y)] is linear in y, so each piece
 * (band x vertex interval) is
 *     dy * (mean F over xr's range - mean F over xl's range).
 * Axis-aligned footprints take the one-box shortcut; collapsed ones (no
 * area) and ones taller than AA_MAX_ROWS rows their bounding box. */
inline real pulse2_analytic(real2 c, real2 a, real2 b, real2 pct, real shift)
{
    c -= (real2)(floor1(c.x), (real)2 * floor1(c.y * (real)0.5)); /* small numbers, same parity */
    real ax = fabs1(a.x), ay = fabs1(a.y), bx = fabs1(b.x), by = fabs1(b.y);
    real W = ax + bx, H = ay + by;
    real adet = fabs1(a.x * b.y - a.y * b.x);
    real eps = (real)1e-6;
    int aligned = (ay <= eps * H && bx <= eps * W) || (ax <= eps * W && by <= eps * H);
    if (aligned || !(adet > (real)1e-4 * W * H) ||
        floor1(c.y + (real)0.5 * H) - floor1(c.y - (real)0.5 * H) >= (real)AA_MAX_ROWS)
        return pulse2_box(c.x - (real)0.5 * W, c.x + (real)0.5 * W,
                          c.y - (real)0.5 * H, c.y + (real)0.5 * H, pct, shift);
    real px = pct.x, py = pct.y;
    /* edges pointing up (A.y, B.y >= 0); lowest vertex lo = c - (A + B)/2;
     * the two chains lo -> lo+A -> top and lo -> lo+B -> top bound it */
    real2 A = a.y < (real)0 ? -a : a, B = b.y < (real)0 ? -b : b;
    real2 lo = c - (real)0.5 * (A + B);
    real h1 = fmin1(A.y, B.y), h2 = fmax1(A.y, B.y);
    real ys[4] = {(real)0, h1, h2, H}; /* vertex heights above lo.y */
    real total = 0;
    real row = floor1(lo.y);
    for (int r = 0; r < AA_MAX_ROWS && row <= lo.y + H; ++r, row += (real)1) {
        real x0 = lo.x + row_shift(row, shift);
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

/* --aa analytic, lit: the first and second moments about the footprint's
 * centre of
 * the part of the (s, t) square where the weight is 1 (the integrals of s,
 * t, s^2 and t^2 over it; the square's area is 1), exact.  The square is cut at
 * each row's band, then at each brick's x interval; each convex piece's
 * moments by the shoelace formulas, and their areas summed into *area (the
 * weight's mean over the footprint, exact: pulse2_analytic's value but for
 * rounding).  Footprints over more than MOMENT_MAX_CELLS cells
 * (bounding-box count): moments 0 and *area -1 (not taken). */
inline real4 pulse2_moment_area(real2 c, real2 a, real2 b, real2 pct, real shift, real *area)
{
    *area = -1;
    c -= (real2)(floor1(c.x), (real)2 * floor1(c.y * (real)0.5));
    real hx = (real)0.5 * (fabs1(a.x) + fabs1(b.x));
    real hy = (real)0.5 * (fabs1(a.y) + fabs1(b.y));
    real row = floor1(c.y - hy);
    real4 total = (real4)(0, 0, 0, 0);
    if ((floor1(c.y + hy) - row + (real)1) * ((real)2 * hx + (real)2) > (real)MOMENT_MAX_CELLS)
        return total;
    *area = 0;
    for (int r = 0; r < MOMENT_MAX_CELLS && row <= c.y + hy; ++r, row += (real)1) {
        st_poly q = {{-0.5, 0.5, 0.5, -0.5}, {-0.5, -0.5, 0.5, 0.5}, 4};
        clip_poly(&q, c.y - row, a.y, b.y);
        clip_poly(&q, row + pct.y - c.y, -a.y, -b.y);
        if (q.n < 3)
            continue;
        real x0 = c.x + row_shift(row, shift);
        /* the bricks the row's piece reaches (its own x range) */
        real lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < q.n; ++i) {
            real x = x0 + a.x * q.s[i] + b.x * q.t[i];
            lo = fmin1(lo, x);
            hi = fmax1(hi, x);
        }
        real m1 = floor1(hi), m = floor1(lo);
        for (int k = 0; k < MOMENT_MAX_CELLS && m <= m1; ++k, m += (real)1) {
            st_poly z = q;
            clip_poly(&z, x0 - m, a.x, b.x);
            clip_poly(&z, m + pct.x - x0, -a.x, -b.x);
            total += poly_moment_area(&z, area);
        }
    }
    return total;
}

/* pulse2_moment_area's moments alone */
inline real4 pulse2_moment(real2 c, real2 a, real2 b, real2 pct, real shift)
{
    real area;
    return pulse2_moment_area(c, a, b, pct, shift, &area);
}

/* --aa analytic, lit: the weight's mean over the footprint and the moments
 * of its "1" part (*m) from one clipping (pulse2_moment_area); a footprint
 * over more than MOMENT_MAX_CELLS cells takes pulse2_analytic, moments 0. */
inline real pulse2_analytic_moment(real2 c, real2 a, real2 b, real2 pct, real shift, real4 *m)
{
    real area;
    *m = pulse2_moment_area(c, a, b, pct, shift, &area);
    return area < (real)0 ? pulse2_analytic(c, a, b, pct, shift)
                          : clamp1(area, (real)0, (real)1);
}

/* --aa smooth: the book's suggestion; smoothstep over the footprint's
 * bounding-box width per axis, row shift decided at the texel centre. */
inline real pulse2_smooth(real2 c, real2 a, real2 b, real2 pct, real shift)
{
    real2 q = c;
    if (fract1(q.y * (real)0.5) > (real)0.5)
        q.x += shift;
    real wx = fabs1(a.x) + fabs1(b.x), wy = fabs1(a.y) + fabs1(b.y);
    return smooth_pulse(fract1(q.x), wx, pct.x) * smooth_pulse(fract1(q.y), wy, pct.y);
}

/* --aa adaptive: 1 when the footprint (c, a, b) may contain an edge or a
 * row boundary, 0 when the weight is provably constant on it.
 * Conservative and exact: the footprint's bounding box, widened by a margin
 * larger than the rounding of any sample position, is tested against the
 * row, band and pulse intervals. */
inline int pulse2_may_cross(real2 c, real2 a, real2 b, real2 pct, real shift)
{
    real margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (fabs1(c.x) + fabs1(c.y));
    real hw = (real)0.5 * (fabs1(a.x) + fabs1(b.x)) + margin;
    real hh = (real)0.5 * (fabs1(a.y) + fabs1(b.y)) + margin;
    real y0 = c.y - hh, y1 = c.y + hh;
    real row = floor1(y0);
    if (y1 >= row + (real)1)
        return 1;
    if (y0 - row > pct.y)
        return 0; /* all in the band's gap */
    if (y1 - row >= pct.y)
        return 1;
    real off = row_shift(row, shift);
    real x0 = c.x - hw + off, x1 = c.x + hw + off;
    real col = floor1(x0);
    if (x1 >= col + (real)1)
        return 1;
    return !((x1 - col < pct.x) || (x0 - col > pct.x));
}

#ifdef SHADE_VECTOR_TYPES
/* pulse2_point for a run of texels (kernels/shade.cl's vector path, which
 * defines realv and intv; other includers, e.g. preview.cl, skip this):
 * its operations lane by lane, its branch a select.  qx, qy: pattern space. */
inline realv pulse2_point_v(realv qx, realv qy, real2 pct, real shift)
{
    realv half_y = qy * (real)0.5;
    qx = VSEL(qx, qx + shift, vmin(half_y - vfloor(half_y), (realv)FRACT_MAX) > (realv)0.5);
    qx = vmin(qx - vfloor(qx), (realv)FRACT_MAX);
    qy = vmin(qy - vfloor(qy), (realv)FRACT_MAX);
    realv bx = VSEL((realv)1, (realv)0, (realv)pct.x < qx);
    realv by = VSEL((realv)1, (realv)0, (realv)pct.y < qy);
    return bx * by;
}

/* pulse2_may_cross for a run (its tests, lane by lane, as selects): the
 * lanes that need the integral.  cx, cy: the centres; a, b: the
 * triangle's footprint edges, all in pattern space. */
inline intv pulse2_may_cross_v(realv cx, realv cy, real2 a, real2 b, real2 pct, real shift)
{
    realv margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (vabs(cx) + vabs(cy));
    realv hw = (real)0.5 * (fabs1(a.x) + fabs1(b.x)) + margin;
    realv hh = (real)0.5 * (fabs1(a.y) + fabs1(b.y)) + margin;
    realv y0 = cy - hh, y1 = cy + hh;
    realv row = vfloor(y0);
    intv rows = y1 >= row + (real)1;
    intv gap = y0 - row > (realv)pct.y;
    intv band = y1 - row >= (realv)pct.y;
    realv off =
        VSEL((realv)0, (realv)shift, (row - (real)2 * vfloor(row * (real)0.5)) > (real)0.5);
    realv x0 = cx - hw + off, x1 = cx + hw + off;
    realv col = vfloor(x0);
    intv cols = x1 >= col + (real)1;
    intv pulse = !((x1 - col < (realv)pct.x) || (x0 - col > (realv)pct.x));
    return rows | (~gap & (band | cols | pulse));
}
#endif

#endif
