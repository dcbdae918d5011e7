/* BAKER_CLANG_BUILTINS: clang's element-wise and vector builtins (and its
 * unaligned vector types), where the compiler has them (PoCL's does); else,
 * or with -DBAKER_NO_CLANG_BUILTINS (its test), the kernels use the OpenCL
 * builtins, which give the same bits.  Included by baker.h and encode.cl. */
#ifndef BUILTINS_H
#define BUILTINS_H

#if defined(__has_builtin) && !defined(BAKER_NO_CLANG_BUILTINS)
#if __has_builtin(__builtin_elementwise_floor) && __has_builtin(__builtin_elementwise_abs) && \
    __has_builtin(__builtin_convertvector) && __has_builtin(__builtin_shufflevector)
#define BAKER_CLANG_BUILTINS 1
#endif
#endif

/* floor and fabs of a real of any width: clang's inline builtins where it
 * has them, else the OpenCL library's calls (exact both, so the same bits) */
#ifdef BAKER_CLANG_BUILTINS
#define BAKER_FLOOR(x) __builtin_elementwise_floor(x)
#define BAKER_FABS(x) __builtin_elementwise_abs(x)
#else
#define BAKER_FLOOR(x) floor(x)
#define BAKER_FABS(x) fabs(x)
#endif

/* Sixteen-lane vectors into the kernel library.  PoCL links a kernel
 * library built for one CPU model (its "avx512" variant wherever the CPU has
 * AVX-512) and compiles kernels for the CPU model LLVM names: where that
 * model has no AVX-512 although the CPU does (PoCL 3.0's LLVM 14 calls an
 * AMD Zen 4 "znver3"), a call passing a 512-bit vector (float16, int16,
 * ushort16 ...) to the library crashes or hangs LLVM's code generator
 * (seen: vstore16, rint, clamp, convert_uchar16 on float16; vload16
 * returns one and works, but goes the same way).  There such
 * calls go through two eight-lane halves, each half the same function of
 * the same lanes: the same bits.  -DBAKER_SPLIT16=0 or 1 forces either way
 * (tests/test_split16.py forces 1 and compares with the target's own choice;
 * forcing 0 there would crash where the split is needed). */
#ifndef BAKER_SPLIT16
#ifdef __AVX512F__
#define BAKER_SPLIT16 0
#else
#define BAKER_SPLIT16 1
#endif
#endif
#if BAKER_SPLIT16
#define BAKER_V16_1(f, T, x) ((T)(f((x).lo), f((x).hi)))
#define BAKER_CONVERT16(t, x) ((t##16)(convert_##t##8((x).lo), convert_##t##8((x).hi)))
#define BAKER_V16_3(f, T, x, a, b) ((T)(f((x).lo, (a), (b)), f((x).hi, (a), (b))))
#define BAKER_V16_SEL(T, a, b, c) \
    ((T)(select((a).lo, (b).lo, (c).lo), select((a).hi, (b).hi, (c).hi)))
#define BAKER_VLOAD16(p) ((float16)(vload8(0, (p)), vload8(0, (p) + 8)))
#define BAKER_VSTORE16(v, p) (vstore8((v).lo, 0, (p)), vstore8((v).hi, 0, (p) + 8))
#define BAKER_VSTORE_HALF16_RTE(v, p) \
    (vstore_half8_rte((v).lo, 0, (p)), vstore_half8_rte((v).hi, 0, (p) + 8))
#else
#define BAKER_V16_1(f, T, x) f(x)
#define BAKER_CONVERT16(t, x) convert_##t##16(x)
#define BAKER_V16_3(f, T, x, a, b) f((x), (a), (b))
#define BAKER_V16_SEL(T, a, b, c) select((a), (b), (c))
#define BAKER_VLOAD16(p) vload16(0, (p))
#define BAKER_VSTORE16(v, p) vstore16((v), 0, (p))
#define BAKER_VSTORE_HALF16_RTE(v, p) vstore_half16_rte((v), 0, (p))
#endif

#endif
