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
                     __global int4 *stats)
{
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
#ifdef ENC_HALF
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
