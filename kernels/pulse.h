/* The 1D building blocks of the pulse-train filters (kernels/pulse2.h for
 * 2D patterns, pulse3.h for 3D ones): a pulse train is 1 on [0, p) mod 1,
 * 0 elsewhere; rows of period 2 in y keep their two parities apart, so a
 * row shift is integrated exactly.  Nothing here reads a pattern's vector.
 * NumPy twins: baker/patterns/_pulse.py (pulse_integral, pulse_mean,
 * band_means, pulse_integral_mean, smooth_pulse).
 */
#ifndef PULSE_H
#define PULSE_H

#include <baker.h>

#ifdef BAKER_FP64
#define BOX_MIN_WIDTH 1e-12    /* narrower boxes are point-sampled per axis */
#define EDGE_MARGIN_ABS 1e-9   /* adaptive edge test: margin in cell units */
#define EDGE_MARGIN_REL 1e-13
#else
#define BOX_MIN_WIDTH 1e-6f
#define EDGE_MARGIN_ABS 1e-4f
#define EDGE_MARGIN_REL 1e-5f
#endif

/* Integral over [0, x] of the pulse train that is 1 on [0, p) mod 1
 * (the book's section 14.4.5 integral of the brick step). */
inline real pulse_integral(real x, real p)
{
    real n = floor1(x);
    return n * p + fmin1(x - n, p);
}

/* Integral over [0, y] of the brick bands [k, k + p) of even rows (.x) and
 * of odd rows (.y): the row offset is integrated exactly by keeping the
 * two parities apart (period 2 in y). */
inline real2 band_integral(real y, real p)
{
    real n = floor1(y * (real)0.5);
    real r = y - (real)2 * n; /* in [0, 2] */
    return (real2)(n * p + fmin1(r, p), n * p + clamp1(r - (real)1, (real)0, p));
}

/* Mean over x in [x0, x1] of the pulse train shifted by off. */
inline real pulse_mean(real x0, real x1, real off, real p)
{
    real w = x1 - x0;
    if (w > (real)BOX_MIN_WIDTH)
        return (pulse_integral(x1 + off, p) - pulse_integral(x0 + off, p)) / w;
    return step1(fract1((real)0.5 * (x0 + x1) + off), p);
}

/* Mean over [y0, y1] of the bands [k, k + p) of even rows (.x) and of odd
 * rows (.y); a box narrower than BOX_MIN_WIDTH takes the point's band at
 * its middle. */
inline real2 band_means(real y0, real y1, real p)
{
    real h = y1 - y0;
    real2 band;
    if (h > (real)BOX_MIN_WIDTH) {
        band = (band_integral(y1, p) - band_integral(y0, p)) / h;
    } else {
        real ym = (real)0.5 * (y0 + y1);
        real in_band = step1(fract1(ym), p);
        band = fract1(ym * (real)0.5) > (real)0.5 ? (real2)(0, in_band) : (real2)(in_band, 0);
    }
    return band;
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

/* The shift of brick row `row` (a whole number): `shift` on odd rows, 0 on
 * even ones. */
inline real row_shift(real row, real shift)
{
    return (row - (real)2 * floor1(row * (real)0.5)) > (real)0.5 ? shift : (real)0;
}

/* The pulse train (1 on [0, p) mod 1) at fract f in [0, 1), its edges at
 * p - 1, 0, p, 1 and 1 + p smoothed over width w (so p = 0 and p = 1 come
 * out 0 and 1); filters wider than half a cell fade to the mean p (the
 * book's advice for large filter widths). */
inline real smooth_pulse(real f, real w, real p)
{
    real h = (real)0.5 * fmax(w, (real)BOX_MIN_WIDTH);
    real v = (real)1 - smoothstep1(p - (real)1 - h, p - (real)1 + h, f) +
             smoothstep1(-h, h, f) - smoothstep1(p - h, p + h, f) +
             smoothstep1((real)1 - h, (real)1 + h, f) -
             smoothstep1((real)1 + p - h, (real)1 + p + h, f);
    v = clamp(v, (real)0, (real)1);
    return v + (p - v) * smoothstep1((real)0.5, (real)1, w);
}

/* A two-colour pattern's albedo, Listing 6.2's mix(MortarColor, BrickColor, w):
 * the colours at offsets `zero` (weight 0) and `one` (weight 1) of P. */
inline real3 mix_colours(real w, __constant real *P, int zero, int one)
{
    real3 a = (real3)(P[one], P[one + 1], P[one + 2]);
    real3 b = (real3)(P[zero], P[zero + 1], P[zero + 2]);
    return mix(b, a, w);
}

#endif
