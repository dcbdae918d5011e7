/* The 3D brick (SPEC §2; the book's section 6.4 exercise): z decides brick
 * or mortar in depth too, and odd rows shift by half a brick in x and z.
 * kernels/shade.cl includes it (-DPATTERN_SOURCE=brick3d.cl) and calls the
 * pattern contract at the end of this file (baker/patterns/__init__.py).
 *
 * P is the pattern's vector: offsets -DP_<NAME> from baker/patterns/brick3d.py
 * VECTOR (BrickColor, MortarColor, BrickSize.xyz, BrickPct.xyz).
 * NumPy twin and ground truth: baker/patterns/brick3d.py.
 *
 * Pattern space q = position / BrickSize: a brick cell is the unit cube;
 * in row k = floor(q.y) the weight is pulse(q.x + off) pulse(q.y)
 * pulse(q.z + off), off = 1/2 on odd rows, pulse = 1 on [0, p) mod 1.  A
 * texel's footprint is c + s*a + t*b, s, t in [-1/2, 1/2]; every coordinate
 * is affine in (s, t), so the filters work in the (s, t) square (area 1).
 */
#ifndef BRICK3D_CL
#define BRICK3D_CL

#include <baker.h>
#include <pulse.h>

#if !defined(P_BRICK_COLOR) || !defined(P_MORTAR_COLOR) || !defined(P_BRICK_SIZE) || \
    !defined(P_BRICK_PCT) || !defined(AA_MAX_ROWS) || !defined(AA_MAX_BANDS) ||     \
    !defined(KINK_CELLS)
#error "brick3d vector layout missing: build with baker/patterns kernel_defines"
#endif

#define MAX_VERTS 8 /* the square cut by four half-planes */

inline real3 brick_size3(__constant real *P)
{
    return (real3)(P[P_BRICK_SIZE], P[P_BRICK_SIZE + 1], P[P_BRICK_SIZE + 2]);
}

inline real row_offset(real y)
{
    return fract1(y * (real)0.5) > (real)0.5 ? (real)0.5 : (real)0;
}

/* SPEC §2 at modeling (pattern) position p: 1 = brick, 0 = mortar. */
inline real brick3d_point(real3 p, __constant real *P)
{
    real3 position = p / brick_size3(P);
    if (fract1(position.y * (real)0.5) > (real)0.5) {
        position.x += (real)0.5;
        position.z += (real)0.5;
    }
    return step1(fract1(position.x), P[P_BRICK_PCT]) *
           step1(fract1(position.y), P[P_BRICK_PCT + 1]) *
           step1(fract1(position.z), P[P_BRICK_PCT + 2]);
}

/* ------------------------------------------------ polygons in (s, t) --- */
typedef struct {
    real s[MAX_VERTS], t[MAX_VERTS];
    int n;
} poly8;

/* Sutherland-Hodgman: cut the convex polygon p to f0 + fs*s + ft*t >= 0
 * (convex in, convex out, orientation kept). */
inline void clip_poly(poly8 *p, real f0, real fs, real ft)
{
    poly8 q;
    q.n = 0;
    for (int i = 0; i < p->n; ++i) {
        int j = i + 1 >= p->n ? 0 : i + 1;
        real si = p->s[i], ti = p->t[i], sj = p->s[j], tj = p->t[j];
        real fi = f0 + fs * si + ft * ti;
        real fj = f0 + fs * sj + ft * tj;
        if (fi >= (real)0 && q.n < MAX_VERTS) {
            q.s[q.n] = si;
            q.t[q.n] = ti;
            q.n++;
        }
        if ((fi >= (real)0) != (fj >= (real)0) && q.n < MAX_VERTS) {
            real h = fi / (fi - fj);
            q.s[q.n] = si + h * (sj - si);
            q.t[q.n] = ti + h * (tj - ti);
            q.n++;
        }
    }
    *p = q;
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
inline real poly_pulse(const poly8 *q, real u0, real us, real ut, real p)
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

/* Brick fraction of the axis-aligned box [lo, hi] (pattern space), exact:
 * per row parity, its y band mean times the x and z pulse means. */
inline real box3(real3 lo, real3 hi, __constant real *P)
{
    real px = P[P_BRICK_PCT], py = P[P_BRICK_PCT + 1], pz = P[P_BRICK_PCT + 2];
    real h = hi.y - lo.y;
    real2 band;
    if (h > (real)BOX_MIN_WIDTH) {
        band = (band_integral(hi.y, py) - band_integral(lo.y, py)) / h;
    } else {
        real ym = (real)0.5 * (lo.y + hi.y);
        real in_band = step1(fract1(ym), py);
        band = fract1(ym * (real)0.5) > (real)0.5 ? (real2)(0, in_band) : (real2)(in_band, 0);
    }
    return band.x * pulse_mean(lo.x, hi.x, (real)0, px) * pulse_mean(lo.z, hi.z, (real)0, pz) +
           band.y * pulse_mean(lo.x, hi.x, (real)0.5, px) *
               pulse_mean(lo.z, hi.z, (real)0.5, pz);
}

/* One component of a real3 by index 0, 1, 2. */
inline real comp(real3 v, int k)
{
    return k == 0 ? v.x : (k == 1 ? v.y : v.z);
}

/* --aa analytic: the brick fraction of the footprint (c, a, b), exact.
 * The (s, t) square is cut at every brick row's bed joint band (the row
 * offset changes between rows), then at the joint bands of the coordinate
 * (x or z) that spans fewer cells; on each piece the other coordinate's
 * pulse train is integrated exactly (poly_pulse).  Footprints over more
 * than AA_MAX_ROWS rows or AA_MAX_BANDS bands: their bounding box (box3). */
inline real analytic3(real3 c, real3 a, real3 b, __constant real *P)
{
    c -= (real3)(floor(c.x), (real)2 * floor(c.y * (real)0.5), floor(c.z));
    real3 h = (real)0.5 * (fabs(a) + fabs(b));
    real row0 = floor(c.y - h.y);
    int wk = h.z <= h.x ? 2 : 0, uk = 2 - wk; /* banded, swept coordinate */
    real hw = comp(h, wk);
    if (floor(c.y + h.y) - row0 >= (real)AA_MAX_ROWS || (real)2 * hw + (real)1 >= AA_MAX_BANDS)
        return box3(c - h, c + h, P);
    real py = P[P_BRICK_PCT + 1];
    real pw = P[P_BRICK_PCT + wk], pu = P[P_BRICK_PCT + uk];
    real cw = comp(c, wk), aw = comp(a, wk), bw = comp(b, wk);
    real cu = comp(c, uk), au = comp(a, uk), bu = comp(b, uk);
    real total = 0;
    real row = row0;
    for (int r = 0; r < AA_MAX_ROWS && row <= c.y + h.y; ++r, row += (real)1) {
        real off = (row - (real)2 * floor(row * (real)0.5)) > (real)0.5 ? (real)0.5 : (real)0;
        poly8 q = {{-0.5, 0.5, 0.5, -0.5}, {-0.5, -0.5, 0.5, 0.5}, 4};
        clip_poly(&q, c.y - row, a.y, b.y);
        clip_poly(&q, row + py - c.y, -a.y, -b.y);
        if (q.n < 3)
            continue;
        real w0 = cw + off;
        real m1 = floor(w0 + hw), m = floor(w0 - hw);
        for (int k = 0; k < AA_MAX_BANDS && m <= m1; ++k, m += (real)1) {
            poly8 z = q;
            clip_poly(&z, w0 - m, aw, bw);
            clip_poly(&z, m + pw - w0, -aw, -bw);
            total += poly_pulse(&z, cu + off, au, bu, pu);
        }
    }
    return clamp(total, (real)0, (real)1);
}

/* The smoothstep pulse, or the point's step where the footprint has no
 * width along this axis (a face of constant z, often exactly on a joint
 * plane such as z = 0, keeps the point's side there, not the smoothstep's 1/2). */
inline real smooth_or_step(real f, real w, real p)
{
    return w > (real)BOX_MIN_WIDTH ? smooth_pulse(f, w, p) : step1(f, p);
}

/* --aa smooth: the brick's smoothstep pulse per axis over the footprint's
 * bounding-box width, row offset decided at the texel centre. */
inline real smooth3(real3 c, real3 a, real3 b, __constant real *P)
{
    real off = row_offset(c.y);
    real3 w = fabs(a) + fabs(b);
    return smooth_or_step(fract1(c.x + off), w.x, P[P_BRICK_PCT]) *
           smooth_or_step(fract1(c.y), w.y, P[P_BRICK_PCT + 1]) *
           smooth_or_step(fract1(c.z + off), w.z, P[P_BRICK_PCT + 2]);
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

/* --aa adaptive: 0 only when the pattern is provably constant on the
 * footprint: its bounding box, widened by a margin beyond any sample's
 * rounding, lies in one row and in its mortar band, or in its brick band
 * and in mortar in x or z, or in its brick band and one interval in x and z. */
inline int crosses_edge3(real3 c, real3 a, real3 b, __constant real *P)
{
    real margin = (real)EDGE_MARGIN_ABS + (real)EDGE_MARGIN_REL * (fabs(c.x) + fabs(c.y) +
                                                                    fabs(c.z));
    real3 h = (real)0.5 * (fabs(a) + fabs(b)) + margin;
    real y0 = c.y - h.y, y1 = c.y + h.y;
    real row = floor(y0);
    if (y1 >= row + (real)1)
        return 1;
    real py = P[P_BRICK_PCT + 1];
    if (y0 - row > py)
        return 0;
    if (y1 - row >= py)
        return 1;
    real off = (row - (real)2 * floor(row * (real)0.5)) > (real)0.5 ? (real)0.5 : (real)0;
    int2 x = axis_constant(c.x, h.x, off, P[P_BRICK_PCT]);
    int2 z = axis_constant(c.z, h.z, off, P[P_BRICK_PCT + 2]);
    return !(x.x || z.x || (x.y && z.y));
}

/* ---------------------------------------------------- pattern contract --
 * mc: pattern-coordinate position of the texel centre; qi, qj: the texel
 * footprint's edges (exact, per triangle); pattern space is mc / BrickSize. */

inline real pattern_point(real3 mc, __constant real *P)
{
    return brick3d_point(mc, P);
}

inline real pattern_smooth(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return smooth3(mc / bs, qi / bs, qj / bs, P);
}

inline real pattern_analytic(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return analytic3(mc / bs, qi / bs, qj / bs, P);
}

inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 bs = brick_size3(P);
    return crosses_edge3(mc / bs, qi / bs, qj / bs, P);
}

/* Listing 6.2's mix(MortarColor, BrickColor, useBrick) */
inline real3 pattern_albedo(real w, __constant real *P)
{
    real3 brick = (real3)(P[P_BRICK_COLOR], P[P_BRICK_COLOR + 1], P[P_BRICK_COLOR + 2]);
    real3 mortar = (real3)(P[P_MORTAR_COLOR], P[P_MORTAR_COLOR + 1], P[P_MORTAR_COLOR + 2]);
    return mix(mortar, brick, w);
}

#endif
