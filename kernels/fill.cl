/* Push-pull fill beyond the gutter, on the device (baker/fill.py).
 * NumPy twin: baker/gutter.py push_pull (float32, the same sums in the same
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

/* level 0 -> level 1: the four texels added in the order (0,0), (1,0),
 * (0,1), (1,1) as (row, column) offsets, unknown or padded ones skipped */
__kernel void pp_reduce0(__global const float *color, __global const int *ext,
                         const int h, const int w, const int h2, const int w2,
                         __global float4 *out)
{
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w2 || y >= h2)
        return;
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
    out[(long)y * w2 + x] = (float4)(c, n);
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

/* every unknown texel of level 0 takes its block's fill from level 1 */
__kernel void pp_fill(__global float *color, __global const int *ext, const int h,
                      const int w, __global const float4 *level1, const int w1)
{
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h)
        return;
    long t = (long)y * w + x;
    if (ext[t] != 0)
        return;
    float3 f = level1[(long)(y >> 1) * w1 + (x >> 1)].xyz;
    color[4 * t] = f.x;
    color[4 * t + 1] = f.y;
    color[4 * t + 2] = f.z;
}
