/* Shared helpers of the shading kernels (kernels/shade.cl and the pattern it
 * includes); nothing pattern-specific.
 *
 * Everything precision-dependent goes through `real`: float by default,
 * double when the program is built with -DBAKER_FP64 (--precision fp64).
 * GLSL semantics are reproduced exactly where the book relies on them
 * (step, fract, mix, reflect); see baker/reference/kernels.py for the NumPy twin.
 */
#ifndef BAKER_H
#define BAKER_H

#ifdef BAKER_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double2 real2;
typedef double3 real3;
typedef double4 real4;
/* largest double below 1: what OpenCL's fract() clamps to */
#define FRACT_MAX 0x1.fffffffffffffp-1
#else
typedef float real;
typedef float2 real2;
typedef float3 real3;
typedef float4 real4;
#define FRACT_MAX 0x1.fffffep-1f
#endif

/* The host's constants (baker/abi.py), passed to every build as -D options
 * by baker/device.py: the per-triangle record's layout (TRI_STRIDE, T_*,
 * filled by baker/shade.py triangle_setup, offsets in units of `real`) and
 * the LIGHTING_* and AA_* mode codes.  No copies here: a build without them
 * is a bug, not a default. */
#if !defined(TRI_STRIDE) || !defined(T_Q0) || !defined(T_QI) || !defined(T_QJ) || \
    !defined(T_E0) || !defined(T_EI) || !defined(T_EJ) || !defined(T_B1) || !defined(T_B2) || \
    !defined(T_EN) || !defined(T_VI) || !defined(T_ORIGIN) || !defined(T_MN) || \
    !defined(T_P0) || !defined(T_PI) || !defined(T_PJ)
#error "triangle record layout missing: build with baker/abi.py BUILD_DEFINES"
#endif
#if !defined(LIGHTING_NONE) || !defined(LIGHTING_VERTEX) || !defined(LIGHTING_TEXEL) || \
    !defined(AA_NONE) || !defined(AA_SMOOTH) || !defined(AA_ANALYTIC) || !defined(AA_SSAA) || \
    !defined(AA_ADAPTIVE)
#error "mode codes missing: build with baker/abi.py BUILD_DEFINES"
#endif

/* The lighting vector L (a kernel argument, so a new light does not rebuild
 * the program): offsets -DL_<NAME> from baker/params.py LIGHT_PARAMS. */
#if !defined(L_LIGHT_POSITION) || !defined(L_SPECULAR) || !defined(L_SHININESS)
#error "lighting vector layout missing: build with baker/shade.py shade_defines"
#endif

/* floor, fabs, fmin, fmax and clamp, inline, for the hot scalar code (the
 * patterns' integrals, fract1).  PoCL's kernel library is built for another
 * CPU model than the kernels (skylake-avx512 against rocketlake here), so
 * LLVM inlines none of its functions and each of these was a call.  They
 * are the library's functions, bit for bit: floor and fabs are exact (any
 * correct one gives the same bits, -0 kept), and fmin / fmax are what its
 * code does: the other operand where b is NaN, else the smaller / larger,
 * b on ties; clamp(x, lo, hi) = fmin(fmax(x, lo), hi). */
#include <builtins.h>
inline real floor1(real x)
{
    return BAKER_FLOOR(x);
}
inline real fabs1(real x)
{
    return BAKER_FABS(x);
}
inline real fmin1(real a, real b)
{
    return (a < b || b != b) ? a : b;
}
inline real fmax1(real a, real b)
{
    return (a > b || b != b) ? a : b;
}
inline real clamp1(real x, real lo, real hi)
{
    return fmin1(fmax1(x, lo), hi);
}

/* OpenCL's fract(): x - floor(x) clamped below 1 (NumPy twin: reference.fract). */
inline real fract1(real x)
{
    return fmin1(x - floor1(x), (real)FRACT_MAX);
}

/* GLSL step(edge, x) = x < edge ? 0 : 1 */
inline real step1(real edge, real x)
{
    return x < edge ? (real)0 : (real)1;
}

/* normalize() that maps the zero vector (and anything non-finite) to zero,
 * so a zero normal or a light on the surface gives no light, not NaN.
 * Scaled by the largest component first, so the squared length neither
 * overflows (a light 1e20 away) nor underflows (a 1e-25 normal) in float. */
inline real3 safe_normalize(real3 v)
{
    real big = fmax(fmax(fabs(v.x), fabs(v.y)), fabs(v.z));
    if (!(big > (real)0) || !isfinite(big))
        return (real3)(0, 0, 0);
    v = v / big;
    real len2 = dot(v, v); /* in [1, 3], or NaN when a component was NaN */
    if (!(len2 >= (real)1) || !isfinite(len2))
        return (real3)(0, 0, 0);
    return v * rsqrt(len2);
}

/* GLSL reflect(I, N) = I - 2 dot(N, I) N */
inline real3 reflect3(real3 i, real3 n)
{
    return i - (real)2 * dot(n, i) * n;
}

/* pow(x, Shininess) for the specular term.  With -DSPEC_POW_N=n (baker/shade.py
 * shade_defines: the exponent is a whole number 1 <= n <= 16, e.g. the default
 * 16) it is x^n by repeated squaring, unrolled at build time (4 multiplies for
 * 16) instead of PoCL's pow (a call to an extended-precision log and exp: a
 * third of a texel-lit texel's time).  The chain runs in double where the
 * device has it (SPEC_POW_WIDE), then rounds once to real: any multiplication
 * chain for x^n rounds n - 1 times, (n - 1) 2^-53 relative in double, so the
 * result is within 2^-24 + n 2^-53 of x^n relative (correctly rounded but for
 * near-ties; 2^-150 absolute where it is subnormal in float).  Without double
 * the chain is in real: (n - 1) u (1 + u)^n, u = 2^-24 (15 u < 9e-7 for 16).
 * tests/test_shade.py checks the bound on the device (kernel spec_power).
 * SPEC_POW_BODY is the one sequence of operations, so the vector path
 * (kernels/shade.cl spec_pow_v) gives the scalar path's bits. */
#ifdef SPEC_POW_N
#if SPEC_POW_N < 1 || SPEC_POW_N > 16
#error "SPEC_POW_N: a whole exponent in [1, 16]"
#endif
#if defined(cl_khr_fp64) && !defined(BAKER_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define SPEC_POW_WIDE 1
#endif
/* x^SPEC_POW_N of x (type T) in type W (T or its double counterpart);
 * CONV(v, type): T -> W and back (a cast, or a vector conversion).
 * Binary powering from the low bit, spelled out (LLVM does not unroll a
 * loop over n >>= 1): b runs through x^(2^k), r gathers the bits of n
 * (its first product is 1 * b, exact). */
#define SPEC_POW_BIT(k)                                       \
    if (SPEC_POW_N >= (1 << (k))) {                           \
        if ((k) > 0)                                          \
            b = b * b;                                        \
        if (SPEC_POW_N & (1 << (k)))                          \
            r = r * b;                                        \
    }
#define SPEC_POW_BODY(T, W, CONV, x)                          \
    W r = (W)1, b = CONV(x, W);                               \
    SPEC_POW_BIT(0) SPEC_POW_BIT(1) SPEC_POW_BIT(2)           \
    SPEC_POW_BIT(3) SPEC_POW_BIT(4)                           \
    return CONV(r, T);
#define SPEC_POW_CAST(v, type) ((type)(v))
inline real spec_pow(real x, __constant real *L)
{
#ifdef SPEC_POW_WIDE
    SPEC_POW_BODY(real, double, SPEC_POW_CAST, x)
#else
    SPEC_POW_BODY(real, real, SPEC_POW_CAST, x)
#endif
}
#else
inline real spec_pow(real x, __constant real *L)
{
    return pow(x, L[L_SHININESS]);
}
#endif

/* Listing 6.1, from ecPosition and the (unnormalized) eye-space normal. */
inline real light_intensity(real3 ec_position, real3 ec_normal, __constant real *L)
{
    real3 tnorm = safe_normalize(ec_normal);
    real3 light = (real3)(L[L_LIGHT_POSITION], L[L_LIGHT_POSITION + 1], L[L_LIGHT_POSITION + 2]);
    real3 light_vec = safe_normalize(light - ec_position);
    real diffuse = fmax(dot(light_vec, tnorm), (real)0);
#ifdef NO_SPECULAR
    return diffuse;
#else
    real spec = (real)0;
    if (diffuse > (real)0) {
        real3 reflect_vec = reflect3(-light_vec, tnorm);
        real3 view_vec = safe_normalize(-ec_position);
        spec = fmax(dot(reflect_vec, view_vec), (real)0);
        /* GLSL leaves pow(0, 0) undefined: no highlight where the reflection
         * faces away (also for exponent 0, or one that rounds to 0 in float) */
        spec = spec > (real)0 ? spec_pow(spec, L) : (real)0;
    }
    return ((real)1 - L[L_SPECULAR]) * diffuse + L[L_SPECULAR] * spec;
#endif
}

/* GLSL smoothstep, spelled out (OpenCL's is undefined for edge0 >= edge1). */
inline real smoothstep1(real e0, real e1, real x)
{
    real t = clamp((x - e0) / (e1 - e0), (real)0, (real)1);
    return t * t * ((real)3 - (real)2 * t);
}

/* #include of a file named by a -D option (kernels/shade.cl's pattern), in
 * angle brackets like every include here: a quoted include of the program's
 * own source is looked up in the process' working directory first, where
 * any file of the same name (a user's brick.cl) would be built instead. */
#define BAKER_ANGLE(x) <x>

#endif
