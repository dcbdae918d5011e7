/* The texture file's pixels from the shaded, filled colour, on the device
 * (baker/shade.py Shader.tile, encode=...): the host hands them to
 * OpenImageIO as they are.  Variants (-D, from baker/io/textures.py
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
 * baker/io/textures.py TextureSink._layered_pixels.  The sRGB decode's power is
 * evaluated in double and rounded once to float (correctly rounded but
 * within ~1e-14 of a tie); NumPy's float32 power is within about 1 ulp of
 * it, so the linear values agree to 1 float ulp, and the half values
 * wherever that ulp does not straddle a half rounding boundary.
 */
#include <builtins.h>

#if !defined(ENC_CHUNK) || (!defined(ENC_HALF) && !defined(ENC_BITS))
#error "build with baker/io/textures.py DeviceEncoding.defines"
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
#ifndef ENC_SHIFT
#error "ENC_TABLE needs ENC_SHIFT (baker/encode_table.py)"
#endif
/* The table (baker/encode_table.py EncodeTable): for float bits b in
 * (lo, hi] (the decode's power branch up to 1), d = b - lo falls in bucket
 * d >> ENC_SHIFT, whose entry packs the half of the bucket's first float
 * (low 16 bits) and the offset in the bucket of the one threshold it may
 * hold (high 16 bits; 2^ENC_SHIFT for none: the host checks that no bucket
 * holds two): the half steps up by one from there on. */
#define ENC_MASK ((1u << ENC_SHIFT) - 1u)

inline ushort table_entry_half(uint d, uint e)
{
    return (ushort)((e & 0xffffu) + ((d & ENC_MASK) >= (e >> 16)));
}

/* the exact decode's half bits of x: the linear branch and anything above
 * hi as srgb_decode computes them, the power branch from the table */
inline ushort table_half(float x, __global const uint *tab, uint lo, uint hi)
{
    float v = fmax(x, 0.0f);
    uint b = as_uint(v);
    if (v <= 0.04045f || b > hi)
        return half_bits(srgb_decode(x));
    uint d = b - lo;
    return table_entry_half(d, tab[d >> ENC_SHIFT]);
}
#endif

/* out[i]: the half bits of the float with bits base + i (i < n): the exact
 * decode's, or with -DENC_TABLE the table's (the host reads the table's
 * ends with the first; the tests compare the two over every float) */
__kernel void enc_range(const uint base, const int n, __global ushort *out
#ifdef ENC_TABLE
                        , __global const uint *tab, const uint lo, const uint hi
#endif
                        )
{
    int i = get_global_id(0);
    if (i >= n)
        return;
#ifdef ENC_TABLE
    out[i] = table_half(as_float(base + (uint)i), tab, lo, hi);
#else
    out[i] = decoded_half(base + (uint)i);
#endif
}
#endif

#ifdef ENC_HALF
#define ENC_OUT __global half *
#elif ENC_BITS == 8
#define ENC_OUT __global uchar *
#else
#define ENC_OUT __global ushort *
#endif
#ifdef ENC_TABLE
#define TABLE_ARGS , __global const uint *tab, const uint lo, const uint hi
#define TABLE_PASS , tab, lo, hi
#else
#define TABLE_ARGS
#define TABLE_PASS
#endif

/* The four-texel path's builtins, inline (as kernels/shade.cl's vector
 * path: PoCL's kernel library is built for another CPU model, so LLVM
 * inlines none of it, and vload16, vstore16, select, any, fmax and min
 * were calls with their vectors spilled around them: a third of this
 * kernel's samples). The same results: loads and stores are plain
 * unaligned vector accesses, the selects below are OpenCL's ?: on vector
 * conditions (select by each lane's sign bit, as select), fmax(v, 0) is v
 * where v > 0 (0 for NaN and both zeros, as the library's), min exact. */
#ifdef BAKER_CLANG_BUILTINS
typedef float16 enc_float16_u __attribute__((aligned(4)));
typedef int4 enc_int4_u __attribute__((aligned(4)));
typedef ushort16 enc_ushort16_u __attribute__((aligned(2)));
#define ENC_LOAD16(p) (*(__global const enc_float16_u *)(p))
#define ENC_LOAD_I4(p) (*(__global const enc_int4_u *)(p))
#define ENC_STORE_US16(v, p) (*(__global enc_ushort16_u *)(p) = (v))
#else
#define ENC_LOAD16(p) BAKER_VLOAD16(p)
#define ENC_LOAD_I4(p) vload4(0, (p))
#define ENC_STORE_US16(v, p) BAKER_VSTORE16((v), (p))
#endif
inline float16 enc_max0(float16 v)
{
    return (v > 0.0f) ? v : (float16)(0.0f);
}
inline int enc_any16(int16 c)
{
    int8 c8 = c.lo | c.hi;
    int4 c4 = c8.lo | c8.hi;
    int2 c2 = c4.lo | c4.hi;
    return (c2.x | c2.y) < 0;
}

/* covered, covered with no light (RGB all <= 0), non-finite, of texel c */
inline int4 texel_stats(float4 c, int ext)
{
    int covered = ext > 0;
    return (int4)(covered, covered && fmax(fmax(c.x, c.y), c.z) <= 0.0f,
                  !(isfinite(c.x) && isfinite(c.y) && isfinite(c.z) && isfinite(c.w)), 0);
}

/* the file's pixel of texel t from its colour c (one texel: row tails and
 * the table's rare lanes; encode4 gives the same values four at a time) */
inline void encode_pixel(float4 c, long t, ENC_OUT out TABLE_ARGS)
{
#ifdef ENC_TABLE
    vstore4((ushort4)(table_half(c.x, tab, lo, hi), table_half(c.y, tab, lo, hi),
                      table_half(c.z, tab, lo, hi), half_bits(c.w)),
            t, (__global ushort *)out);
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

/* texel_stats of four texels v (4 x RGBA) with ext ids e, as -1/0 lanes
 * summed into *acc (.x covered, .y dark, .z non-finite; one lane a texel):
 * explicit vectors, since PoCL vectorizes neither the loop nor across
 * work-items here (the scalar body's && and isfinite branch) */
inline void stats4(float16 v, int4 e, int4 *cov, int4 *dark, int4 *bad)
{
    float4 m = fmax(fmax(v.s048c, v.s159d), v.s26ae);
    int4 c = e > 0;
    /* non-finite: all exponent bits set, as isfinite tests */
    int16 nf = (as_int16(v) & 0x7f800000) == 0x7f800000;
    *cov += c;
    *dark += c & (m <= 0.0f);
    *bad += nf.s048c | nf.s159d | nf.s26ae | nf.s37bf;
}

/* the half bits of the 16 lanes of x (round to nearest even) */
inline ushort16 half_bits16(float16 x)
{
    ushort16 h;
    BAKER_VSTORE_HALF16_RTE(x, (__private half *)&h);
    return h;
}

#ifdef ENC_TABLE
#define ENC_GATHER(k) tab[d.s##k >> ENC_SHIFT]
/* table_half of the RGB lanes of four texels v, half_bits of their
 * coverage lanes; returns 0 (nothing stored) when a lane lies above hi
 * (the evaluated power: encode_pixel takes those texels) */
inline int encode4(float16 v, long t, ENC_OUT out TABLE_ARGS)
{
    float16 v0 = enc_max0(v);
    uint16 b = as_uint16(v0);
    const int16 rgb = (int16)(-1, -1, -1, 0, -1, -1, -1, 0, -1, -1, -1, 0, -1, -1, -1, 0);
    if (enc_any16(rgb & (b > hi)))
        return 0;
    /* lanes on the linear branch (b <= lo) read any valid bucket, unused */
    uint16 span = (uint16)(hi - lo), off = b - lo;
    uint16 d = (off < span) ? off : span;
    uint16 e = (uint16)(ENC_GATHER(0), ENC_GATHER(1), ENC_GATHER(2), 0u, ENC_GATHER(4),
                        ENC_GATHER(5), ENC_GATHER(6), 0u, ENC_GATHER(8), ENC_GATHER(9),
                        ENC_GATHER(a), 0u, ENC_GATHER(c), ENC_GATHER(d), ENC_GATHER(e), 0u);
    uint16 table = (e & 0xffffu) + (as_uint16((d & ENC_MASK) >= (e >> 16)) & 1u);
    ushort16 h = BAKER_CONVERT16(ushort, table);
    short16 linear = BAKER_CONVERT16(short, b <= lo);
    short16 alpha = BAKER_CONVERT16(short, ~rgb);
    h = linear ? half_bits16(v0 / 12.92f) : h;
    h = alpha ? half_bits16(v) : h;
    ENC_STORE_US16(h, (__global ushort *)out + 4 * t);
    return 1;
}
#else
/* encode_pixel of four texels v, four at a time; returns 1 */
inline int encode4(float16 v, long t, ENC_OUT out TABLE_ARGS)
{
#ifdef ENC_HALF
#ifndef ENC_RAW
    return 0; /* the evaluated decode: one texel at a time */
#endif
    BAKER_VSTORE_HALF16_RTE(v, out + 4 * t);
#else
    float16 c = BAKER_V16_3(clamp, float16, v, 0.0f, 1.0f);
    float16 q = BAKER_V16_1(rint, float16, c * (float)((1 << ENC_BITS) - 1));
#if ENC_BITS == 8
    uchar16 u = BAKER_CONVERT16(uchar, q);
#else
    ushort16 u = BAKER_CONVERT16(ushort, q);
#endif
#ifdef ENC_ALPHA
    BAKER_VSTORE16(u, out + 4 * t);
#else
    vstore8(u.s01245689, 0, out + 3 * t);
    vstore4(u.sacde, 0, out + 3 * t + 8);
#endif
#endif
    return 1;
}
#endif

/* color: (rows, w, 4) float32 display RGB + coverage; ext: (rows, w) int32
 * ext ids (> 0 covered);  out: (rows, w, C) the file's pixels (ushort
 * holding halves, uchar or ushort code values); stats: (rows, n_chunks, 4)
 * int32 per work-item: covered texels, covered texels with no light (RGB
 * all <= 0), non-finite texels, 0 (summed on the host: no atomics).
 * A work-item takes ENC_CHUNK texels of a row, four at a time (encode4,
 * stats4), the row's last few one at a time. */
__kernel void encode(__global const float *color, __global const int *ext, const int w,
                     ENC_OUT out, __global int4 *stats TABLE_ARGS)
{
    int chunk = get_global_id(0), y = get_global_id(1);
    int x = chunk * ENC_CHUNK, x1 = min(x + ENC_CHUNK, w);
    long row = (long)y * w;
    int4 cov = (int4)(0), dark = (int4)(0), bad = (int4)(0);
    for (; x + 4 <= x1; x += 4) {
        long t = row + x;
        float16 v = ENC_LOAD16(color + 4 * t);
        stats4(v, ENC_LOAD_I4(ext + t), &cov, &dark, &bad);
        if (!encode4(v, t, out TABLE_PASS)) {
            for (int k = 0; k < 4; ++k)
                encode_pixel(vload4(t + k, color), t + k, out TABLE_PASS);
        }
    }
    int4 s = -(int4)(cov.x + cov.y + cov.z + cov.w, dark.x + dark.y + dark.z + dark.w,
                     bad.x + bad.y + bad.z + bad.w, 0);
    for (; x < x1; ++x) {
        long t = row + x;
        float4 c = vload4(t, color);
        s += texel_stats(c, ext[t]);
        encode_pixel(c, t, out TABLE_PASS);
    }
    stats[(long)y * get_global_size(0) + chunk] = s;
}
