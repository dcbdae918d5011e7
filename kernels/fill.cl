/* Push-pull fill beyond the gutter, on the device (baker/fill.py).
 * NumPy twin: baker/reference/gutter.py push_pull (float32, the same sums in the same
 * order, so results agree to the rounding of the division).
 *
 * Level 0 is the shaded colour, (h, w, 4) float32 RGB + coverage, with its
 * ext ids (h, w) int32: a texel is known where ext != 0.  Level k >= 1 is
 * (h_k, w_k) float4: .xyz the sum of the known colours of a 2^k x 2^k block,
 * .w how many are known (sizes halve rounding up: odd sizes are padded with
 * zero weight).  The pull then turns each level, coarse to fine, into the
 * fill value of its blocks (.xyz), and pp_fill copies level 1's into every
 * unknown texel of level 0.  Coverage (.w of level 0) is never touched.
 */
#include <builtins.h>

/* The block sum of level-1 texel (x, y): its four texels added in the order
 * (0,0), (1,0), (0,1), (1,1) as (row, column) offsets, unknown or padded
 * ones skipped. */
inline float4 block_sum(__global const float *color, __global const int *ext, int h,
                        int w, int x, int y)
{
    float3 c = (float3)(0.0f, 0.0f, 0.0f);
    float n = 0.0f;
    for (int k = 0; k < 4; ++k) {
        int r = 2 * y + (k & 1), q = 2 * x + (k >> 1);
        if (r < h && q < w) {
            long t = (long)r * w + q;
            if (ext[t] != 0) {
                c += vload4(t, color).xyz;
                n += 1.0f;
            }
        }
    }
    return (float4)(c, n);
}

/* the lanes of the texels of `known` (one lane a texel, -1 or 0) in v, zero
 * elsewhere: adding zero for an unknown texel is skipping it, since the
 * running sum starts at +0 and is never -0 (x + -x is +0 when rounding to
 * nearest), and s + 0 == s for every other s */
inline float16 known_lanes(float16 v, int4 known)
{
    int16 m = (int16)(known.s0000, known.s1111, known.s2222, known.s3333);
    return BAKER_V16_SEL(float16, (float16)(0.0f), v, m);
}

/* level 0 -> level 1: a work-item makes 4 level-1 texels (x0 = 4 x ..
 * 4 x + 3) of row y, as block_sum does, from two rows of 8 texels in
 * vectors (PoCL vectorizes neither its loop nor across work-items); those
 * whose 8 x 2 texels leave the image take block_sum. */
__kernel void pp_reduce0(__global const float *color, __global const int *ext,
                         const int h, const int w, const int h2, const int w2,
                         __global float4 *out)
{
    int x = 4 * get_global_id(0), y = get_global_id(1);
    if (x >= w2 || y >= h2)
        return;
    if (2 * y + 1 >= h || 2 * x + 8 > w || x + 4 > w2) {
        for (int j = x; j < min(x + 4, w2); ++j)
            out[(long)y * w2 + j] = block_sum(color, ext, h, w, j, y);
        return;
    }
    long t0 = (long)(2 * y) * w + 2 * x, t1 = t0 + w;
    float16 a0 = BAKER_VLOAD16(color + 4 * t0), b0 = BAKER_VLOAD16(color + 4 * t0 + 16);
    float16 a1 = BAKER_VLOAD16(color + 4 * t1), b1 = BAKER_VLOAD16(color + 4 * t1 + 16);
    int8 k0 = vload8(0, ext + t0) != 0, k1 = vload8(0, ext + t1) != 0;
    /* even and odd columns of each row: the (r, 0) and (r, 1) texels of the
     * four blocks, RGBA each */
    float16 e0 = (float16)(a0.s012389ab, b0.s012389ab), o0 = (float16)(a0.s4567cdef, b0.s4567cdef);
    float16 e1 = (float16)(a1.s012389ab, b1.s012389ab), o1 = (float16)(a1.s4567cdef, b1.s4567cdef);
    float16 s = (float16)(0.0f);
    s += known_lanes(e0, k0.s0246);
    s += known_lanes(e1, k1.s0246);
    s += known_lanes(o0, k0.s1357);
    s += known_lanes(o1, k1.s1357);
    float4 n = convert_float4(-(k0.s0246 + k1.s0246 + k0.s1357 + k1.s1357));
    s.s37bf = n;
    BAKER_VSTORE16(s, (__global float *)(out + (long)y * w2 + x));
}

/* level k -> level k + 1 (k >= 1), same order, padded blocks skipped */
__kernel void pp_reduce(__global const float4 *in, const int h, const int w,
                        const int h2, const int w2, __global float4 *out)
{
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w2 || y >= h2)
        return;
    float4 s = in[(long)(2 * y) * w + 2 * x];
    if (2 * y + 1 < h)
        s += in[(long)(2 * y + 1) * w + 2 * x];
    if (2 * x + 1 < w) {
        s += in[(long)(2 * y) * w + 2 * x + 1];
        if (2 * y + 1 < h)
            s += in[(long)(2 * y + 1) * w + 2 * x + 1];
    }
    out[(long)y * w2 + x] = s;
}

/* In place, level k becomes its fill values: the mean of its known texels
 * where it has any, else the coarser level's fill (top: no coarser level). */
__kernel void pp_pull(__global float4 *level, const int h, const int w,
                      __global const float4 *coarser, const int w_coarser, const int top)
{
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h)
        return;
    long t = (long)y * w + x;
    float4 s = level[t];
    if (top || s.w > 0.0f) {
        float d = fmax(s.w, 1e-30f);
        level[t] = (float4)(s.x / d, s.y / d, s.z / d, s.w);
    } else {
        level[t] = (float4)(coarser[(long)(y >> 1) * w_coarser + (x >> 1)].xyz, s.w);
    }
}

/* unknown texel t = (x, y) of level 0 takes its block's fill from level 1 */
inline void fill_texel(__global float *color, const long t, int x, int y,
                       __global const float4 *level1, const int w1)
{
    float3 f = level1[(long)(y >> 1) * w1 + (x >> 1)].xyz;
    color[4 * t] = f.x;
    color[4 * t + 1] = f.y;
    color[4 * t + 2] = f.z;
}

/* every unknown texel of level 0 takes its block's fill from level 1; a
 * work-item takes 4 texels of a row (x = 4 i .. 4 i + 3), their ext ids
 * read at once, and is done at once when all four are known */
__kernel void pp_fill(__global float *color, __global const int *ext, const int h,
                      const int w, __global const float4 *level1, const int w1)
{
    int x = 4 * get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h)
        return;
    long t = (long)y * w + x;
    if (x + 4 > w) {
        for (int j = 0; j < w - x; ++j)
            if (ext[t + j] == 0)
                fill_texel(color, t + j, x + j, y, level1, w1);
        return;
    }
    int4 unknown = vload4(0, ext + t) == 0;
    if (!any(unknown))
        return;
    /* texels x, x + 1 lie in level-1 block x / 2, x + 2, x + 3 in the next
     * (x is even); the four texels are rewritten at once, the known ones
     * and every coverage lane with their own bits */
    __global const float4 *f = level1 + (long)(y >> 1) * w1 + (x >> 1);
    float4 f0 = f[0], f1 = f[1];
    float16 fill = (float16)(f0, f0, f1, f1);
    int16 m = (int16)(unknown.s000, 0, unknown.s111, 0, unknown.s222, 0, unknown.s333, 0);
    float16 v = BAKER_VLOAD16(color + 4 * t);
    BAKER_VSTORE16(BAKER_V16_SEL(float16, v, fill, m), color + 4 * t);
}
