/* Convex polygons in a footprint's (s, t) square [-1/2, 1/2]^2: clipping
 * and moments, for the pulse-train filters (kernels/pulse2.h,
 * pulse3.h).  A footprint c + s*a + t*b maps (s, t) affinely to pattern
 * space, so a brick's part of it is the square cut by half-planes.
 * NumPy twin: baker/patterns/_poly.py (clip_polygons, polygon_moments).
 */
#ifndef POLY_H
#define POLY_H

#include <baker.h>

#define MAX_VERTS 10 /* the square cut by six half-planes (pulse3_moment: a y band, x and z intervals) */
/* the first moment of a footprint over more pattern cells than this is
 * taken as 0 (minified far: the brick is spread evenly over it) */
#define MOMENT_MAX_CELLS 64

typedef struct {
    real s[MAX_VERTS], t[MAX_VERTS];
    int n;
} st_poly;

/* Sutherland-Hodgman: cut the convex polygon p to f0 + fs*s + ft*t >= 0
 * (convex in, convex out, orientation kept). */
inline void clip_poly(st_poly *p, real f0, real fs, real ft)
{
    /* the common cases first: the half-plane holds every vertex (nothing
     * to cut: the same polygon) or none (empty), no copy */
    real fmin_ = INFINITY, fmax_ = -INFINITY;
    for (int i = 0; i < p->n; ++i) {
        real f = f0 + fs * p->s[i] + ft * p->t[i];
        fmin_ = fmin1(fmin_, f);
        fmax_ = fmax1(fmax_, f);
    }
    if (fmin_ >= (real)0)
        return;
    if (!(fmax_ >= (real)0)) {
        p->n = 0;
        return;
    }
    st_poly q;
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

/* First and second moments (the integrals of s, t, s^2 and t^2) of the
 * counter-clockwise polygon q, by the shoelace formulas, and its area added
 * to *area (the same sums' cross products: nearly free beside them); 0 for
 * fewer than 3 vertices.  -DPOLY_FIRST_MOMENTS (a build that uses the first
 * ones only: shade.cl's vertex light) leaves the second ones 0. */
inline real4 poly_moment_area(const st_poly *q, real *area)
{
    real a2 = 0, ms = 0, mt = 0, mss = 0, mtt = 0;
    if (q->n < 3)
        return (real4)(0, 0, 0, 0);
    for (int i = 0; i < q->n; ++i) {
        int j = i + 1 >= q->n ? 0 : i + 1;
        real si = q->s[i], sj = q->s[j], ti = q->t[i], tj = q->t[j];
        real cross = si * tj - sj * ti;
        a2 += cross;
        ms += (si + sj) * cross;
        mt += (ti + tj) * cross;
#ifndef POLY_FIRST_MOMENTS
        mss += (si * si + si * sj + sj * sj) * cross;
        mtt += (ti * ti + ti * tj + tj * tj) * cross;
#endif
    }
    *area += (real)0.5 * a2;
    return (real4)(ms / (real)6, mt / (real)6, mss / (real)12, mtt / (real)12);
}

inline real4 poly_moment(const st_poly *q)
{
    real area = 0;
    return poly_moment_area(q, &area);
}

/* The mean of max(d0 + ds*s + dt*t, 0) over the (s, t) square: the square
 * cut to the half-plane d >= 0, and d integrated over that polygon (its
 * area and first moments, shoelace).  For the texel light's terminator
 * (kernels/shade.cl); NumPy twin _poly.ramp_means. */
inline real poly_ramp_mean(real d0, real ds, real dt)
{
    st_poly q = {{-0.5, 0.5, 0.5, -0.5}, {-0.5, -0.5, 0.5, 0.5}, 4};
    clip_poly(&q, d0, ds, dt);
    if (q.n < 3)
        return (real)0;
    real area = 0;
    for (int i = 0; i < q.n; ++i) {
        int j = i + 1 >= q.n ? 0 : i + 1;
        area += q.s[i] * q.t[j] - q.s[j] * q.t[i];
    }
    real4 m = poly_moment(&q);
    return fmax1(d0 * ((real)0.5 * area) + ds * m.x + dt * m.y, (real)0);
}

#endif
