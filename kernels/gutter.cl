/* Gutter ids on the device: the nearest covered texel (chessboard distance,
 * within MARGIN texels) of every empty texel, with exactly the tie rule of
 * scipy.ndimage.distance_transform_cdt(metric="chessboard",
 * return_indices=True), which baker/reference/gutter.py gutter_ids uses on the host.
 *
 * That rule is the one of a two-pass sequential chamfer scan, so it is not a
 * property of the candidates alone: it depends on the path the scan takes.
 * Rather than a jump flood (whose ties differ) this runs the same scan:
 *   forward:  rows top to bottom, texels left to right; each empty texel
 *             takes d + 1 of the first of NW, N, NE, W (in that order) with
 *             the strictly smallest d, and that texel's triangle;
 *   backward: rows bottom to top, right to left; each empty texel keeps its
 *             forward result unless SE, S, SW, E (in that order) gives a
 *             strictly smaller d + 1.
 * Distances are capped at INF = margin + 1: a texel farther than margin is
 * never a predecessor of one within it (predecessors are strictly nearer),
 * and every comparison between values <= margin is the uncapped one.
 *
 * Parallel in column strips: the result at a texel within margin of a chart
 * depends only on the input within chessboard radius margin of it (its
 * predecessor chain and every competitor it beats lie there), so a
 * work-item scans its strip plus an apron of margin columns each side as
 * an image of its own and writes the strip's columns: identical to one scan
 * of the whole image (tests/test_gutter_device.py checks, strips included).
 */

/* ids:   (h, w) int32, triangle id + 1, 0 = empty texel
 * dist:  per strip, h * scratch_w ushort (capped distances; margin <= 4096)
 * tri:   per strip, h * scratch_w int32 (the nearest texel's ids value)
 * ext:   (h, w) int32 ext ids: ids if covered, -(ids of the nearest) within
 *        margin, else 0 (baker/geometry.py)
 */
__kernel void gutter_strips(__global const int *ids, const int h, const int w,
                            const int margin, const int strip_w,
                            const int scratch_w,
                            __global ushort *dist, __global int *tri,
                            __global int *ext)
{
    const int s = get_global_id(0);
    const int c0 = s * strip_w;
    if (c0 >= w)
        return;
    const int a = max(0, c0 - margin), b = min(w, c0 + strip_w + margin);
    const int c1 = min(w, c0 + strip_w);
    const int sw = b - a;
    const uint INF = (uint)margin + 1u;
    /* this strip's scratch, row stride sw: its own, so no work-item races */
    __global ushort *D = dist + (size_t)s * h * scratch_w;
    __global int *T = tri + (size_t)s * h * scratch_w;

    for (int i = 0; i < h; ++i) {
        __global const int *row = ids + (size_t)i * w;
        __global ushort *d = D + (size_t)i * sw;
        __global int *t = T + (size_t)i * sw;
        for (int x = 0; x < sw; ++x) {
            int id = row[a + x];
            if (id != 0) {
                d[x] = 0;
                t[x] = id;
                continue;
            }
            uint mn = INF;
            int f = 0;
            if (i > 0) {
                __global ushort *du = d - sw;
                __global int *tu = t - sw;
                if (x > 0 && du[x - 1] + 1u < mn) { mn = du[x - 1] + 1u; f = tu[x - 1]; }
                if (du[x] + 1u < mn) { mn = du[x] + 1u; f = tu[x]; }
                if (x + 1 < sw && du[x + 1] + 1u < mn) { mn = du[x + 1] + 1u; f = tu[x + 1]; }
            }
            if (x > 0 && d[x - 1] + 1u < mn) { mn = d[x - 1] + 1u; f = t[x - 1]; }
            d[x] = (ushort)mn;
            t[x] = f;
        }
    }

    for (int i = h - 1; i >= 0; --i) {
        __global const int *row = ids + (size_t)i * w;
        __global int *out = ext + (size_t)i * w;
        __global ushort *d = D + (size_t)i * sw;
        __global int *t = T + (size_t)i * sw;
        for (int x = sw - 1; x >= 0; --x) {
            uint mn = d[x];
            int f = t[x];
            if (mn != 0) {
                if (i + 1 < h) {
                    __global ushort *dl = d + sw;
                    __global int *tl = t + sw;
                    if (x + 1 < sw && dl[x + 1] + 1u < mn) { mn = dl[x + 1] + 1u; f = tl[x + 1]; }
                    if (dl[x] + 1u < mn) { mn = dl[x] + 1u; f = tl[x]; }
                    if (x > 0 && dl[x - 1] + 1u < mn) { mn = dl[x - 1] + 1u; f = tl[x - 1]; }
                }
                if (x + 1 < sw && d[x + 1] + 1u < mn) { mn = d[x + 1] + 1u; f = t[x + 1]; }
                d[x] = (ushort)mn;
                t[x] = f;
            }
            int j = a + x;
            if (j >= c0 && j < c1)
                out[j] = mn == 0 ? row[j] : (mn <= (uint)margin ? -f : 0);
        }
    }
}
