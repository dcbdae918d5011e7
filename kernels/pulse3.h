/* The filters of a 3D pulse-train pattern, for a pattern's source to call
 * (kernels/brick3d.cl; the contract: baker/patterns/__init__.py).  They
 * take the pattern's fractions and row shift as arguments and read no
 * vector.
 *
 * Pattern space: one cell is the unit cube; rows are y in [k, k+1); in row
 * k the weight is pulse(x + off_k, pct.x) pulse(y, pct.y) pulse(z + off_k,
 * pct.z), pulse = 1 on [0, p) mod 1, off_k = shift on odd rows, else 0 (the
 * 3D brick: BrickPct.xyz, half a brick).  A texel's footprint is
 * c + s*a + t*b, s, t in [-1/2, 1/2]; every coordinate is affine in (s, t),
 * so the filters work in the (s, t) square (area 1).
 * NumPy twins: baker/patterns/_pulse.py (point3, box3, analytic3, smooth3,
 * may_cross3).  Needs -DAA_MAX_ROWS, -DAA_MAX_BANDS, -DKINK_CELLS
 * (_pulse.py defines3).
 */
#ifndef PULSE3_H
#define PULSE3_H

#include <baker.h>
#include <pulse.h>
#include <poly.h>

#if !defined(AA_MAX_ROWS) || !defined(AA_MAX_BANDS) || !defined(KINK_CELLS)
#error "AA_MAX_ROWS, AA_MAX_BANDS, KINK_CELLS missing: build with the pattern's defines"
#endif

/* --aa none: the weight at pattern-space point q (1 or 0). */
inline real pulse3_point(real3 q, real3 pct, real shift)
{
    if (fract1(q.y * (real)0.5) > (real)0.5) {
        q.x += shift;
        q.z += shift;
    }
    return step1(fract1(q.x), pct.x) * step1(fract1(q.y), pct.y) * step1(fract1(q.z), pct.z);
}

/* Mean of (u - k)_+ over [lo, hi] (d = hi - lo, mid its centre). */
inline real ramp_mean(real lo, real hi, real d, real mid, real k)
{
    if (hi <= k)
        return (real)0;
    if (lo >= k)
        return mid - k;
    return (hi - k) * (hi - k) / ((real)2 * d);
}

/* Mean over [up, uq] of G(u) = integral from umin of (pulse - k), k the
 * pulse just above umin: the sum of its kinks' ramps, falling edges at
 * j + p and rising ones at j + 1 above umin (umin in [0, 1], the swept
 * range at most KINK_CELLS): small terms, no cancellation in float. */
inline real mean_g(real up, real uq, real umin, real p)
{
    real lo = fmin(up, uq), hi = fmax(up, uq);
    real d = hi - lo, mid = (real)0.5 * (lo + hi);
    real total = 0;
    for (int j = 0; j < KINK_CELLS + 2; ++j) {
        real kf = (real)j + p, kr = (real)j + (real)1;
        if (kf > umin)
            total -= ramp_mean(lo, hi, d, mid, kf);
        if (kr > umin)
            total += ramp_mean(lo, hi, d, mid, kr);
    }
    return total;
}

/* Second integral of the pulse train: integral over [0, x] of pulse_integral. */
inline real pulse_f2(real x, real p)
{
    real n = floor(x), r = x - n;
    real tail = r < p ? (real)0.5 * r * r : p * (r - (real)0.5 * p);
    return p * n * (n - (real)1) * (real)0.5 + n * (p - (real)0.5 * p * p) + n * p * r + tail;
}

/* Mean of pulse_integral over [up, uq] (wide polygons: differences of F2). */
inline real mean_f(real up, real uq, real p)
{
    real d = uq - up;
    if (fabs(d) > (real)1e-12)
        return (pulse_f2(uq, p) - pulse_f2(up, p)) / d;
    return pulse_integral((real)0.5 * (up + uq), p);
}

/* Area of the part of the counter-clockwise polygon q where the pulse
 * train (width p) of u = u0 + us*s + ut*t is 1, exactly, by the divergence
 * theorem: the field G(u) g / |g|^2 (g = (us, ut), G' = pulse - k) has
 * divergence pulse - k, so
 *     area = k * A + sum over edges PQ of (us e_t - ut e_s) / |g|^2 * mean G. */
inline real poly_pulse(const st_poly *q, real u0, real us, real ut, real p)
{
    if (q->n < 3)
        return (real)0;
    real area = 0, umin = INFINITY, umax = -INFINITY;
    for (int i = 0; i < q->n; ++i) {
        int j = i + 1 >= q->n ? 0 : i + 1;
        area += q->s[i] * q->t[j] - q->s[j] * q->t[i];
        real u = u0 + us * q->s[i] + ut * q->t[i];
        umin = fmin(umin, u);
        umax = fmax(umax, u);
    }
    area *= (real)0.5;
    real n0 = floor(umin); /* whole cells change nothing: small numbers */
    umin -= n0;
    umax -= n0;
    real g2 = us * us + ut * ut;
    if (!(umax - umin > (real)0) || !(g2 > (real)0)) /* u constant on it: the */
        return step1(umin - floor(umin), p) * area;  /* point value, GLSL's step */
    real k = umin - floor(umin) < p ? (real)1 : (real)0; /* the pulse just above umin */
    int wide = umax - umin > (real)KINK_CELLS;
    real total = 0;
    for (int i = 0; i < q->n; ++i) {
        int j = i + 1 >= q->n ? 0 : i + 1;
        real coef = (us * (q->t[j] - q->t[i]) - ut * (q->s[j] - q->s[i])) / g2;
        real up = u0 + us * q->s[i] + ut * q->t[i] - n0;
        real uq = u0 + us * q->s[j] + ut * q->t[j] - n0;
        total += coef * (wide ? mean_f(up, uq, p) : mean_g(up, uq, umin, p));
    }
    return wide ? total : k * area + total;
}

/* The weight's mean over the axis-aligned box [lo, hi], exact: per row
 * parity, its y band mean times the x and z pulse means with that parity's
 * shift. */
inline real pulse3_box(real3 lo, real3 hi, real3 pct, real shift)
{
    real2 band = band_means(lo.y, hi.y, pct.y);
    return band.x * pulse_mean(lo.x, hi.x, (real)0, pct.x) *
               pulse_mean(lo.z, hi.z, (real)0, pct.z) +
           band.y * pulse_mean(lo.x, hi.x, shift, pct.x) * pulse_mean(lo.z, hi.z, shift, pct.z);
}

/* One component of a real3 by index 0, 1, 2. */
inline real comp(real3 v, int k)
{
    return k == 0 ? v.x : (k == 1 ? v.y : v.z);
}

/* --aa analytic: the weight's mean over the footprint (c, a, b), exact.
 * The (s, t) square is cut at every row's y band (the row shift changes
 * between rows), then at the bands of the coordinate (x or z) that spans
 * fewer cells; on each piece the other coordinate's pulse train is
 * integrated exactly (poly_pulse).  Footprints over more than AA_MAX_ROWS
 * rows or AA_MAX_BANDS bands: their bounding box (pulse3_box). */
inline real pulse3_analytic(real3 c, real3 a, real3 b, real3 pct, real shift)
{
    c -= (real3)(floor(c.x), (real)2 * floor(c.y * (real)0.5), floor(c.z));
    real3 h = (real)0.5 * (fabs(a) + fabs(b));
    real row0 = floor(c.y - h.y);
    int wk = h.z <= h.x ? 2 : 0, uk = 2 - wk; /* banded, swept coordinate */
    real hw = comp(h, wk);
    if (floor(c.y + h.y) - row0 >= (real)AA_MAX_ROWS || (real)2 * hw + (real)1 >= AA_MAX_BANDS)
        return pulse3_box(c - h, c + h, pct, shift);
    real py = pct.y;
    real pw = comp(pct, wk), pu = comp(pct, uk);
    real cw = comp(c, wk), aw = comp(a, wk), bw = comp(b, wk);
    real cu = comp(c, uk), au = comp(a, uk), bu = comp(b, uk);
    real total = 0;
    real row = row0;
    for (int r = 0; r < AA_MAX_ROWS && row <= c.y + h.y; ++r, row += (real)1) {
        real off = row_shift(row, shift);
        st_poly q = {{-0.5, 0.5, 0.5, -0.5}, {-0.5, -0.5, 0.5, 0.5}, 4};
        clip_poly(&q, c.y - row, a.y, b.y);
        clip_poly(&q, row + py - c.y, -a.y, -b.y);
        if (q.n < 3)
            continue;
        real w0 = cw + off;
        real m1 = floor(w0 + hw), m = floor(w0 - hw);
        for (int k = 0; k < AA_MAX_BANDS && m <= m1; ++k, m += (real)1) {
            st_poly z = q;
            clip_poly(&z, w0 - m, aw, bw);
            clip_poly(&z, m + pw - w0, -aw, -bw);
            total += poly_pulse(&z, cu + off, au, bu, pu);
        }
    }
    return clamp(total, (real)0, (real)1);
}

/* --aa analytic, lit: the first and second moments about the footprint's
 * centre of
 * the part of the (s, t) square where the weight is 1 (the integrals of s,
 * t, s^2 and t^2 over it), exact: the square is cut at each row's y band, then at
 * each x and z cell's brick interval; each convex piece's moments by the
 * shoelace formulas (poly_moment_area), their areas summed into *area (the
 * weight's mean over the footprint: pulse3_analytic's value but for
 * rounding).  Footprints over more than MOMENT_MAX_CELLS cells
 * (bounding-box count): moments 0 and *area -1 (not taken). */
inline real4 pulse3_moment_area(real3 c, real3 a, real3 b, real3 pct, real shift, real *area)
{
    *area = -1;
    c -= (real3)(floor(c.x), (real)2 * floor(c.y * (real)0.5), floor(c.z));
    real3 h = (real)0.5 * (fabs(a) + fabs(b));
    real row = floor(c.y - h.y);
    real4 total = (real4)(0, 0, 0, 0);
    if ((floor(c.y + h.y) - row + (real)1) * ((real)2 * h.x + (real)2) *
            ((real)2 * h.z + (real)2) >
        (real)MOMENT_MAX_CELLS)
        return total;
    *area = 0;
    for (int r = 0; r < MOMENT_MAX_CELLS && row <= c.y + h.y; ++r, row += (real)1) {
        real off = row_shift(row, shift);
        st_poly q = {{-0.5, 0.5, 0.5, -0.5}, {-0.5, -0.5, 0.5, 0.5}, 4};
        clip_poly(&q, c.y - row, a.y, b.y);
        clip_poly(&q, row + pct.y - c.y, -a.y, -b.y);
        if (q.n < 3)
            continue;
        real x0 = c.x + off, z0 = c.z + off;
        real mx1 = floor(x0 + h.x), mx = floor(x0 - h.x);
        for (int i = 0; i < MOMENT_MAX_CELLS && mx <= mx1; ++i, mx += (real)1) {
            st_poly x = q;
            clip_poly(&x, x0 - mx, a.x, b.x);
            clip_poly(&x, mx + pct.x - x0, -a.x, -b.x);
            if (x.n < 3)
                continue;
            real mz1 = floor(z0 + h.z), mz = floor(z0 - h.z);
            for (int k = 0; k < MOMENT_MAX_CELLS && mz <= mz1; ++k, mz += (real)1) {
                st_poly z = x;
                clip_poly(&z, z0 - mz, a.z, b.z);
                clip_poly(&z, mz + pct.z - z0, -a.z, -b.z);
                total += poly_moment_area(&z, area);
            }
        }
    }
    return total;
}

/* pulse3_moment_area's moments alone */
inline real4 pulse3_moment(real3 c, real3 a, real3 b, real3 pct, real shift)
{
    real area;
    return pulse3_moment_area(c, a, b, pct, shift, &area);
}

/* --aa analytic, lit: the weight's mean over the footprint and the moments
 * of its "1" part (*m) from one clipping (pulse3_moment_area); a footprint
 * over more than MOMENT_MAX_CELLS cells takes pulse3_analytic, moments 0. */
inline real pulse3_analytic_moment(real3 c, real3 a, real3 b, real3 pct, real shift, real4 *m)
{
    real area;
    *m = pulse3_moment_area(c, a, b, pct, shift, &area);
    return area < (real)0 ? pulse3_analytic(c, a, b, pct, shift)
                          : clamp(area, (real)0, (real)1);
}

/* The smoothstep pulse, or the point's step where the footprint has no
 * width along this axis (a face of constant z, often exactly on a joint
 * plane such as z = 0, keeps the point's side there, not the smoothstep's 1/2). */
inline real smooth_or_step(real f, real w, real p)
{
    return w > (real)BOX_MIN_WIDTH ? smooth_pulse(f, w, p) : step1(f, p);
}

/* --aa smooth: the smoothstep pulse per axis over the footprint's
 * bounding-box width, row shift decided at the texel centre. */
inline real pulse3_smooth(real3 c, real3 a, real3 b, real3 pct, real shift)
{
    real off = fract1(c.y * (real)0.5) > (real)0.5 ? shift : (real)0;
    real3 w = fabs(a) + fabs(b);
    return smooth_or_step(fract1(c.x + off), w.x, pct.x) *
           smooth_or_step(fract1(c.y), w.y, pct.y) *
           smooth_or_step(fract1(c.z + off), w.z, pct.z);
}

/* Bounding interval [c - h, c + h] + off in one pulse cell: .x = all mortar,
 * .y = constant (all brick or all mortar). */
inline int2 axis_constant(real c, real h, real off, real p)
{
    real x0 = c - h + off, x1 = c + h + off;
    real col = floor(x0);
    int one = x1 < col + (real)1;
    return (int2)(one && x0 - col > p, one && (x1 - col < p || x0 - col > p));
}

/* --aa adaptive: 0 only when the weight is provably constant on the
 * footprint: its bounding box, widened by a margin beyond any sample's
 * rounding, lies in one row and in its y gap, or in its y band and in a
 * gap in x or z, or in its y band and one interval in x and z. */
inline int pulse3_may_cross(real3 c, real3 a, real3 b, real3 pct, real shift)
{
    real margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (fabs(c.x) + fabs(c.y) +
                                                                    fabs(c.z));
    real3 h = (real)0.5 * (fabs(a) + fabs(b)) + margin;
    real y0 = c.y - h.y, y1 = c.y + h.y;
    real row = floor(y0);
    if (y1 >= row + (real)1)
        return 1;
    if (y0 - row > pct.y)
        return 0;
    if (y1 - row >= pct.y)
        return 1;
    real off = row_shift(row, shift);
    int2 x = axis_constant(c.x, h.x, off, pct.x);
    int2 z = axis_constant(c.z, h.z, off, pct.z);
    return !(x.x || z.x || (x.y && z.y));
}

#endif
