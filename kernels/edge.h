/* Exact fixed-point edge functions, shared by the UV raster (raster.cl) and
 * the preview's screen-space raster (preview.cl): one coverage rule for both.
 *
 * Vertices are integers in units of 1/SUBPIXEL of a sample (texel or screen
 * sample), snapped on the host (baker/texel.py), so E = (b - a) x (p - a) is
 * an exact 64-bit integer while |coordinates| < 2^30.  A sample centre p is
 * inside a counter-clockwise triangle when every edge function is > 0, or
 * == 0 on an edge that passes the tie rule a sample nudged by (eps^2, eps)
 * would give: a point on a shared edge or vertex goes to exactly one triangle.
 * NumPy twin: baker/reference/kernels.py (_candidates).
 */
#ifndef EDGE_H
#define EDGE_H

inline long floor_div(long a, long b)
{
    return a >= 0 ? a / b : -((-a + b - 1) / b);
}

/* The edge function of edge a -> b at p (exact). */
inline long edge_value(long ax, long ay, long bx, long by, long px, long py)
{
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

inline int edge_inside(long ax, long ay, long bx, long by, long px, long py)
{
    long dx = bx - ax;
    long dy = by - ay;
    long e = edge_value(ax, ay, bx, by, px, py);
    if (e > 0)
        return 1;
    if (e < 0)
        return 0;
    return (dx > 0) || (dx == 0 && dy < 0);
}

#endif
