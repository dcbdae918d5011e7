/* The lit shader of OpenGL Shading Language chapter 6, evaluated in UV
 * space, over a pattern.  Variants are chosen at build time (baker/shade.py
 * shade_defines; baker/device.py builds them):
 *
 *   -DPATTERN_SOURCE=F the pattern's kernels/ file (brick.cl: the book's
 *                      Listing 6.2), with its vector offsets -DP_<NAME>; it
 *                      provides the pattern contract (baker/patterns/__init__.py)
 *   -DLIGHTING=code    none | vertex (Listing 6.1 at the vertices,
 *                      interpolated) | texel (per-texel position & normal)
 *   -DNO_SPECULAR      SpecularContribution == 0: no specular code at all
 *   -DOUT_LIGHT / -DOUT_POSITION / -DOUT_NORMAL   extra outputs
 *   -DBAKER_FP64       everything in double
 *   -DAA_MODE=code     antialiasing of the pattern over the texel's
 *                      footprint: none | smooth | analytic | ssaa (AA_N x AA_N
 *                      samples) | adaptive (AA_N x AA_N samples only where the
 *                      pattern may change, else one)
 *   -DAA_N=N           samples per axis (ssaa, adaptive)
 *
 * The mode codes (LIGHTING_*, AA_*) and the triangle record layout come from
 * baker/abi.py, the lighting vector's offsets (L_*) from baker/params.py.
 * Light is evaluated once, at the texel centre, and multiplies the filtered
 * albedo (see docs/accuracy.md for what that means for the filter).
 *
 * NumPy twin: baker/reference.py (shade_reference, vertex_light_reference).
 */
#include "baker.h"

#if !defined(LIGHTING) || !defined(AA_MODE) || !defined(PATTERN_SOURCE)
#error "build with baker/shade.py shade_defines (LIGHTING, AA_MODE, PATTERN_SOURCE)"
#endif
#if (AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE) && !defined(AA_N)
#error "AA_N (samples per axis) missing"
#endif

#include BAKER_XSTR(PATTERN_SOURCE)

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

inline real3 tri_vec(__global const real *t, int offset)
{
    return (real3)(t[offset], t[offset + 1], t[offset + 2]);
}

#if AA_MODE == AA_SSAA || AA_MODE == AA_ADAPTIVE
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

/* Barycentrics, clamped to the triangle for everything but the pattern:
 * a no-op on covered texels, and a gutter texel then gets the light of the
 * nearest edge instead of an extrapolated (possibly negative) one. */
inline real3 clamped_barycentrics(__global const real *T, real di, real dj)
{
    real b1 = T[T_B1] + di * T[T_B1 + 1] + dj * T[T_B1 + 2];
    real b2 = T[T_B2] + di * T[T_B2 + 1] + dj * T[T_B2 + 2];
    real b0 = (real)1 - b1 - b2;
    b0 = fmax(b0, (real)0);
    b1 = fmax(b1, (real)0);
    b2 = fmax(b2, (real)0);
    real bsum = b0 + b1 + b2;
    return (real3)(b0 / bsum, b1 / bsum, b2 / bsum);
}

/* Nothing to shade: zeros in every output (the host does not clear them)
 * but the coverage, 1 for a covered texel (an id past the triangles), so
 * the colour's A is ext > 0 everywhere and the host need not set it. */
inline void clear_texel(long texel, float coverage, __global float *color,
                        __global float *light, __global float *position,
                        __global float *normal)
{
    vstore4((float4)(0.0f, 0.0f, 0.0f, coverage), texel, color);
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

/* One work-item per texel of a tile.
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
    int gx = get_global_id(0);
    int gy = get_global_id(1);
    if (gx >= tile_w || gy >= tile_h)
        return;
    long texel = (long)gy * tile_w + gx;
    int id = ext_id[texel];
    int t = id == 0 ? 0 : (id > 0 ? id : -id) - 1;
    if (id == 0 || t >= n_tris) {
        clear_texel(texel, id > 0 ? 1.0f : 0.0f, color, light, position, normal);
        return;
    }
    float coverage = id > 0 ? 1.0f : 0.0f;

    __global const real *T = tri + (long)t * TRI_STRIDE;
    /* texel (i, j) relative to the triangle's anchor: small exact integers */
    int i = x0 + gx;
    int j = image_h - 1 - (r0 + gy);
    real di = (real)(i - anchor[2 * t]);
    real dj = (real)(j - anchor[2 * t + 1]);

    /* pattern coordinates (what the pattern reads) at the texel centre */
    real3 pc = tri_vec(T, T_P0) + di * tri_vec(T, T_PI) + dj * tri_vec(T, T_PJ);
    real weight = texel_weight(pc, T, P);
    real3 albedo = pattern_albedo(weight, P);

    real3 b = clamped_barycentrics(T, di, dj);
    real b0 = b.x, b1 = b.y, b2 = b.z;

#if LIGHTING == LIGHTING_VERTEX
    real intensity = b0 * T[T_VI] + b1 * T[T_VI + 1] + b2 * T[T_VI + 2];
#elif LIGHTING == LIGHTING_TEXEL
    real3 ec = tri_vec(T, T_E0) + di * tri_vec(T, T_EI) + dj * tri_vec(T, T_EJ);
    real3 en = b0 * tri_vec(T, T_EN) + b1 * tri_vec(T, T_EN + 3) + b2 * tri_vec(T, T_EN + 6);
    real intensity = light_intensity(ec, en, L);
#else
    real intensity = (real)1;
#endif
    real3 c = albedo * intensity;
    vstore4((float4)((float)c.x, (float)c.y, (float)c.z, coverage), texel, color);

#ifdef OUT_LIGHT
    light[texel] = (float)intensity;
#endif
#ifdef OUT_POSITION
    real3 mc = tri_vec(T, T_Q0) + di * tri_vec(T, T_QI) + dj * tri_vec(T, T_QJ);
    real3 pos = mc + tri_vec(T, T_ORIGIN);
    vstore3((float3)((float)pos.x, (float)pos.y, (float)pos.z), texel, position);
#endif
#ifdef OUT_NORMAL
    real3 mn = safe_normalize(b0 * tri_vec(T, T_MN) + b1 * tri_vec(T, T_MN + 3) +
                              b2 * tri_vec(T, T_MN + 6));
    vstore3((float3)((float)mn.x, (float)mn.y, (float)mn.z), texel, normal);
#endif
}
