/* The preview: the baked mesh drawn from the eye (docs/conventions.md "The preview camera"), depth-tested,
 * SS x SS supersampled and box filtered (baker/preview/draw.py has the camera,
 * clipping and snapping; NumPy twin: baker/reference/preview.py).
 *
 * Three kernels over one band of the sample grid:
 *   preview_depth  one work-item per triangle: the nearest window depth per
 *                  sample (atomic_min of its float bits: depth >= 0, so the
 *                  bits order as the values do)
 *   preview_ids    one work-item per triangle: among the triangles at that
 *                  depth, the highest index (atomic_max), so ties never
 *                  depend on scheduling
 *   preview_resolve one work-item per pixel: colour of its covered samples
 *                  (the texture, or with -DPREVIEW_BOOK the book's shaders),
 *                  mean colour and covered fraction
 * Coverage is the UV raster's exact fixed-point rule (edge.h) in screen
 * space: sample centres are "texel" centres of the SS*W x SS*H grid.
 *
 * -DSS=n samples per pixel axis; -DPREVIEW_BOOK: Listings 6.1/6.2 per
 * sample, with the pattern included by -DPATTERN_SOURCE (as shade.cl does).
 */
#if !defined(SUBPIXEL) || !defined(SS)
#error "build with baker/preview/render.py defines (SUBPIXEL, SS)"
#endif

#include <edge.h>

/* no fused multiply-adds: the depth keys are then the float32 values the
 * NumPy twin computes, and both pick the same triangle per sample */
#pragma OPENCL FP_CONTRACT OFF

#ifdef PREVIEW_BOOK
#include <baker.h>
#include BAKER_ANGLE(PATTERN_SOURCE)
#endif

/* Window depth at a sample: linear in screen space (OpenGL's rule), from
 * the exact edge functions l_k (2 x area x barycentric of corner k); >= 0,
 * so its bits order as its value. */
inline uint depth_key(__global const float *depth, int t, long l0, long l1, long l2)
{
    float s = (float)l0 + (float)l1 + (float)l2;
    float d = ((float)l0 * depth[3 * t] + (float)l1 * depth[3 * t + 1] +
               (float)l2 * depth[3 * t + 2]) / s;
    return as_uint(fmax(d, 0.0f));
}

/* Rasterize triangle tri_list[k] into the band of sample rows [r0, r0 +
 * band_h): pass 0 keeps the nearest depth per sample in zbuf, pass 1 (after
 * it) the highest triangle index at that depth in ids.  The work-item loops
 * over the samples of its bounding box, clipped to the grid and the band. */
inline void raster_pass(const int pass, __global const long *tri_fx,
                        __global const float *depth, __global const int *tri_list,
                        int n_list, int n_tris, int grid_w, int grid_h, int r0, int band_h,
                        volatile __global uint *zbuf, volatile __global int *ids)
{
    int k = get_global_id(0);
    if (k >= n_list)
        return;
    int t = tri_list[k];
    if (t < 0 || t >= n_tris)
        return;
    __global const long *v = tri_fx + 6 * (long)t;
    long ax = v[0], ay = v[1], bx = v[2], by = v[3], cx = v[4], cy = v[5];
    if (edge_value(ax, ay, bx, by, cx, cy) <= 0)
        return; /* no area on screen */
    const long S = SUBPIXEL, HALF = SUBPIXEL / 2;
    /* sample centres i*S + HALF inside the bounding box, clipped */
    long i_lo = max(floor_div(min(ax, min(bx, cx)) - HALF + S - 1, S), 0L);
    long i_hi = min(floor_div(max(ax, max(bx, cx)) - HALF, S), (long)grid_w - 1);
    long tj_hi = (long)grid_h - 1 - r0, tj_lo = tj_hi - band_h + 1;
    long j_lo = max(floor_div(min(ay, min(by, cy)) - HALF + S - 1, S), tj_lo);
    long j_hi = min(floor_div(max(ay, max(by, cy)) - HALF, S), tj_hi);
    for (long j = j_lo; j <= j_hi; ++j) {
        long py = j * S + HALF;
        long row = (long)grid_h - 1 - j - r0;
        for (long i = i_lo; i <= i_hi; ++i) {
            long px = i * S + HALF;
            if (!(edge_inside(ax, ay, bx, by, px, py) && edge_inside(bx, by, cx, cy, px, py) &&
                  edge_inside(cx, cy, ax, ay, px, py)))
                continue;
            long idx = row * grid_w + i;
            uint key = depth_key(depth, t, edge_value(bx, by, cx, cy, px, py),
                                 edge_value(cx, cy, ax, ay, px, py),
                                 edge_value(ax, ay, bx, by, px, py));
            if (pass == 0)
                atomic_min(zbuf + idx, key);
            else if (key == zbuf[idx])
                atomic_max(ids + idx, t + 1);
        }
    }
}

/* tri_fx:   (F, 6) int64 counter-clockwise fixed-point sample coordinates
 * depth:    (F, 3) float32 window depth at the corners
 * tri_list: (n_list,) int32 triangles touching this band
 * grid_w, grid_h: the whole sample grid; the band is sample rows
 *           [r0, r0 + band_h), row 0 at the top
 * zbuf:     (band_h, grid_w) uint32 depth bits, 0xffffffff = empty (host-set)
 * ids:      (band_h, grid_w) int32 triangle + 1, 0 = background (host-zeroed)
 */
__kernel void preview_depth(__global const long *tri_fx, __global const float *depth,
                            __global const int *tri_list, const int n_list, const int n_tris,
                            const int grid_w, const int grid_h, const int r0,
                            const int band_h, volatile __global uint *zbuf,
                            volatile __global int *ids)
{
    raster_pass(0, tri_fx, depth, tri_list, n_list, n_tris, grid_w, grid_h, r0, band_h, zbuf,
                ids);
}

__kernel void preview_ids(__global const long *tri_fx, __global const float *depth,
                          __global const int *tri_list, const int n_list, const int n_tris,
                          const int grid_w, const int grid_h, const int r0,
                          const int band_h, volatile __global uint *zbuf,
                          volatile __global int *ids)
{
    raster_pass(1, tri_fx, depth, tri_list, n_list, n_tris, grid_w, grid_h, r0, band_h, zbuf,
                ids);
}

/* Perspective-correct barycentrics at sample (px, py) of triangle t: the
 * screen-space weights (exact edge functions) divided by each corner's w. */
inline float3 perspective_weights(__global const long *tri_fx, __global const float *inv_w,
                                  int t, long px, long py)
{
    __global const long *v = tri_fx + 6 * (long)t;
    float3 l = (float3)((float)edge_value(v[2], v[3], v[4], v[5], px, py),
                        (float)edge_value(v[4], v[5], v[0], v[1], px, py),
                        (float)edge_value(v[0], v[1], v[2], v[3], px, py));
    float3 q = l * vload3(t, inv_w);
    return q / (q.x + q.y + q.z);
}

#ifndef PREVIEW_BOOK
/* texel (i, j) of a (th, tw, 3) display-RGB texture, row 0 = largest v,
 * clamped to the edge (GL_CLAMP_TO_EDGE) */
inline float3 texel_at(__global const float *tex, int tw, int th, int i, int j)
{
    i = clamp(i, 0, tw - 1);
    j = clamp(j, 0, th - 1);
    return vload3((long)(th - 1 - j) * tw + i, tex);
}

/* GL_LINEAR lookup: texel centres at ((i + 1/2)/W, (j + 1/2)/H) */
inline float3 bilinear(__global const float *tex, int tw, int th, float2 uv)
{
    float x = uv.x * (float)tw - 0.5f, y = uv.y * (float)th - 0.5f;
    float fx = floor(x), fy = floor(y);
    int i = (int)fx, j = (int)fy;
    float ax = x - fx, ay = y - fy;
    float3 lo = mix(texel_at(tex, tw, th, i, j), texel_at(tex, tw, th, i + 1, j), ax);
    float3 hi = mix(texel_at(tex, tw, th, i, j + 1), texel_at(tex, tw, th, i + 1, j + 1), ax);
    return mix(lo, hi, ay);
}
#endif

/* The colour of one covered sample of triangle t with weights b. */
#ifdef PREVIEW_BOOK
/* mc: (F, 9) real corner pattern coordinates, relative to a whole number
 * of pattern periods near the triangle (ScreenTriangles.origin);
 * light: (F, 3) real corner LightIntensity; P: the pattern's vector */
#define SAMPLE_ARGS __global const real *mc, __global const real *light, \
                    __constant real *P
inline float3 sample_color(float3 b, int t, SAMPLE_ARGS)
{
    real3 w = (real3)((real)b.x, (real)b.y, (real)b.z);
    real3 p = w.x * vload3(3 * t, mc) + w.y * vload3(3 * t + 1, mc) +
              w.z * vload3(3 * t + 2, mc);
    real li = dot(w, vload3(t, light));
    /* the whole periods are not added back: the pattern cannot see them,
     * and in float32 they would round p away far from the origin (shade.cl
     * reads relative positions too) */
#ifdef PATTERN_COLOUR
    real3 c = pattern_colour(p, P) * li;
#else
    real3 c = pattern_albedo(pattern_point(p, P), P) * li;
#endif
    return (float3)((float)c.x, (float)c.y, (float)c.z);
}
#define SAMPLE_PASS mc, light, P
#else
/* uv: (F, 6) float corner UVs; tex: (th, tw, 3) float display RGB */
#define SAMPLE_ARGS __global const float *uv, __global const float *tex, const int tw, \
                    const int th
inline float3 sample_color(float3 b, int t, SAMPLE_ARGS)
{
    float2 st = b.x * vload2(3 * t, uv) + b.y * vload2(3 * t + 1, uv) +
                b.z * vload2(3 * t + 2, uv);
    return bilinear(tex, tw, th, st);
}
#define SAMPLE_PASS uv, tex, tw, th
#endif

/* One work-item per pixel of the band (pixel rows [r0 / SS, ...)).
 * ids: (band_h, grid_w) int32 from preview_ids; out: (band_h / SS,
 * grid_w / SS, 4) float32: RGB = mean over covered samples (0 if none),
 * A = covered fraction. */
__kernel void preview_resolve(__global const long *tri_fx, __global const float *inv_w,
                              __global const int *ids, const int n_tris, const int grid_w,
                              const int grid_h, const int r0, const int band_h,
                              SAMPLE_ARGS, __global float *out)
{
    int gx = get_global_id(0), gy = get_global_id(1);
    int out_w = grid_w / SS;
    if (gx >= out_w || gy >= band_h / SS)
        return;
    float3 sum = (float3)(0.0f, 0.0f, 0.0f);
    int n = 0;
    for (int sy = 0; sy < SS; ++sy) {
        long row = (long)gy * SS + sy;
        long py = ((long)grid_h - 1 - (r0 + row)) * SUBPIXEL + SUBPIXEL / 2;
        for (int sx = 0; sx < SS; ++sx) {
            long col = (long)gx * SS + sx;
            int id = ids[row * grid_w + col];
            if (id <= 0 || id > n_tris)
                continue;
            float3 b = perspective_weights(tri_fx, inv_w, id - 1, col * SUBPIXEL + SUBPIXEL / 2, py);
            sum += sample_color(b, id - 1, SAMPLE_PASS);
            ++n;
        }
    }
    float3 c = n > 0 ? sum / (float)n : sum;
    vstore4((float4)(c.x, c.y, c.z, (float)n / (float)(SS * SS)), (long)gy * out_w + gx, out);
}
