/* UV-space rasterization: which triangle covers each texel centre.
 *
 * One work-item per triangle.  Vertices arrive in fixed point (SUBPIXEL
 * steps per texel, snapped on the host) so the edge functions are exact
 * 64-bit integers: the coverage decision is bit-identical to the NumPy
 * reference (baker/reference/kernels.py, raster_reference) and the tie rule is
 * watertight.  A texel centre p is inside a counter-clockwise triangle when
 * every edge function E = (b - a) x (p - a) is > 0, or == 0 on an edge that
 * passes the tie rule below.  The tie rule is the one a sample point nudged
 * by (eps^2, eps) would give, so a point on a shared edge or a shared vertex
 * goes to exactly one triangle of a closed fan.
 *
 * Overlapping triangles (kept UVs) resolve to the highest triangle index via
 * atomic_max, so the result never depends on scheduling.
 */

/* SUBPIXEL comes from the host (baker/texel.py, via baker/abi.py), which
 * snaps the vertices with the same factor: no copy here. */
#ifndef SUBPIXEL
#error "SUBPIXEL missing: build with baker/abi.py BUILD_DEFINES"
#endif

#include <edge.h>

/* tri_fx:   (F, 6) int64, counter-clockwise fixed-point texel coords
 *           x0 y0 x1 y1 x2 y2 (x = u*W*SUBPIXEL, y = v*H*SUBPIXEL, y up)
 * tri_list: (n,) int32 triangle indices to rasterize into this tile
 * tri_id:   (tile_h, tile_w) int32, row 0 = image row r0 (top first),
 *           triangle index + 1, 0 = empty texel; zeroed by the host.
 */
__kernel void raster_triangles(__global const long *tri_fx,
                               __global const int *tri_list,
                               const int n_list,
                               const int n_tris,
                               const int image_h,
                               const int x0, const int r0,
                               const int tile_w, const int tile_h,
                               __global int *tri_id)
{
    int k = get_global_id(0);
    if (k >= n_list)
        return;
    int t = tri_list[k];
    if (t < 0 || t >= n_tris)
        return;
    __global const long *v = tri_fx + 6 * (long)t;
    long ax = v[0], ay = v[1], bx = v[2], by = v[3], cx = v[4], cy = v[5];
    long area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (area <= 0)
        return; /* zero-area in UV (or not CCW): covers nothing */

    const long S = SUBPIXEL, HALF = SUBPIXEL / 2;
    long minx = min(ax, min(bx, cx)), maxx = max(ax, max(bx, cx));
    long miny = min(ay, min(by, cy)), maxy = max(ay, max(by, cy));
    /* texel centres i*S + HALF inside [minx, maxx] */
    long i_lo = floor_div(minx - HALF + S - 1, S), i_hi = floor_div(maxx - HALF, S);
    long j_lo = floor_div(miny - HALF + S - 1, S), j_hi = floor_div(maxy - HALF, S);

    /* clip to the tile: columns [x0, x0+tile_w), rows r in [r0, r0+tile_h)
     * where row r holds j = image_h - 1 - r */
    long tj_hi = (long)image_h - 1 - r0;
    long tj_lo = tj_hi - tile_h + 1;
    i_lo = max(i_lo, (long)x0);
    i_hi = min(i_hi, (long)x0 + tile_w - 1);
    j_lo = max(j_lo, tj_lo);
    j_hi = min(j_hi, tj_hi);

    for (long j = j_lo; j <= j_hi; ++j) {
        long py = j * S + HALF;
        long row = (long)image_h - 1 - j - r0;
        for (long i = i_lo; i <= i_hi; ++i) {
            long px = i * S + HALF;
            if (edge_inside(ax, ay, bx, by, px, py) &&
                edge_inside(bx, by, cx, cy, px, py) &&
                edge_inside(cx, cy, ax, ay, px, py)) {
                atomic_max(tri_id + row * tile_w + (i - x0), t + 1);
            }
        }
    }
}
