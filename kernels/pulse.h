/* Pulse-train helpers shared by the patterns (kernels/brick.cl, brick3d.cl):
 * the 1D building blocks of their box filters and smoothstep AA.  A pulse
 * train is 1 on [0, p) mod 1, 0 elsewhere.  NumPy twins: baker/patterns/brick.py
 * (_pulse_integral, _pulse_mean, box_coverage's bands, _smooth_pulse).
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

#endif
