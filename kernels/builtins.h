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

#endif
