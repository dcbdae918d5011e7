/* Shared helpers for the brick baker kernels.
 *
 * Everything precision-dependent goes through `real`: float by default,
 * double when the program is built with -DBAKER_FP64 (--precision fp64).
 * GLSL semantics are reproduced exactly where the book relies on them
 * (step, fract, mix, reflect); see baker/reference.py for the NumPy twin.
 */
#ifndef BAKER_H
#define BAKER_H

#ifdef BAKER_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double2 real2;
typedef double3 real3;
/* largest double below 1: what OpenCL's fract() clamps to */
#define FRACT_MAX 0x1.fffffffffffffp-1
#else
typedef float real;
typedef float2 real2;
typedef float3 real3;
#define FRACT_MAX 0x1.fffffep-1f
#endif

/* Per-triangle setup record, filled on the host in float64 (baker/shade.py,
 * triangle_setup) and stored as `real`.  Offsets in units of `real`. */
#define TRI_STRIDE 48
#define T_Q0 0      /* local modeling position at the anchor texel centre */
#define T_QI 3      /* d position / d texel column  (texel footprint edge) */
#define T_QJ 6      /* d position / d texel row, +j = +v = up              */
#define T_E0 9      /* eye-space position at the anchor texel centre       */
#define T_EI 12
#define T_EJ 15
#define T_B1 18     /* b1 = c0 + c1*di + c2*dj                             */
#define T_B2 21     /* b2 = c0 + c1*di + c2*dj                             */
#define T_EN 24     /* eye-space vertex normals n0, n1, n2 (9)             */
#define T_VI 33     /* per-vertex light intensity (vertex lighting)        */
#define T_ORIGIN 36 /* pattern cell origin added back for the position AOV */
#define T_MN 39     /* modeling-space vertex normals n0, n1, n2 (9)        */

/* Shading parameters, one small constant array (kernel argument, so a new
 * colour or light does not rebuild the program). */
#define P_BRICK 0       /* BrickColor r g b   */
#define P_MORTAR 3      /* MortarColor r g b  */
#define P_SIZE 6        /* BrickSize x y      */
#define P_PCT 8         /* BrickPct x y       */
#define P_LIGHT 10      /* LightPosition (eye) x y z */
#define P_SPEC 13       /* SpecularContribution      */
#define P_SHINE 14      /* specular exponent         */
#define P_COUNT 16

/* OpenCL's fract(): x - floor(x) clamped below 1 (NumPy twin: reference.fract). */
inline real fract1(real x)
{
    return fmin(x - floor(x), (real)FRACT_MAX);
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

/* Listing 6.1, from ecPosition and the (unnormalized) eye-space normal. */
inline real light_intensity(real3 ec_position, real3 ec_normal, __constant real *P)
{
    real3 tnorm = safe_normalize(ec_normal);
    real3 light = (real3)(P[P_LIGHT], P[P_LIGHT + 1], P[P_LIGHT + 2]);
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
        spec = spec > (real)0 ? pow(spec, P[P_SHINE]) : (real)0;
    }
    return ((real)1 - P[P_SPEC]) * diffuse + P[P_SPEC] * spec;
#endif
}

/* Listing 6.2's useBrick.x * useBrick.y at modeling position (x, y), after
 * the row offset: 1 = brick, 0 = mortar. */
inline real brick_point(real2 mc, __constant real *P)
{
    real2 position = (real2)(mc.x / P[P_SIZE], mc.y / P[P_SIZE + 1]);
    if (fract1(position.y * (real)0.5) > (real)0.5)
        position.x += (real)0.5;
    position.x = fract1(position.x);
    position.y = fract1(position.y);
    return step1(position.x, P[P_PCT]) * step1(position.y, P[P_PCT + 1]);
}

#endif
