/* The texture file's pixels from the shaded, filled colour, on the device
 * (baker/shade.py Shader.tile, encode=...): the host hands them to
 * OpenImageIO as they are.  Variants (-D, from baker/textures.py
 * DeviceEncoding.defines):
 *
 *   -DENC_HALF        EXR half RGBA (round to nearest even, as NumPy's
 *                     float32 -> float16), sRGB-decoded unless -DENC_RAW
 *   -DENC_BITS=8|16   PNG/TIFF code values rint(clamp(v, 0, 1) * (2^bits - 1)),
 *                     RGB, or RGBA with -DENC_ALPHA
 *   -DENC_CHUNK=N     texels per work-item, along a row
 *   -DENC_TABLE       (ENC_HALF, not ENC_RAW) the decode's halves read from
 *                     thresholds (enc_thresholds, baker/encode_table.py)
 *                     instead of evaluated: the same bits, ~10x cheaper
 *
 * NumPy twins: baker/colour.py srgb_to_linear and encode_display, and
 * baker/textures.py TextureSink._layered_pixels.  The sRGB decode's power is
 * evaluated in double and rounded once to float (correctly rounded but
 * within ~1e-14 of a tie); NumPy's float32 power is within about 1 ulp of
 * it, so the linear values agree to 1 float ulp, and the half values
 * wherever that ulp does not straddle a half rounding boundary.
 */
#if !defined(ENC_CHUNK) || (!defined(ENC_HALF) && !defined(ENC_BITS))
#error "build with baker/textures.py DeviceEncoding.defines"
#endif
#ifdef ENC_HALF
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#elif ENC_BITS == 8
/* exact: q holds whole numbers in [0, 2^bits - 1] */
#define ENC_CONVERT4(q) convert_uchar4(q)
#define ENC_CONVERT3(q) convert_uchar3(q)
#else
#define ENC_CONVERT4(q) convert_ushort4(q)
#define ENC_CONVERT3(q) convert_ushort3(q)
#endif

#ifdef ENC_HALF
/* t^2.4f for t in [0.09, 2], in double and rounded once, with arithmetic
 * only (PoCL's pow costs ~140 ns a call here, this ~10): t^(12/5) is
 * t^2 y^2 with y = t^(1/5) by Newton's iteration y <- (4y + t/y^4)/5 from a
 * cubic guess (within 6 %; five steps reach double precision), and
 * 2.4f = 12/5 + 2^-23 * 0.8 exactly, so t^2.4f = t^(12/5) t^delta with
 * t^delta = 1 + delta ln t to within 1e-14 (ln t needs no accuracy). */
#define POW_DELTA 9.5367431640625e-08
inline float pow_2p4f(float t)
{
    double x = (double)t;
    double y = ((0.09163093 * x - 0.40439943) * x + 0.72567467) * x + 0.59243237;
    for (int k = 0; k < 5; ++k) {
        double y2 = y * y;
        y = 0.8 * y + 0.2 * x / (y2 * y2);
    }
    double r = x * x * y * y;
    return (float)(r + r * (POW_DELTA * (double)log(t)));
}

/* colour.srgb_to_linear in float32, with its constants rounded to float
 * as NumPy rounds a Python float against a float32 array */
inline float srgb_decode(float x)
{
    float v = fmax(x, 0.0f);
    if (v > 0.04045f) {
        float t = (v + 0.055f) / 1.055f;
        return t <= 2.0f ? pow_2p4f(t) : (float)pow((double)t, (double)2.4f);
    }
    return v / 12.92f;
}

/* the half (round to nearest even) of x, as its bits */
inline ushort half_bits(float x)
{
    ushort h;
    vstore_half_rte(x, 0, (__private half *)&h);
    return h;
}

/* The exact decode's half bits at float bits b (what the table holds) */
inline ushort decoded_half(uint b)
{
    return half_bits(srgb_decode(as_float(b)));
}

/* Thresholds of the decode's half on the float bits (lo, hi]: thr[i] is the
 * least b with decoded_half(b) >= h0 + 1 + i, by bisection (the decode is
 * monotone there: tests/test_encode.py checks every float in the range).
 * lo: decoded_half(lo) == h0; hi: decoded_half(hi) >= h0 + n. */
__kernel void enc_thresholds(const uint lo, const uint hi, const ushort h0, const int n,
                             __global uint *thr)
{
    int i = get_global_id(0);
    if (i >= n)
        return;
    ushort target = (ushort)(h0 + 1 + i);
    uint a = lo, b = hi; /* decoded_half(a) < target <= decoded_half(b) */
    while (b - a > 1) {
        uint m = a + (b - a) / 2;
        if (decoded_half(m) >= target)
            b = m;
        else
            a = m;
    }
    thr[i] = b;
}

#ifdef ENC_TABLE
#if !defined(ENC_SHIFT) || !defined(ENC_STEPS)
#error "ENC_TABLE needs ENC_SHIFT and ENC_STEPS (baker/encode_table.py)"
#endif
/* The table (baker/encode_table.py EncodeTable): for float bits b in
 * (lo, hi] (the decode's power branch up to 1), the half is h0 + the number
 * of thresholds <= b.  coarse[j] counts those <= lo + (j << ENC_SHIFT); a
 * bucket of 2^ENC_SHIFT floats holds at most ENC_STEPS thresholds (the
 * host checks), and thr ends in ENC_STEPS sentinels 0xffffffff. */
struct enc_table {
    __global const uint *thr;
    __global const ushort *coarse;
    uint lo, hi;
    ushort h0;
};

/* the exact decode's half bits of x: the linear branch and anything above
 * hi as srgb_decode computes them, the power branch from the table */
inline ushort table_half(float x, struct enc_table tab)
{
    float v = fmax(x, 0.0f);
    uint b = as_uint(v);
    if (v <= 0.04045f || b > tab.hi)
        return half_bits(srgb_decode(x));
    int c = tab.coarse[(b - tab.lo) >> ENC_SHIFT];
    for (int s = 0; s < ENC_STEPS; ++s)
        c += tab.thr[c] <= b;
    return (ushort)(tab.h0 + c);
}
#endif

/* out[i]: the half bits of the float with bits base + i (i < n): the exact
 * decode's, or with -DENC_TABLE the table's (the host reads the table's
 * ends with the first; the tests compare the two over every float) */
__kernel void enc_range(const uint base, const int n, __global ushort *out
#ifdef ENC_TABLE
                        , __global const uint *thr, __global const ushort *coarse,
                        const uint lo, const uint hi, const ushort h0
#endif
                        )
{
    int i = get_global_id(0);
    if (i >= n)
        return;
#ifdef ENC_TABLE
    struct enc_table tab = {thr, coarse, lo, hi, h0};
    out[i] = table_half(as_float(base + (uint)i), tab);
#else
    out[i] = decoded_half(base + (uint)i);
#endif
}
#endif

/* color: (rows, w, 4) float32 display RGB + coverage; ext: (rows, w) int32
 * ext ids (> 0 covered);  out: (rows, w, C) the file's pixels (ushort
 * holding halves, uchar or ushort code values); stats: (rows, n_chunks, 4)
 * int32 per work-item: covered texels, covered texels with no light (RGB
 * all <= 0), non-finite texels, 0 (summed on the host: no atomics). */
__kernel void encode(__global const float *color, __global const int *ext, const int w,
#ifdef ENC_HALF
                     __global half *out,
#elif ENC_BITS == 8
                     __global uchar *out,
#else
                     __global ushort *out,
#endif
                     __global int4 *stats
#ifdef ENC_TABLE
                     , __global const uint *thr, __global const ushort *coarse,
                     const uint lo, const uint hi, const ushort h0
#endif
                     )
{
#ifdef ENC_TABLE
    struct enc_table tab = {thr, coarse, lo, hi, h0};
    __global ushort *bits = (__global ushort *)out;
#endif
    int chunk = get_global_id(0), y = get_global_id(1);
    int x0 = chunk * ENC_CHUNK;
    int4 s = (int4)(0, 0, 0, 0);
    for (int x = x0; x < x0 + ENC_CHUNK && x < w; ++x) {
        long t = (long)y * w + x;
        float4 c = vload4(t, color);
        int covered = ext[t] > 0;
        s.x += covered;
        s.y += covered && fmax(fmax(c.x, c.y), c.z) <= 0.0f;
        s.z += !(isfinite(c.x) && isfinite(c.y) && isfinite(c.z) && isfinite(c.w));
#ifdef ENC_TABLE
        vstore4((ushort4)(table_half(c.x, tab), table_half(c.y, tab), table_half(c.z, tab),
                          half_bits(c.w)), t, bits);
#elif defined(ENC_HALF)
#ifndef ENC_RAW
        c = (float4)(srgb_decode(c.x), srgb_decode(c.y), srgb_decode(c.z), c.w);
#endif
        vstore_half4_rte(c, t, out);
#else
        float4 q = rint(clamp(c, 0.0f, 1.0f) * (float)((1 << ENC_BITS) - 1));
#ifdef ENC_ALPHA
        vstore4(ENC_CONVERT4(q), t, out);
#else
        vstore3(ENC_CONVERT3(q.xyz), t, out);
#endif
#endif
    }
    stats[(long)y * get_global_size(0) + chunk] = s;
}
