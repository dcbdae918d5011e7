/* The lit shader of OpenGL Shading Language chapter 6, evaluated in UV
 * space, over a pattern.  Variants are chosen at build time (baker/shade.py
 * shade_defines; baker/device.py builds them):
 *
 *   -DPATTERN_SOURCE=F the pattern's source: a kernels/ file (brick.cl: the
 *                      book's Listing 6.2), or the path of a registered
 *                      pattern's beside its module; with its vector offsets
 *                      -DP_<NAME>, it provides the pattern contract
 *                      (baker/patterns/__init__.py)
 *   -DLIGHTING=code    none | vertex (Listing 6.1 at the vertices,
 *                      interpolated) | texel (per-texel position & normal)
 *   -DNO_SPECULAR      SpecularContribution == 0: no specular code at all
 *   -DSPEC_POW_N=n     Shininess is the whole number n in [1, 16]: x^n by
 *                      squarings instead of pow (kernels/baker.h spec_pow)
 *   -DOUT_LIGHT / -DOUT_POSITION / -DOUT_NORMAL   extra outputs
 *   -DAOV_ONLY         the extra outputs alone, the colour neither computed
 *                      nor stored (its argument unused): a band's outputs
 *                      shaded a block of rows at a time after its colour
 *                      (baker/shade.py Shader.aov_block), the same values
 *   -DBAKER_FP64       everything in double
 *   -DAA_MODE=code     antialiasing of the pattern over the texel's
 *                      footprint: none | smooth | analytic | ssaa (AA_N x AA_N
 *                      samples) | adaptive (AA_N x AA_N samples only where the
 *                      pattern may change, else one)
 *   -DAA_N=N           samples per axis (ssaa, adaptive)
 *   -DSHADE_W=W        texels per work-item: 1, or 8 / 16 for the vector
 *                      path (float, colour only, AA none/analytic/adaptive,
 *                      a pattern with pattern_point_v)
 *
 * The mode codes (LIGHTING_*, AA_*) and the triangle record layout come from
 * baker/abi.py, the lighting vector's offsets (L_*) from baker/params.py.
 * Light is evaluated at the texel centre and multiplies the filtered albedo;
 * lit analytic, ssaa and adaptive bakes then filter the product of albedo
 * and light over the footprint (lit_weight below; docs/accuracy.md, "Light
 * and the filter").
 *
 * NumPy twin: baker/reference/kernels.py (shade_reference, vertex_light_reference).
 */
#include <baker.h>
#if defined(LIGHTING) && LIGHTING != LIGHTING_TEXEL
#define POLY_FIRST_MOMENTS 1 /* only texel light's model takes the second ones */
#endif
#include <poly.h> /* the texel light's terminator (poly_ramp_mean) */

#if !defined(LIGHTING) || !defined(AA_MODE) || !defined(PATTERN_SOURCE)
#error "build with baker/shade.py shade_defines (LIGHTING, AA_MODE, PATTERN_SOURCE)"
#endif
#if (AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE) && !defined(AA_N)
#error "AA_N (samples per axis) missing"
#endif

#ifndef SHADE_W
#error "SHADE_W (texels per work-item) missing: build with baker/shade.py shade_defines"
#endif

#if SHADE_W > 1
/* the vector path's types (before the pattern, whose pattern_point_v uses them) */
#define SHADE_VECTOR_TYPES 1
#define BAKER_CAT(a, b) a##b
#define BAKER_XCAT(a, b) BAKER_CAT(a, b)
typedef BAKER_XCAT(float, SHADE_W) realv;
typedef BAKER_XCAT(float, SHADE_W) floatv;
typedef BAKER_XCAT(int, SHADE_W) intv;
#define CONVERT_FLOATV(x) (x)
#if SHADE_W == 8
#define LANE_INDEX ((intv)(0, 1, 2, 3, 4, 5, 6, 7))
#elif SHADE_W == 16
#define LANE_INDEX ((intv)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#else
#error "SHADE_W: 1, 8 or 16"
#endif
/* an intv in global memory at 4-byte alignment (vload's contract, as a
 * plain load: clang's unaligned vector types); int -> real conversion */
#ifdef BAKER_CLANG_BUILTINS
typedef intv intv_u __attribute__((aligned(4)));
#define LOAD_INTV(p) (*(__global const intv_u *)(p))
#define CONVERT_REALV(v) __builtin_convertvector((v), realv)
#define CONVERT_V(v, type) __builtin_convertvector((v), type)
#else
#define LOAD_INTV(p) BAKER_XCAT(vload, SHADE_W)(0, (p))
#define CONVERT_REALV(v) BAKER_XCAT(convert_float, SHADE_W)(v)
#if BAKER_SPLIT16 && SHADE_W == 8
/* spec_pow_v's double8 is 512 bits: into the library in halves
 * (builtins.h BAKER_SPLIT16 says why; exact conversions, the same bits) */
#define CONVERT_V(v, type) BAKER_XCAT(convert_split_, type)(v)
inline double8 convert_split_double8(float8 v)
{
    return (double8)(convert_double4(v.lo), convert_double4(v.hi));
}
inline float8 convert_split_float8(double8 v)
{
    return (float8)(convert_float4(v.lo), convert_float4(v.hi));
}
#else
#define CONVERT_V(v, type) BAKER_XCAT(convert_, type)(v)
#endif
#endif

/* The vector path's builtins, inline.  PoCL's kernel library is built for
 * another CPU model than the one it compiles kernels for (skylake-avx512
 * against rocketlake here), so LLVM inlines none of its functions: every
 * select, fmax or floor was a call, with the live vectors spilled around
 * it (a fifth of a texel-lit run's time in their bodies alone).  These are
 * the same functions, bit for bit, as PoCL's (whose code they mirror; the
 * one-texel path keeps the library's, but for baker.h's floor1 ... clamp1
 * in the brick integrals): tests/test_shade.py checks them against the
 * library (kernel builtins_check) and the two paths' bits equal. */
/* select(a, b, c): b where c's lanes are set (-1; OpenCL's ?: on a vector
 * condition is select, by the sign bit) */
#define VSEL(a, b, c) ((c) ? (b) : (a))
/* fmax / fmin: the other operand where b is NaN, else the larger / smaller,
 * b on ties (PoCL's, from LLVM's maxnum / minnum on x86) */
inline realv vmax(realv a, realv b)
{
    return VSEL(b, a, (a > b) | (b != b));
}
inline realv vmin(realv a, realv b)
{
    return VSEL(b, a, (a < b) | (b != b));
}
inline realv vabs(realv x)
{
    return BAKER_XCAT(as_float, SHADE_W)(BAKER_XCAT(as_int, SHADE_W)(x) & (intv)0x7fffffff);
}
/* isfinite: -1 on finite lanes (NaN compares false) */
inline intv vfinite(realv x)
{
    return vabs(x) < (realv)INFINITY;
}
/* floor is exact: any correct one gives the same bits (llvm.floor inline) */
inline realv vfloor(realv x)
{
    return BAKER_FLOOR(x);
}
/* rsqrt: PoCL's is 1 / sqrt, both correctly rounded; sqrt by the x86
 * builtin where the vector is one AVX register (else the library's call) */
inline realv vrsqrt(realv x)
{
#if SHADE_W == 8 && defined(__AVX__) && defined(BAKER_CLANG_BUILTINS)
    return (realv)1 / __builtin_ia32_sqrtps256(x);
#else
    return rsqrt(x);
#endif
}
/* any(): whether some lane's sign bit is set (halves or'd together:
 * a lane loop went through the stack) */
inline int vany(intv c)
{
#if SHADE_W == 16
    int8 c8 = c.lo | c.hi;
#else
    int8 c8 = c;
#endif
    int4 c4 = c8.lo | c8.hi;
    int2 c2 = c4.lo | c4.hi;
    return (c2.x | c2.y) < 0;
}

/* mix(a, b, t) as PoCL's: a + (b - a) * t, rounded at each step (separate
 * statements: nothing contracted to an fma); for a pattern's PATTERN_ALBEDO_V */
inline realv mix_v(realv a, realv b, realv t)
{
    realv d = b - a;
    d = d * t;
    return a + d;
}
#endif

#include BAKER_ANGLE(PATTERN_SOURCE)

#ifdef PATTERN_NO_MAY_CROSS
/* A pattern that does not say where its edges can be (a pattern file
 * without pattern_may_cross): every footprint may cross one, so adaptive:N
 * samples every texel, as ssaa:N does. */
inline int pattern_may_cross(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    return 1;
}
#endif

/* Listing 6.1 per vertex: the book's vertex shader.
 * ec_position, ec_normal: (V, 3) real, eye space (modelview applied on the
 * host in float64); intensity: (V,) real. */
__kernel void vertex_light(__global const real *ec_position,
                           __global const real *ec_normal,
                           const int n_vertices,
                           __constant real *L,
                           __global real *intensity)
{
    int v = get_global_id(0);
    if (v >= n_vertices)
        return;
    real3 p = vload3(v, ec_position);
    real3 n = vload3(v, ec_normal);
    intensity[v] = light_intensity(p, n, L);
}

/* spec_pow (kernels/baker.h: pow(x, Shininess), or x^SPEC_POW_N by
 * squarings) of n values, for its test (tests/test_shade.py, against
 * float64 x**n).  x, y: (n,) real. */
__kernel void spec_power(__global const real *x, const int n, __constant real *L,
                         __global real *y)
{
    int k = get_global_id(0);
    if (k < n)
        y[k] = spec_pow(x[k], L);
}

inline real3 tri_vec(__global const real *t, int offset)
{
    return (real3)(t[offset], t[offset + 1], t[offset + 2]);
}

/* (b0, b1, b2): triangle T's barycentrics at texel offset (di, dj), its
 * affine maps continued (unclamped) */
inline real3 tri_barycentrics(__global const real *T, real di, real dj)
{
    real b1 = T[T_B1] + di * T[T_B1 + 1] + dj * T[T_B1 + 2];
    real b2 = T[T_B2] + di * T[T_B2 + 1] + dj * T[T_B2 + 2];
    real b0 = (real)1 - b1 - b2;
    return (real3)(b0, b1, b2);
}

#if (AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE) && !defined(PATTERN_COLOUR)
/* AA_N x AA_N samples at the centres of a regular stratification of the
 * footprint parallelogram mc + s*qi + t*qj, s, t in [-1/2, 1/2]. */
inline real supersample(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real sum = 0;
    for (int l = 0; l < AA_N; ++l) {
        real t = ((real)l + (real)0.5) / (real)AA_N - (real)0.5;
        for (int k = 0; k < AA_N; ++k) {
            real s = ((real)k + (real)0.5) / (real)AA_N - (real)0.5;
            sum += pattern_point(mc + s * qi + t * qj, P);
        }
    }
    return sum / (real)(AA_N * AA_N);
}
#endif

#ifndef PATTERN_COLOUR
/* The pattern's weight over the texel with its centre at mc (pattern
 * coordinates) and triangle record T, by the build's AA_MODE. */
inline real texel_weight(real3 mc, __global const real *T, __constant real *P)
{
#if AA_MODE == AA_NONE
    return pattern_point(mc, P);
#else
    /* the texel's footprint: exact per triangle (no finite differences) */
    real3 qi = tri_vec(T, T_PI), qj = tri_vec(T, T_PJ);
#if AA_MODE == AA_SMOOTH
    return pattern_smooth(mc, qi, qj, P);
#elif AA_MODE == AA_ANALYTIC
    /* texels the pattern is constant on need no integral (most of them) */
    return pattern_may_cross(mc, qi, qj, P) ? pattern_analytic(mc, qi, qj, P)
                                            : pattern_point(mc, P);
#elif AA_MODE == AA_SSAA
    return supersample(mc, qi, qj, P);
#elif AA_MODE == AA_ADAPTIVE
    return pattern_may_cross(mc, qi, qj, P) ? supersample(mc, qi, qj, P)
                                            : pattern_point(mc, P);
#else
#error "unknown AA_MODE"
#endif
#endif
}

#if AA_MODE == AA_ANALYTIC || AA_MODE == AA_ADAPTIVE
/* texel_weight of a texel whose footprint (qi, qj) may cross an edge */
inline real texel_weight_crossing(real3 mc, real3 qi, real3 qj, __constant real *P)
{
#if AA_MODE == AA_ANALYTIC
    return pattern_analytic(mc, qi, qj, P);
#else
    return supersample(mc, qi, qj, P);
#endif
}
#endif

#if LIGHTING != LIGHTING_NONE && !defined(PATTERN_COLOUR) && \
    (AA_MODE == AA_ANALYTIC || AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE)
/* The lit filters: the box filter of albedo(p) * light(p) over a covered
 * texel's footprint.  The albedo is affine in the weight, so with I the
 * light at the centre the colour is
 *     albedo(w) * I + albedo(0) * X + (albedo(1) - albedo(0)) * Y,
 * (X, Y) = (mean light - I, mean of weight * light - w * I): the light
 * terms, from the light's model over the footprint (light_model: second
 * order for texel light, affine for vertex light, where X = 0 and Y = 0
 * on a footprint that is all brick or all mortar); 0 on gutter texels,
 * which keep their centre's light. */
#define LIT_FILTER 1

/* The light's model over the footprint of the texel (di, dj), I its light
 * at the centre: g = (gs, gt, hs, ht), the light being taken as
 *     I + gs*s + gt*t + 2*hs*s^2 + 2*ht*t^2
 * at footprint offset (s, t), x its mean over the footprint less I, and
 * delta the terminator's part of x (below).  Vertex light is affine: its
 * gradient from the record, exact, and hs = ht = x = delta = 0. */
typedef struct {
    real4 g;
    real x, delta;
} lit_model;

#if LIGHTING == LIGHTING_VERTEX
inline lit_model light_model(__global const real *T, real di, real dj, real I,
                             __constant real *L)
{
    real v0 = T[T_VI];
    real d1 = T[T_VI + 1] - v0, d2 = T[T_VI + 2] - v0;
    lit_model m = {(real4)(d1 * T[T_B1 + 1] + d2 * T[T_B2 + 1],
                           d1 * T[T_B1 + 2] + d2 * T[T_B2 + 2], (real)0, (real)0),
                   (real)0, (real)0};
    return m;
}
#else
/* dot of two 3-vectors as PoCL's float3 dot sums it (separate statements:
 * nothing contracted; dot_v is the same, lane by lane) */
inline real dot3s(real ax, real ay, real az, real bx, real by, real bz)
{
    real xx = ax * bx;
    real yy = ay * by;
    real zz = az * bz;
    return (xx + yy) + zz;
}

/* spec_pow for the model's points: in real, not double (SPEC_POW_WIDE):
 * (n - 1) u (1 + u)^n relative (u = 2^-24; under 9e-7 for 16), far below
 * what the model needs, at a fraction of the cost; spec_pow_m_v is the
 * same, lane by lane */
inline real spec_pow_m(real x, __constant real *L)
{
#ifdef SPEC_POW_N
    SPEC_POW_BODY(real, real, SPEC_POW_CAST, x)
#else
    return pow(x, L[L_SHININESS]);
#endif
}

/* Listing 6.1's inputs at footprint offset (di, dj) of triangle T with
 * barycentrics (b0, b1, b2) there: the eye position e (the affine map
 * continued), the interpolated normal n (not normalized) and l =
 * LightPosition - e, component by component; eye_point_b_v is the same,
 * lane by lane. */
typedef struct {
    real ex, ey, ez, nx, ny, nz, lx, ly, lz;
} eye_point;

inline eye_point eye_point_b(__global const real *T, real di, real dj, real b0, real b1,
                             real b2, __constant real *L)
{
    eye_point q;
    q.ex = T[T_E0] + di * T[T_EI] + dj * T[T_EJ];
    q.ey = T[T_E0 + 1] + di * T[T_EI + 1] + dj * T[T_EJ + 1];
    q.ez = T[T_E0 + 2] + di * T[T_EI + 2] + dj * T[T_EJ + 2];
    q.nx = b0 * T[T_EN] + b1 * T[T_EN + 3] + b2 * T[T_EN + 6];
    q.ny = b0 * T[T_EN + 1] + b1 * T[T_EN + 4] + b2 * T[T_EN + 7];
    q.nz = b0 * T[T_EN + 2] + b1 * T[T_EN + 5] + b2 * T[T_EN + 8];
    q.lx = L[L_LIGHT_POSITION] - q.ex;
    q.ly = L[L_LIGHT_POSITION + 1] - q.ey;
    q.lz = L[L_LIGHT_POSITION + 2] - q.ez;
    return q;
}

/* Listing 6.1's two parts at footprint offset (di, dj) of triangle T (its
 * affine maps continued, barycentrics unclamped, as the position): (raw,
 * spec), raw = dot(lightVec, tnorm) before its clamp at 0 and spec the
 * specular term (0 where raw is not positive).  The same function as
 * light_intensity's with the three normalizations folded into the dot
 * products (one reciprocal square root each, and no rescaling by the
 * largest component as safe_normalize's: that guards vectors whose squared
 * length leaves float's range, beyond 1.8e19, which unit normals' blends
 * and eye-space positions do not reach); the lit filters' light at the
 * model's points and at the centre.  light_parts_v is the same, lane by
 * lane. */
inline real2 light_parts_b(__global const real *T, real di, real dj, real b0, real b1, real b2,
                           __constant real *L)
{
    eye_point q0 = eye_point_b(T, di, dj, b0, b1, b2, L);
    real ex = q0.ex, ey = q0.ey, ez = q0.ez;
    real nx = q0.nx, ny = q0.ny, nz = q0.nz;
    real lx = q0.lx, ly = q0.ly, lz = q0.lz;
    real nn = dot3s(nx, ny, nz, nx, ny, nz);
    real ll = dot3s(lx, ly, lz, lx, ly, lz);
    real nl = dot3s(nx, ny, nz, lx, ly, lz);
    real rn = rsqrt(nn), rl = rsqrt(ll);
    real raw = nl * rn;
    raw = raw * rl;
    raw = nn > (real)0 && ll > (real)0 && isfinite(raw) ? raw : (real)0;
#ifdef NO_SPECULAR
    return (real2)(raw, (real)0);
#else
    /* reflect(-l, n) . v = 2 (n.l)(n.v) - l.v, v = -e, all normalized */
    real vv = dot3s(ex, ey, ez, ex, ey, ez);
    real nv = -dot3s(nx, ny, nz, ex, ey, ez);
    real lv = -dot3s(lx, ly, lz, ex, ey, ez);
    real rv = rsqrt(vv);
    real c1 = nv * rn;
    c1 = c1 * rv;
    real c2 = lv * rl;
    c2 = c2 * rv;
    real p = raw * c1;
    p = p + p;
    real rdv = p - c2;
    real spec = raw > (real)0 && rdv > (real)0 && vv > (real)0 ? spec_pow_m(rdv, L) : (real)0;
    return (real2)(raw, spec);
#endif
}

/* light_parts_b at (di, dj) with the affine map's barycentrics there */
inline real2 light_parts(__global const real *T, real di, real dj, __constant real *L)
{
    real3 b = tri_barycentrics(T, di, dj);
    return light_parts_b(T, di, dj, b.x, b.y, b.z, L);
}

/* LightIntensity from its parts */
inline real light_of_parts(real2 q, __constant real *L)
{
#ifdef NO_SPECULAR
    return fmax(q.x, (real)0);
#else
    real a = ((real)1 - L[L_SPECULAR]) * fmax(q.x, (real)0);
    real b = L[L_SPECULAR] * q.y;
    return a + b;
#endif
}

/* The model's mean over the footprint less I: (hs + ht) / 6 (Simpson's
 * rule: the mean of s^2 over the footprint is 1/12); for ssaa and adaptive
 * the mean over their AA_N x AA_N stratum centres, whose mean s^2 is
 * (1 - 1/AA_N^2) / 12, so that adaptive's one sample on a texel the
 * pattern is constant on gives ssaa's mean. */
#if AA_MODE == AA_ANALYTIC
#define LIGHT_MEAN_K ((real)(1.0 / 6.0))
#else
#define LIGHT_MEAN_K ((real)((1.0f - 1.0f / (float)(AA_N * AA_N)) / 6.0f))
#endif

/* The terminator: where the diffuse dot, affine over the footprint from
 * its values at the four edge midpoints (raw: s-, s+, t-, t+), changes
 * sign, max(dot, 0) has a kink that no quadratic follows.  Its mean there
 * is the ramp's, exact for the affine dot (poly_ramp_mean, kernels/poly.h);
 * delta is that mean less Simpson's of the clamped dot (the centre's from
 * light_parts), times DiffuseContribution; 0 elsewhere. */
inline int on_terminator(real4 raw)
{
    real d0 = (real)0.25 * ((raw.x + raw.y) + (raw.z + raw.w));
    real ds = raw.y - raw.x, dt = raw.w - raw.z;
    return fabs(d0) < (real)0.5 * (fabs(ds) + fabs(dt));
}

inline real terminator_delta(__global const real *T, real di, real dj, real4 raw,
                             __constant real *L)
{
    real d0 = (real)0.25 * ((raw.x + raw.y) + (raw.z + raw.w));
    real ds = raw.y - raw.x, dt = raw.w - raw.z;
    real dc = fmax(light_parts(T, di, dj, L).x, (real)0);
    real dm = (fmax(raw.x, (real)0) + fmax(raw.y, (real)0)) +
              (fmax(raw.z, (real)0) + fmax(raw.w, (real)0));
    real simpson = dc + (dm - (real)4 * dc) / (real)6;
#ifdef NO_SPECULAR
    real kd = (real)1;
#else
    real kd = (real)1 - L[L_SPECULAR];
#endif
    return kd * (poly_ramp_mean(d0, ds, dt) - simpson);
}

/* The texel light's model (Listing 6.1 per texel, smooth but for the
 * terminator) from its values at the footprint's four edge midpoints
 * (ls0, ls1 at s = -1/2, 1/2; lt0, lt1 at t = -1/2, 1/2; their raw dots
 * in raw): central differences gs = ls1 - ls0, gt = lt1 - lt0 and second
 * differences hs = ls1 + ls0 - 2I, ht = lt1 + lt0 - 2I (the quadratic
 * through those five values), x = (hs + ht) * LIGHT_MEAN_K + delta. */
inline lit_model model_of(real ls0, real ls1, real lt0, real lt1, real I, real delta)
{
    /* sums and differences only (nothing to contract: the vector path's bits) */
    real i2 = I + I;
    real ss = ls1 + ls0, tt = lt1 + lt0;
    real hs = ss - i2, ht = tt - i2;
    real h = hs + ht;
    real mean = h * LIGHT_MEAN_K;
    lit_model m = {(real4)(ls1 - ls0, lt1 - lt0, hs, ht), mean + delta, delta};
    return m;
}

/* The dark side: a footprint that faces away from the light all over.
 * g(s, t) = n . l, Listing 6.1's dot before its normalizations (n the
 * interpolated normal, l = LightPosition - position, both affine in the
 * footprint offset), is a quadratic on the footprint's square, below
 *     g0 + (|g_s| + |g_t|) / 2 + (|g_ss| + |g_tt| + |g_st|) / 4
 * there (g_s = ns.l0 - n0.es, g_ss = -ns.es, g_st = -(ns.et + nt.es); es,
 * et the position's steps per texel, ns, nt the normal's).  Where that
 * bound is under -DARK_MARGIN |n0| |l0|, the dot is negative over the whole
 * footprint: no diffuse term and no specular one (both need it positive),
 * so the light is 0 there and so are the box filter of albedo x light and
 * every term of the light model, exactly, with no evaluation of it.  The
 * margin, 1e-4 of the normalized dot, is far above the float rounding of
 * these few sums (~1e-6 of |n0| |l0|).  dark_lanes_v is the same, lane by
 * lane (the same operations: the same decisions). */
#define DARK_MARGIN ((real)1e-4)

/* (the part of dark_texel's bound that is the triangle's: its quarter of
 * |g_ss| + |g_tt| + |g_st|) and ns, nt */
inline real dark_curvature(__global const real *T, real3 *ns, real3 *nt)
{
    real3 n0 = tri_vec(T, T_EN), d1 = tri_vec(T, T_EN + 3) - n0, d2 = tri_vec(T, T_EN + 6) - n0;
    real3 a = T[T_B1 + 1] * d1, b = T[T_B2 + 1] * d2;
    *ns = a + b;
    a = T[T_B1 + 2] * d1;
    b = T[T_B2 + 2] * d2;
    *nt = a + b;
    real3 es = tri_vec(T, T_EI), et = tri_vec(T, T_EJ);
    real k_ss = dot3s((*ns).x, (*ns).y, (*ns).z, es.x, es.y, es.z);
    real k_tt = dot3s((*nt).x, (*nt).y, (*nt).z, et.x, et.y, et.z);
    real k_st = dot3s((*ns).x, (*ns).y, (*ns).z, et.x, et.y, et.z);
    k_st = k_st + dot3s((*nt).x, (*nt).y, (*nt).z, es.x, es.y, es.z);
    real k = fabs(k_ss) + fabs(k_tt);
    k = k + fabs(k_st);
    return (real)0.25 * k;
}

inline int dark_texel(__global const real *T, real di, real dj, __constant real *L)
{
    real3 ns, nt;
    real k = dark_curvature(T, &ns, &nt);
    real3 b = tri_barycentrics(T, di, dj);
    eye_point q = eye_point_b(T, di, dj, b.x, b.y, b.z, L);
    real nx = q.nx, ny = q.ny, nz = q.nz, lx = q.lx, ly = q.ly, lz = q.lz;
    real g0 = dot3s(nx, ny, nz, lx, ly, lz);
    real gs = dot3s(ns.x, ns.y, ns.z, lx, ly, lz);
    gs = gs - dot3s(nx, ny, nz, T[T_EI], T[T_EI + 1], T[T_EI + 2]);
    real gt = dot3s(nt.x, nt.y, nt.z, lx, ly, lz);
    gt = gt - dot3s(nx, ny, nz, T[T_EJ], T[T_EJ + 1], T[T_EJ + 2]);
    real g = fabs(gs) + fabs(gt);
    g = (real)0.5 * g;
    real hi = g0 + g;
    hi = hi + k;
    real nn = dot3s(nx, ny, nz, nx, ny, nz);
    real ll = dot3s(lx, ly, lz, lx, ly, lz);
    real m2 = DARK_MARGIN * DARK_MARGIN;
    real scale = nn * ll;
    real h2 = hi * hi;
    return hi < (real)0 && h2 > m2 * scale;
}

inline lit_model light_model(__global const real *T, real di, real dj, real I,
                             __constant real *L)
{
    /* (a dark footprint's centre light is 0: its dot is below -1e-4 there,
     * and the centre's own dot, computed apart, within rounding of it; so a
     * lit centre needs no test) */
    if (I == (real)0 && dark_texel(T, di, dj, L)) {
        lit_model zero = {(real4)(0, 0, 0, 0), (real)0, (real)0};
        return zero;
    }
    real2 s0 = light_parts(T, di - (real)0.5, dj, L), s1 = light_parts(T, di + (real)0.5, dj, L);
    real2 t0 = light_parts(T, di, dj - (real)0.5, L), t1 = light_parts(T, di, dj + (real)0.5, L);
    real4 raw = (real4)(s0.x, s1.x, t0.x, t1.x);
    real delta = on_terminator(raw) ? terminator_delta(T, di, dj, raw, L) : (real)0;
    return model_of(light_of_parts(s0, L), light_of_parts(s1, L), light_of_parts(t0, L),
                    light_of_parts(t1, L), I, delta);
}
#endif

#if AA_MODE != AA_ANALYTIC
/* supersample's weight, and the light terms of its AA_N x AA_N samples,
 * each lit by the light model at the sample (vertex light: the light
 * there; the samples are symmetric about the centre, so their mean light
 * is I, and I + x for texel light), the terminator's delta added to each. */
inline real supersample_lit(real3 mc, real3 qi, real3 qj, lit_model m, __constant real *P,
                            real2 *terms)
{
    real4 g = m.g;
    real sum = 0, sum_wl = 0;
    for (int l = 0; l < AA_N; ++l) {
        real t = ((real)l + (real)0.5) / (real)AA_N - (real)0.5;
        for (int k = 0; k < AA_N; ++k) {
            real s = ((real)k + (real)0.5) / (real)AA_N - (real)0.5;
            real w = pattern_point(mc + s * qi + t * qj, P);
            sum += w;
#if LIGHTING == LIGHTING_TEXEL
            real q = g.z * (s * s) + g.w * (t * t);
            sum_wl += w * ((g.x * s + g.y * t) + (real)2 * q);
#else
            sum_wl += w * (g.x * s + g.y * t);
#endif
        }
    }
    real n = (real)(AA_N * AA_N);
    real w = sum / n;
#if LIGHTING == LIGHTING_TEXEL
    *terms = (real2)(m.x, sum_wl / n + w * m.delta);
#else
    *terms = (real2)(0, sum_wl / n);
#endif
    return w;
}
#endif

/* The weight (and light terms) of a texel whose footprint may cross an
 * edge: texel_weight_crossing's, lit by the light model m (light_model). */
inline real texel_weight_lit(real3 mc, real3 qi, real3 qj, lit_model m, int gutter,
                             __constant real *P, real2 *terms)
{
    *terms = (real2)(0, 0);
#if AA_MODE == AA_ANALYTIC
    if (gutter)
        return pattern_analytic(mc, qi, qj, P);
    real4 g = m.g;
#if defined(PATTERN_ANALYTIC_MOMENT) || defined(PATTERN_MOMENT)
    /* the mean of weight * (light - I) over the footprint: the model's
     * terms times the first and second moments of the footprint's brick
     * part (exact), and w * delta; the weight from the same clipping where
     * the pattern has it (pattern_analytic_moment: one pass, not two) */
    real4 mo;
#ifdef PATTERN_ANALYTIC_MOMENT
    real w = pattern_analytic_moment(mc, qi, qj, P, &mo);
#else
    real w = pattern_analytic(mc, qi, qj, P);
    mo = pattern_moment(mc, qi, qj, P);
#endif
#if LIGHTING == LIGHTING_TEXEL
    real y1 = g.x * mo.x + g.y * mo.y;
    real y2 = g.z * mo.z + g.w * mo.w;
    real y = y1 + (real)2 * y2;
    *terms = (real2)(m.x, y + w * m.delta);
#else
    *terms = (real2)(0, g.x * mo.x + g.y * mo.y);
#endif
#else
    real w = pattern_analytic(mc, qi, qj, P);
#if LIGHTING == LIGHTING_TEXEL
    *terms = (real2)(m.x, w * m.x); /* no moments: the mean light only */
#endif
#endif
    return w;
#else
    if (gutter)
        return supersample(mc, qi, qj, P);
    return supersample_lit(mc, qi, qj, m, P, terms);
#endif
}

/* texel_weight, lit: the weight, and the light terms into *terms.  Texel
 * light's model is taken on every lit texel (its mean light is the
 * footprint's, whether the pattern crosses an edge there or not: no seam
 * between the two kinds); vertex light's only where it may cross. */
inline real lit_weight(real3 mc, real I, int gutter, __global const real *T, real di, real dj,
                       __constant real *L, __constant real *P, real2 *terms)
{
    real3 qi = tri_vec(T, T_PI), qj = tri_vec(T, T_PJ);
#if LIGHTING == LIGHTING_TEXEL
    lit_model m = {(real4)(0, 0, 0, 0), (real)0, (real)0};
    if (!gutter)
        m = light_model(T, di, dj, I, L);
#endif
#if AA_MODE != AA_SSAA
    if (!pattern_may_cross(mc, qi, qj, P)) {
        real w = pattern_point(mc, P);
#if LIGHTING == LIGHTING_TEXEL
        *terms = (real2)(m.x, w * m.x);
#else
        *terms = (real2)(0, 0);
#endif
        return w;
    }
#endif
#if LIGHTING == LIGHTING_VERTEX
    lit_model m = light_model(T, di, dj, I, L);
#endif
    return texel_weight_lit(mc, qi, qj, m, gutter, P, terms);
}

/* What the light terms add to a colour: albedo(0) * X + (albedo(1) -
 * albedo(0)) * Y (separate statements: nothing contracted, the vector
 * path's bits). */
inline real3 light_terms_colour(real2 terms, __constant real *P)
{
    real3 a0 = pattern_albedo((real)0, P);
    real3 d = pattern_albedo((real)1, P) - a0;
    real3 e0 = a0 * terms.x;
    real3 e1 = d * terms.y;
    return e0 + e1;
}
#endif

/* The texel's albedo: the weight form's colours of its filtered weight. */
inline real3 texel_albedo(real3 mc, __global const real *T, __constant real *P)
{
    return pattern_albedo(texel_weight(mc, T, P), P);
}
#else
/* The colour form (-DPATTERN_COLOUR: a pattern file's pattern_colour, the
 * colour at a point): the samples' colours averaged, as the weight form
 * averages weights.  AA_N x AA_N samples at the same stratum centres. */
#if AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE
inline real3 supersample_colour(real3 mc, real3 qi, real3 qj, __constant real *P)
{
    real3 sum = (real3)(0);
    for (int l = 0; l < AA_N; ++l) {
        real t = ((real)l + (real)0.5) / (real)AA_N - (real)0.5;
        for (int k = 0; k < AA_N; ++k) {
            real s = ((real)k + (real)0.5) / (real)AA_N - (real)0.5;
            sum += pattern_colour(mc + s * qi + t * qj, P);
        }
    }
    return sum / (real)(AA_N * AA_N);
}
#endif

inline real3 texel_albedo(real3 mc, __global const real *T, __constant real *P)
{
#if AA_MODE == AA_NONE
    return pattern_colour(mc, P);
#else
    real3 qi = tri_vec(T, T_PI), qj = tri_vec(T, T_PJ);
#if AA_MODE == AA_SSAA
    return supersample_colour(mc, qi, qj, P);
#elif AA_MODE == AA_ADAPTIVE
    return pattern_may_cross(mc, qi, qj, P) ? supersample_colour(mc, qi, qj, P)
                                            : pattern_colour(mc, P);
#else
#error "a colour-form pattern (pattern_colour) has --aa none, ssaa:N and adaptive:N"
#endif
#endif
}
#endif

/* Barycentrics, clamped to the triangle for everything but the pattern:
 * a no-op on covered texels, and a gutter texel then gets the light of the
 * nearest edge instead of an extrapolated (possibly negative) one. */
inline real3 clamped_barycentrics(__global const real *T, real di, real dj)
{
    real3 b = tri_barycentrics(T, di, dj);
    real b0 = b.x, b1 = b.y, b2 = b.z;
    b0 = fmax(b0, (real)0);
    b1 = fmax(b1, (real)0);
    b2 = fmax(b2, (real)0);
    real bsum = b0 + b1 + b2;
    return (real3)(b0 / bsum, b1 / bsum, b2 / bsum);
}

#ifdef LIT_FILTER
/* The lit filters' barycentrics at the centre: clamped for gutter texels
 * (clamped_barycentrics), and for a covered texel whose centre lies a
 * rounding off its triangle (the raster decides coverage on fixed-point
 * vertices) the unclamped ones, so that the light at the centre is the
 * same affine map's as over the rest of its footprint (light_parts). */
inline real3 lit_barycentrics(__global const real *T, real di, real dj, int gutter)
{
    real3 b = tri_barycentrics(T, di, dj);
    if (gutter || (b.x >= (real)0 && b.y >= (real)0 && b.z >= (real)0))
        return clamped_barycentrics(T, di, dj);
    return b;
}
#endif

/* Nothing to shade: zeros in every output (the host does not clear them)
 * but the coverage, 1 for a covered texel (an id past the triangles), so
 * the colour's A is ext > 0 everywhere and the host need not set it. */
inline void clear_texel(long texel, float coverage, __global float *color,
                        __global float *light, __global float *position,
                        __global float *normal)
{
#ifndef AOV_ONLY
    vstore4((float4)(0.0f, 0.0f, 0.0f, coverage), texel, color);
#endif
#ifdef OUT_LIGHT
    light[texel] = 0.0f;
#endif
#ifdef OUT_POSITION
    vstore3((float3)(0.0f, 0.0f, 0.0f), texel, position);
#endif
#ifdef OUT_NORMAL
    vstore3((float3)(0.0f, 0.0f, 0.0f), texel, normal);
#endif
}

/* One texel of the tile at (gx, gy): the whole variant, scalar. */
inline void shade_texel(int gx, int gy, __global const int *ext_id, const int image_h,
                        const int x0, const int r0, const int tile_w,
                        __global const real *tri, __global const int *anchor,
                        const int n_tris, __constant real *L, __constant real *P,
                        __global float *color, __global float *light,
                        __global float *position, __global float *normal)
{
    long texel = (long)gy * tile_w + gx;
    int id = ext_id[texel];
    int t = id == 0 ? 0 : (id > 0 ? id : -id) - 1;
    if (id == 0 || t >= n_tris) {
        clear_texel(texel, id > 0 ? 1.0f : 0.0f, color, light, position, normal);
        return;
    }
    __global const real *T = tri + (long)t * TRI_STRIDE;
    /* texel (i, j) relative to the triangle's anchor: small exact integers */
    int i = x0 + gx;
    int j = image_h - 1 - (r0 + gy);
    real di = (real)(i - anchor[2 * t]);
    real dj = (real)(j - anchor[2 * t + 1]);

#ifdef LIT_FILTER
    real3 b = lit_barycentrics(T, di, dj, id < 0);
#else
    real3 b = clamped_barycentrics(T, di, dj);
#endif
    real b0 = b.x, b1 = b.y, b2 = b.z;

#if LIGHTING == LIGHTING_VERTEX
    real intensity = b0 * T[T_VI] + b1 * T[T_VI + 1] + b2 * T[T_VI + 2];
#elif LIGHTING == LIGHTING_TEXEL && defined(LIT_FILTER)
    /* the lit filters take the centre's light by the model's formula too
     * (light_parts: the same function, fewer operations, its value within
     * float rounding of light_intensity's) */
    real intensity = light_of_parts(light_parts_b(T, di, dj, b0, b1, b2, L), L);
#elif LIGHTING == LIGHTING_TEXEL
    real3 ec = tri_vec(T, T_E0) + di * tri_vec(T, T_EI) + dj * tri_vec(T, T_EJ);
    real3 en = b0 * tri_vec(T, T_EN) + b1 * tri_vec(T, T_EN + 3) + b2 * tri_vec(T, T_EN + 6);
    real intensity = light_intensity(ec, en, L);
#else
    real intensity = (real)1;
#endif
#ifndef AOV_ONLY
    float coverage = id > 0 ? 1.0f : 0.0f;
    /* pattern coordinates (what the pattern reads) at the texel centre */
    real3 pc = tri_vec(T, T_P0) + di * tri_vec(T, T_PI) + dj * tri_vec(T, T_PJ);
#ifdef LIT_FILTER
    real2 terms;
    real weight = lit_weight(pc, intensity, id < 0, T, di, dj, L, P, &terms);
    real3 albedo = pattern_albedo(weight, P);
#else
    real3 albedo = texel_albedo(pc, T, P);
#endif
    real3 c = albedo * intensity;
#ifdef LIT_FILTER
    c = c + light_terms_colour(terms, P);
#endif
    vstore4((float4)((float)c.x, (float)c.y, (float)c.z, coverage), texel, color);
#endif

#ifdef OUT_LIGHT
    light[texel] = (float)intensity;
#endif
#ifdef OUT_POSITION
    real3 mc = tri_vec(T, T_Q0) + di * tri_vec(T, T_QI) + dj * tri_vec(T, T_QJ);
    real3 pos = mc + tri_vec(T, T_ORIGIN);
    vstore3((float3)((float)pos.x, (float)pos.y, (float)pos.z), texel, position);
#endif
#ifdef OUT_NORMAL
#ifdef LIT_FILTER
    b = clamped_barycentrics(T, di, dj); /* the normal output's, in every mode */
    b0 = b.x;
    b1 = b.y;
    b2 = b.z;
#endif
    real3 mn = safe_normalize(b0 * tri_vec(T, T_MN) + b1 * tri_vec(T, T_MN + 3) +
                              b2 * tri_vec(T, T_MN + 6));
    vstore3((float3)((float)mn.x, (float)mn.y, (float)mn.z), texel, normal);
#endif
}

/* ------------------------------------------------------------------------
 * The vector path: SHADE_W consecutive texels of a row at once, in real
 * vectors.  PoCL does not vectorize this kernel across work-items (the
 * per-texel triangle gathers and the AA branches defeat it), so a
 * work-item takes a run of texels itself; when the run lies on one
 * triangle (most runs do) its record is loaded once and every per-texel
 * value is a vector of the same operations, lane by lane, as shade_texel
 * does: the same bits.  A run that meets several triangles takes one pass
 * per triangle, each keeping its own lanes.  The pattern opts in with
 * PATTERN_POINT_V (its pattern_point_v); only runs cut by a tile's edge go
 * through shade_texel.
 * ---------------------------------------------------------------------- */
#if SHADE_W > 1
#if defined(BAKER_FP64) || defined(OUT_LIGHT) || defined(OUT_POSITION) || \
    defined(OUT_NORMAL) || !defined(PATTERN_POINT_V) || defined(PATTERN_COLOUR)
#error "SHADE_W > 1: float, colour only, a pattern with pattern_point_v (shade_defines)"
#endif

/* The inline builtins (the vector path's above, baker.h's scalar ones, the
 * mix_v) against the library's, for their test
 * (tests/test_shade.py): a, b (n,) float, n a multiple of SHADE_W; out
 * (BUILTIN_CHECKS, n) int, ours xor the library's bits (0: the same). */
#define BUILTIN_CHECKS 15
__kernel void builtins_check(__global const float *a, __global const float *b, const int n,
                             __global int *out)
{
    int k = get_global_id(0);
    if ((k + 1) * SHADE_W > n)
        return;
    realv x = BAKER_XCAT(vload, SHADE_W)(k, a), y = BAKER_XCAT(vload, SHADE_W)(k, b);
    intv m = BAKER_XCAT(as_int, SHADE_W)(y);
#define AS_I(v) BAKER_XCAT(as_int, SHADE_W)(v)
    intv d[BUILTIN_CHECKS] = {
        AS_I(vmax(x, y)) ^ AS_I(fmax(x, y)), AS_I(vmin(x, y)) ^ AS_I(fmin(x, y)),
        AS_I(vabs(x)) ^ AS_I(fabs(x)), vfinite(x) ^ isfinite(x),
        AS_I(vfloor(x)) ^ AS_I(floor(x)), AS_I(vrsqrt(x)) ^ AS_I(rsqrt(x)),
        AS_I(VSEL(x, y, m)) ^ AS_I(select(x, y, m)),
        AS_I(mix_v(x, y, (realv)0.3f)) ^ AS_I(mix(x, y, (realv)0.3f)),
        (intv)(vany(m) ^ any(m)),
    };
    for (int l = 0; l < SHADE_W; ++l) {
        float p = x[l], q = y[l];
        d[9][l] = as_int(fmin1(p, q)) ^ as_int(fmin(p, q));
        d[10][l] = as_int(fmax1(p, q)) ^ as_int(fmax(p, q));
        d[11][l] = as_int(fabs1(p)) ^ as_int(fabs(p));
        d[12][l] = as_int(floor1(p)) ^ as_int(floor(p));
        d[13][l] = as_int(clamp1(p, q, (float)0.5f)) ^ as_int(clamp(p, q, (float)0.5f));
        d[14][l] = as_int(fract1(p)) ^ as_int(fmin(p - floor(p), (float)FRACT_MAX));
    }
#undef AS_I
    for (int c = 0; c < BUILTIN_CHECKS; ++c)
        BAKER_XCAT(vstore, SHADE_W)(d[c], k, out + (long)c * n);
}

/* Component c of T[o0..] + di * T[oi..] + dj * T[oj..]: an affine map of
 * the record, in tri_vec's arithmetic.  ((realv)(T)[..] would parse as a
 * vector literal of the pointer.) */
#define TRI_AFFINE_V(T, o0, oi, oj, c, di, dj) \
    ((realv)((T)[(o0) + (c)]) + (di) * (T)[(oi) + (c)] + (dj) * (T)[(oj) + (c)])

/* The first lane still to shade: its triangle + 1 (a = |ext id|). */
inline int first_todo(intv a, intv todo)
{
    for (int k = 0; k < SHADE_W; ++k)
        if (todo[k])
            return a[k];
    return 0;
}

/* safe_normalize (kernels/baker.h) of the lanes' vectors (x, y, z), in
 * place: its tests as selects; dot's sums as PoCL's dot does them (no fma:
 * separate statements, so nothing is contracted). */
inline void safe_normalize_v(realv *x, realv *y, realv *z)
{
    realv big = vmax(vmax(vabs(*x), vabs(*y)), vabs(*z));
    intv zero = !(big > (realv)0) || !vfinite(big);
    realv vx = *x / big, vy = *y / big, vz = *z / big;
    realv xx = vx * vx;
    realv yy = vy * vy;
    realv zz = vz * vz;
    realv len2 = (xx + yy) + zz;
    zero = zero || !(len2 >= (realv)1) || !vfinite(len2);
    realv s = vrsqrt(len2);
    *x = VSEL(vx * s, (realv)0, zero);
    *y = VSEL(vy * s, (realv)0, zero);
    *z = VSEL(vz * s, (realv)0, zero);
}

/* dot() of two lanes' vectors, as PoCL's float3 dot sums it */
inline realv dot_v(realv ax, realv ay, realv az, realv bx, realv by, realv bz)
{
    realv xx = ax * bx;
    realv yy = ay * by;
    realv zz = az * bz;
    return (xx + yy) + zz;
}

/* spec_pow (kernels/baker.h) of the lanes: the same operations */
inline realv spec_pow_v(realv x, __constant real *L)
{
#if defined(SPEC_POW_N) && defined(SPEC_POW_WIDE)
    SPEC_POW_BODY(BAKER_XCAT(float, SHADE_W), BAKER_XCAT(double, SHADE_W), CONVERT_V, x)
#elif defined(SPEC_POW_N)
    SPEC_POW_BODY(realv, realv, SPEC_POW_CAST, x)
#else
    return pow(x, (realv)L[L_SHININESS]);
#endif
}

/* light_intensity (Listing 6.1, kernels/baker.h) of the lanes, with its
 * branch as a select: the same operations per lane. */
inline realv light_intensity_v(realv ex, realv ey, realv ez, realv nx, realv ny, realv nz,
                               __constant real *L)
{
    safe_normalize_v(&nx, &ny, &nz);
    realv lx = (realv)L[L_LIGHT_POSITION] - ex;
    realv ly = (realv)L[L_LIGHT_POSITION + 1] - ey;
    realv lz = (realv)L[L_LIGHT_POSITION + 2] - ez;
    safe_normalize_v(&lx, &ly, &lz);
    realv diffuse = vmax(dot_v(lx, ly, lz, nx, ny, nz), (realv)0);
#ifdef NO_SPECULAR
    return diffuse;
#else
    /* reflect3(-light_vec, tnorm): i - 2 dot(n, i) n */
    realv ix = -lx, iy = -ly, iz = -lz;
    realv d = dot_v(nx, ny, nz, ix, iy, iz);
    realv rx = ix - (real)2 * d * nx;
    realv ry = iy - (real)2 * d * ny;
    realv rz = iz - (real)2 * d * nz;
    realv vx = -ex, vy = -ey, vz = -ez;
    safe_normalize_v(&vx, &vy, &vz);
    realv spec = vmax(dot_v(rx, ry, rz, vx, vy, vz), (realv)0);
    spec = VSEL((realv)0, spec_pow_v(spec, L), diffuse > (realv)0 && spec > (realv)0);
    return ((real)1 - L[L_SPECULAR]) * diffuse + L[L_SPECULAR] * spec;
#endif
}

#if defined(LIT_FILTER) && LIGHTING == LIGHTING_TEXEL
inline realv spec_pow_m_v(realv x, __constant real *L)
{
#ifdef SPEC_POW_N
    SPEC_POW_BODY(realv, realv, SPEC_POW_CAST, x)
#else
    return pow(x, (realv)L[L_SHININESS]);
#endif
}

/* light_parts of the lanes: the same operations per lane */
typedef struct {
    realv raw, spec;
} parts_v;

/* eye_point_b of the lanes */
typedef struct {
    realv ex, ey, ez, nx, ny, nz, lx, ly, lz;
} eye_point_v;

inline eye_point_v eye_point_b_v(__global const real *T, realv di, realv dj, realv b0,
                                 realv b1, realv b2, __constant real *L)
{
    eye_point_v q;
    q.ex = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 0, di, dj);
    q.ey = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 1, di, dj);
    q.ez = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 2, di, dj);
    q.nx = b0 * T[T_EN] + b1 * T[T_EN + 3] + b2 * T[T_EN + 6];
    q.ny = b0 * T[T_EN + 1] + b1 * T[T_EN + 4] + b2 * T[T_EN + 7];
    q.nz = b0 * T[T_EN + 2] + b1 * T[T_EN + 5] + b2 * T[T_EN + 8];
    q.lx = (realv)L[L_LIGHT_POSITION] - q.ex;
    q.ly = (realv)L[L_LIGHT_POSITION + 1] - q.ey;
    q.lz = (realv)L[L_LIGHT_POSITION + 2] - q.ez;
    return q;
}

/* tri_barycentrics of the lanes */
inline void tri_barycentrics_v(__global const real *T, realv di, realv dj, realv *b0, realv *b1,
                               realv *b2)
{
    *b1 = TRI_AFFINE_V(T, T_B1, T_B1 + 1, T_B1 + 2, 0, di, dj);
    *b2 = TRI_AFFINE_V(T, T_B2, T_B2 + 1, T_B2 + 2, 0, di, dj);
    *b0 = (realv)1 - *b1 - *b2;
}

inline parts_v light_parts_b_v(__global const real *T, realv di, realv dj, realv b0, realv b1,
                               realv b2, __constant real *L)
{
    eye_point_v q0 = eye_point_b_v(T, di, dj, b0, b1, b2, L);
    realv ex = q0.ex, ey = q0.ey, ez = q0.ez;
    realv nx = q0.nx, ny = q0.ny, nz = q0.nz;
    realv lx = q0.lx, ly = q0.ly, lz = q0.lz;
    realv nn = dot_v(nx, ny, nz, nx, ny, nz);
    realv ll = dot_v(lx, ly, lz, lx, ly, lz);
    realv nl = dot_v(nx, ny, nz, lx, ly, lz);
    realv rn = vrsqrt(nn), rl = vrsqrt(ll);
    realv raw = nl * rn;
    raw = raw * rl;
    parts_v q;
    q.raw = VSEL((realv)0, raw, nn > (realv)0 && ll > (realv)0 && vfinite(raw));
#ifdef NO_SPECULAR
    q.spec = (realv)0;
#else
    realv vv = dot_v(ex, ey, ez, ex, ey, ez);
    realv nv = -dot_v(nx, ny, nz, ex, ey, ez);
    realv lv = -dot_v(lx, ly, lz, ex, ey, ez);
    realv rv = vrsqrt(vv);
    realv c1 = nv * rn;
    c1 = c1 * rv;
    realv c2 = lv * rl;
    c2 = c2 * rv;
    realv p = q.raw * c1;
    p = p + p;
    realv rdv = p - c2;
    q.spec = VSEL((realv)0, spec_pow_m_v(rdv, L),
                  q.raw > (realv)0 && rdv > (realv)0 && vv > (realv)0);
#endif
    return q;
}

inline parts_v light_parts_v(__global const real *T, realv di, realv dj, __constant real *L)
{
    realv b0, b1, b2;
    tri_barycentrics_v(T, di, dj, &b0, &b1, &b2);
    return light_parts_b_v(T, di, dj, b0, b1, b2, L);
}

inline realv light_of_parts_v(parts_v q, __constant real *L)
{
#ifdef NO_SPECULAR
    return vmax(q.raw, (realv)0);
#else
    realv a = ((real)1 - L[L_SPECULAR]) * vmax(q.raw, (realv)0);
    realv b = L[L_SPECULAR] * q.spec;
    return a + b;
#endif
}
#endif

/* Light of the run's lanes on triangle T (offsets di, dj; the values of
 * lanes not on T are discarded by the caller). */
inline realv run_light(__global const real *T, realv di, realv dj, intv gutter,
                       __constant real *L)
{
#if LIGHTING == LIGHTING_NONE
    return (realv)1;
#else
    realv b1 = TRI_AFFINE_V(T, T_B1, T_B1 + 1, T_B1 + 2, 0, di, dj);
    realv b2 = TRI_AFFINE_V(T, T_B2, T_B2 + 1, T_B2 + 2, 0, di, dj);
    realv b0 = (realv)1 - b1 - b2;
#ifdef LIT_FILTER
    /* lit_barycentrics: a covered lane off its triangle keeps them unclamped */
    intv off = ~gutter & ((b0 < (realv)0) | (b1 < (realv)0) | (b2 < (realv)0));
    realv u0 = b0, u1 = b1, u2 = b2;
#endif
    b0 = vmax(b0, (realv)0);
    b1 = vmax(b1, (realv)0);
    b2 = vmax(b2, (realv)0);
    realv bsum = b0 + b1 + b2;
    b0 = b0 / bsum;
    b1 = b1 / bsum;
    b2 = b2 / bsum;
#ifdef LIT_FILTER
    b0 = VSEL(b0, u0, off);
    b1 = VSEL(b1, u1, off);
    b2 = VSEL(b2, u2, off);
#endif
#if LIGHTING == LIGHTING_VERTEX
    return b0 * T[T_VI] + b1 * T[T_VI + 1] + b2 * T[T_VI + 2];
#elif defined(LIT_FILTER)
    return light_of_parts_v(light_parts_b_v(T, di, dj, b0, b1, b2, L), L); /* shade_texel's */
#else
    realv ex = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 0, di, dj);
    realv ey = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 1, di, dj);
    realv ez = TRI_AFFINE_V(T, T_E0, T_EI, T_EJ, 2, di, dj);
    realv nx = b0 * T[T_EN] + b1 * T[T_EN + 3] + b2 * T[T_EN + 6];
    realv ny = b0 * T[T_EN + 1] + b1 * T[T_EN + 4] + b2 * T[T_EN + 7];
    realv nz = b0 * T[T_EN + 2] + b1 * T[T_EN + 5] + b2 * T[T_EN + 8];
    return light_intensity_v(ex, ey, ez, nx, ny, nz, L);
#endif
#endif
}

#if defined(LIT_FILTER) && LIGHTING == LIGHTING_TEXEL
/* light_model (texel light) of the lanes; gutter lanes' x and delta 0:
 * four vector evaluations a run.  (A lane's s- midpoint is the previous
 * lane's s+ one, but shifting those in beside a one-texel evaluation for
 * lane 0 took longer than a fourth vector: the one-texel code calls the
 * kernel library.)  The terminator's lanes (few) by terminator_delta,
 * scalar. */
typedef struct {
    realv gs, gt, hs, ht, x, delta;
    intv dark; /* dark_texel's lanes: light 0 over the footprint, every term 0 */
} light_model_v;

/* dark_texel of the lanes */
inline intv dark_lanes_v(__global const real *T, realv di, realv dj, __constant real *L)
{
    real3 ns, nt;
    real k = dark_curvature(T, &ns, &nt);
    realv b0, b1, b2;
    tri_barycentrics_v(T, di, dj, &b0, &b1, &b2);
    eye_point_v q = eye_point_b_v(T, di, dj, b0, b1, b2, L);
    realv nx = q.nx, ny = q.ny, nz = q.nz, lx = q.lx, ly = q.ly, lz = q.lz;
    realv g0 = dot_v(nx, ny, nz, lx, ly, lz);
    realv gs = dot_v((realv)ns.x, (realv)ns.y, (realv)ns.z, lx, ly, lz);
    gs = gs - dot_v(nx, ny, nz, (realv)T[T_EI], (realv)T[T_EI + 1], (realv)T[T_EI + 2]);
    realv gt = dot_v((realv)nt.x, (realv)nt.y, (realv)nt.z, lx, ly, lz);
    gt = gt - dot_v(nx, ny, nz, (realv)T[T_EJ], (realv)T[T_EJ + 1], (realv)T[T_EJ + 2]);
    realv g = vabs(gs) + vabs(gt);
    g = (realv)0.5 * g;
    realv hi = g0 + g;
    hi = hi + k;
    realv nn = dot_v(nx, ny, nz, nx, ny, nz);
    realv ll = dot_v(lx, ly, lz, lx, ly, lz);
    real m2 = DARK_MARGIN * DARK_MARGIN;
    realv scale = nn * ll;
    realv h2 = hi * hi;
    return hi < (realv)0 && h2 > m2 * scale;
}

inline light_model_v run_light_model(__global const real *T, realv di, realv dj, realv I,
                                     intv gutter, intv on, __constant real *L)
{
    light_model_v m;
    /* the dark side's lanes take 0 (dark_texel); a run all dark or gutter,
     * common on the far side of an object, evaluates nothing */
    intv maybe = on & ~gutter & (I == (realv)0); /* dark ones are (light_model) */
    m.dark = vany(maybe) ? dark_lanes_v(T, di, dj, L) & maybe : (intv)0;
    if (!vany(on & ~gutter & ~m.dark)) {
        m.gs = m.gt = m.hs = m.ht = m.x = m.delta = (realv)0;
        return m;
    }
    parts_v s0 = light_parts_v(T, di - (realv)0.5, dj, L);
    parts_v s1 = light_parts_v(T, di + (realv)0.5, dj, L);
    parts_v t0 = light_parts_v(T, di, dj - (realv)0.5, L);
    parts_v t1 = light_parts_v(T, di, dj + (realv)0.5, L);
    realv ls0 = light_of_parts_v(s0, L), ls1 = light_of_parts_v(s1, L);
    realv lt0 = light_of_parts_v(t0, L), lt1 = light_of_parts_v(t1, L);
    /* model_of, lane by lane */
    realv i2 = I + I;
    realv ss = ls1 + ls0, tt = lt1 + lt0;
    m.gs = ls1 - ls0;
    m.gt = lt1 - lt0;
    m.hs = ss - i2;
    m.ht = tt - i2;
    realv h = m.hs + m.ht;
    realv mean = h * LIGHT_MEAN_K;
    /* on_terminator, lane by lane */
    realv d0 = (realv)0.25 * ((s0.raw + s1.raw) + (t0.raw + t1.raw));
    realv ds = s1.raw - s0.raw, dt = t1.raw - t0.raw;
    intv term = (vabs(d0) < (realv)0.5 * (vabs(ds) + vabs(dt))) & on & ~gutter & ~m.dark;
    m.delta = (realv)0;
    if (vany(term)) {
        for (int k = 0; k < SHADE_W; ++k)
            if (term[k])
                m.delta[k] = terminator_delta(
                    T, di[k], dj[k], (real4)(s0.raw[k], s1.raw[k], t0.raw[k], t1.raw[k]), L);
    }
    m.x = VSEL(mean + m.delta, (realv)0, gutter | m.dark);
    m.gs = VSEL(m.gs, (realv)0, m.dark);
    m.gt = VSEL(m.gt, (realv)0, m.dark);
    m.hs = VSEL(m.hs, (realv)0, m.dark);
    m.ht = VSEL(m.ht, (realv)0, m.dark);
    return m;
}
#endif

/* The pattern weight of the run's lanes on triangle T by the build's
 * AA_MODE: the point sample as vectors; the lanes of `on` whose footprint
 * may cross an edge then get texel_weight's integral, scalar.  Lit (texel
 * light), the light terms of every lane first: those of a footprint the
 * pattern is constant on (lit_weight's), from the lanes' light model. */
inline realv run_weight(__global const real *T, realv pcx, realv pcy, realv pcz, intv on,
                        realv di, realv dj, realv intensity, intv gutter, __constant real *L,
                        __constant real *P, realv *tx, realv *ty, int *lit)
{
    realv w = pattern_point_v(pcx, pcy, pcz, P);
#if defined(LIT_FILTER) && LIGHTING == LIGHTING_TEXEL
    light_model_v lm = run_light_model(T, di, dj, intensity, gutter, on, L);
    *tx = lm.x;
    *ty = w * lm.x;
    *lit = 1;
    /* a dark lane's colour is 0 whatever its weight (its light is 0 over
     * the footprint, I included): no integral for it */
    on &= ~lm.dark;
#endif
#if AA_MODE == AA_ANALYTIC || AA_MODE == AA_ADAPTIVE
    real3 qi = tri_vec(T, T_PI), qj = tri_vec(T, T_PJ);
#ifdef PATTERN_MAY_CROSS_V
    on &= pattern_may_cross_v(pcx, pcy, qi, qj, P);
    if (!vany(on))
        return w; /* the common case: the pattern is constant on every lane */
#endif
    for (int k = 0; k < SHADE_W; ++k) {
        real3 mc = (real3)(pcx[k], pcy[k], pcz[k]);
#ifdef PATTERN_MAY_CROSS_V
        /* pattern_may_cross_v is pattern_may_cross lane by lane: texel_weight
         * would test these lanes again */
        int crossing = on[k];
#else
        int crossing = on[k] && pattern_may_cross(mc, qi, qj, P);
#endif
        if (!crossing)
            continue;
#ifdef LIT_FILTER
        real2 terms;
#if LIGHTING == LIGHTING_TEXEL
        lit_model m = {gutter[k] ? (real4)(0, 0, 0, 0)
                                 : (real4)(lm.gs[k], lm.gt[k], lm.hs[k], lm.ht[k]),
                       lm.x[k], lm.delta[k]};
#else
        lit_model m = light_model(T, di[k], dj[k], intensity[k], L);
#endif
        w[k] = texel_weight_lit(mc, qi, qj, m, gutter[k], P, &terms);
        (*tx)[k] = terms.x;
        (*ty)[k] = terms.y;
        *lit = 1;
#else
        w[k] = texel_weight_crossing(mc, qi, qj, P);
#endif
    }
#elif AA_MODE != AA_NONE
#error "the vector path has AA none, analytic and adaptive only (shade_defines)"
#endif
    return w;
}

/* The colour of the run's lanes of `on`, all on triangle t, into r, g, b
 * (the other lanes keep theirs): shade_texel's arithmetic, as vectors. */
inline void run_triangle(int t, int i, int j, intv on, intv gutter, __global const real *tri,
                         __global const int *anchor, __constant real *L,
                         __constant real *P, floatv *r, floatv *g, floatv *b)
{
    __global const real *T = tri + (long)t * TRI_STRIDE;
    /* texel (i + lane, j) relative to the anchor: small exact integers */
    realv di = CONVERT_REALV(LANE_INDEX + (intv)(i - anchor[2 * t]));
    realv dj = (realv)(real)(j - anchor[2 * t + 1]);
    realv pcx = TRI_AFFINE_V(T, T_P0, T_PI, T_PJ, 0, di, dj);
    realv pcy = TRI_AFFINE_V(T, T_P0, T_PI, T_PJ, 1, di, dj);
    realv pcz = TRI_AFFINE_V(T, T_P0, T_PI, T_PJ, 2, di, dj);
    realv intensity = run_light(T, di, dj, gutter, L);
    realv tx = (realv)0, ty = (realv)0;
    int lit = 0;
    realv w = run_weight(T, pcx, pcy, pcz, on, di, dj, intensity, gutter, L, P, &tx, &ty, &lit);
    realv cr = PATTERN_ALBEDO_V(w, P, 0) * intensity;
    realv cg = PATTERN_ALBEDO_V(w, P, 1) * intensity;
    realv cb = PATTERN_ALBEDO_V(w, P, 2) * intensity;
#ifdef LIT_FILTER
    if (lit) {
        /* light_terms_colour, lane by lane (the other lanes add 0) */
        real3 a0 = pattern_albedo((real)0, P);
        real3 d = pattern_albedo((real)1, P) - a0;
        realv e0 = a0.x * tx, e1 = d.x * ty;
        realv e = e0 + e1;
        cr = cr + e;
        e0 = a0.y * tx;
        e1 = d.y * ty;
        e = e0 + e1;
        cg = cg + e;
        e0 = a0.z * tx;
        e1 = d.z * ty;
        e = e0 + e1;
        cb = cb + e;
    }
#endif
    *r = VSEL(*r, CONVERT_FLOATV(cr), on);
    *g = VSEL(*g, CONVERT_FLOATV(cg), on);
    *b = VSEL(*b, CONVERT_FLOATV(cb), on);
}

/* The run's RGBA texels, interleaved, at out (16-byte aligned: float4
 * texels).  For 8 lanes a 4 x 8 transpose in registers and four 32-byte
 * stores; else one float4 store a texel (vstore4 was a call). */
inline void store_rgba(floatv r, floatv g, floatv b, floatv a, __global float *out)
{
#if SHADE_W == 8 && defined(BAKER_CLANG_BUILTINS)
    typedef float8 float8_a16 __attribute__((aligned(16)));
    __global float8_a16 *o = (__global float8_a16 *)out;
    float8 rg0 = __builtin_shufflevector(r, g, 0, 8, 1, 9, 2, 10, 3, 11);
    float8 rg1 = __builtin_shufflevector(r, g, 4, 12, 5, 13, 6, 14, 7, 15);
    float8 ba0 = __builtin_shufflevector(b, a, 0, 8, 1, 9, 2, 10, 3, 11);
    float8 ba1 = __builtin_shufflevector(b, a, 4, 12, 5, 13, 6, 14, 7, 15);
    o[0] = __builtin_shufflevector(rg0, ba0, 0, 1, 8, 9, 2, 3, 10, 11);
    o[1] = __builtin_shufflevector(rg0, ba0, 4, 5, 12, 13, 6, 7, 14, 15);
    o[2] = __builtin_shufflevector(rg1, ba1, 0, 1, 8, 9, 2, 3, 10, 11);
    o[3] = __builtin_shufflevector(rg1, ba1, 4, 5, 12, 13, 6, 7, 14, 15);
#else
    __global float4 *o = (__global float4 *)out;
    for (int k = 0; k < SHADE_W; ++k)
        o[k] = (float4)(r[k], g[k], b[k], a[k]);
#endif
}

/* Shade the run of SHADE_W texels from (gx, gy): one vector pass per
 * triangle the run meets (most runs: one, or none), zeros where nothing is
 * shaded; 0 (nothing written) for a run cut by the tile's edge. */
inline int shade_run(int gx, int gy, __global const int *ext_id, const int image_h,
                     const int x0, const int r0, const int tile_w,
                     __global const real *tri, __global const int *anchor,
                     const int n_tris, __constant real *L, __constant real *P,
                     __global float *color)
{
    if (gx + SHADE_W > tile_w)
        return 0;
    long texel = (long)gy * tile_w + gx;
    intv id = LOAD_INTV(ext_id + texel);
    intv a = VSEL(-id, id, id > (intv)0);
    intv todo = a > (intv)0 && a <= (intv)n_tris;
    int j = image_h - 1 - (r0 + gy);
    floatv r = (floatv)0.0f, g = (floatv)0.0f, b = (floatv)0.0f;
    while (vany(todo)) {
        int t = first_todo(a, todo);
        intv on = todo & (a == (intv)t);
        run_triangle(t - 1, x0 + gx, j, on, id < (intv)0, tri, anchor, L, P, &r, &g, &b);
        todo &= ~on;
    }
    floatv cover = VSEL((floatv)0.0f, (floatv)1.0f, id > (intv)0);
    store_rgba(r, g, b, cover, color + 4 * texel);
    return 1;
}
#endif

/* One work-item per SHADE_W consecutive texels of a tile row (-DSHADE_W,
 * 1: one texel, no vector path).
 *
 * ext_id:   (tile_h, tile_w) int32; > 0 covered by triangle ext_id - 1,
 *           < 0 gutter texel continuing triangle -ext_id - 1's plane,
 *           0 = nothing to shade (left for the push-pull fill).
 *           Every output texel is written: zeros where nothing is shaded.
 * tri:      (F, TRI_STRIDE) real, layout in baker/abi.py; anchor: (F, 2)
 *           int32 texel (i, j) that the per-triangle affine maps are relative to.
 * L:        (L_COUNT,) real lighting vector; P: (P_COUNT,) the pattern's.
 * color:    (tile_h, tile_w, 4) float32 display-referred RGB, A = coverage
 *           (ext_id > 0).
 * light:    (tile_h, tile_w) float32 LightIntensity      [OUT_LIGHT]
 * position: (tile_h, tile_w, 3) float32 modeling position [OUT_POSITION]
 * normal:   (tile_h, tile_w, 3) float32 modeling normal   [OUT_NORMAL]
 */
__kernel void shade(__global const int *ext_id,
                    const int image_h,
                    const int x0, const int r0,
                    const int tile_w, const int tile_h,
                    __global const real *tri,
                    __global const int *anchor,
                    const int n_tris,
                    __constant real *L,
                    __constant real *P,
                    __global float *color,
                    __global float *light,
                    __global float *position,
                    __global float *normal)
{
    int gx = get_global_id(0) * SHADE_W;
    int gy = get_global_id(1);
    if (gx >= tile_w || gy >= tile_h)
        return;
#if SHADE_W > 1
    if (shade_run(gx, gy, ext_id, image_h, x0, r0, tile_w, tri, anchor, n_tris, L, P, color))
        return;
#endif
    for (int k = 0; k < SHADE_W && gx + k < tile_w; ++k)
        shade_texel(gx + k, gy, ext_id, image_h, x0, r0, tile_w, tri, anchor, n_tris, L, P,
                    color, light, position, normal);
}
