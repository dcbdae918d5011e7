/* The UV mesh's OBJ lines (baker/io/obj_lines.py): one work-item per line.
 *
 * Each line is written into its own slot of `slot` bytes of `text` and its
 * length into `len` (-1: a value left to the host's own formatting: NaN,
 * infinities, %g of a number too far from 1 for the exact product below,
 * %f of one past 1e9).  The text is byte for byte what Python's `%`
 * writes (the rows' reference, tests/test_obj_text.py): glibc's printf
 * rounds exactly, ties to even, and so does this.  x * 10^s (10^s exact:
 * s 0..22) is taken exactly as p + e, e = fma(x, 10^s, -p), and the
 * integer nearest it decided from p's fraction and e's sign.  Then
 * `squeeze` copies the lines to their offsets, one after the other.
 *
 * Compiled without contraction: a * b - c fused into one fma would round
 * once where these formulas count on two roundings.
 */

#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

constant double POW10F[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                              1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                              1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
constant long POW10[19] = {1L,
                           10L,
                           100L,
                           1000L,
                           10000L,
                           100000L,
                           1000000L,
                           10000000L,
                           100000000L,
                           1000000000L,
                           10000000000L,
                           100000000000L,
                           1000000000000L,
                           10000000000000L,
                           100000000000000L,
                           1000000000000000L,
                           10000000000000000L,
                           100000000000000000L,
                           1000000000000000000L};

/* a * 10^s rounded to an integer, ties to even, exactly; a >= 0 finite,
 * s in 0..22, a * 10^s < 2^62. */
static long scaled_rounded(double a, int s)
{
    double b = POW10F[s];
    double p = a * b;
    double e = fma(a, b, -p); /* a * b == p + e exactly */
    if (p >= 0x1p52) {
        /* p is an integer and |e| may pass 1/2: e's floor and fraction
         * are exact; a tie goes to the even neighbour */
        double q = floor(e);
        double f = e - q;
        long base = (long)p + (long)q;
        return base + ((f > 0.5 || (f == 0.5 && (base & 1))) ? 1 : 0);
    }
    /* p's ulp is at most 1/2: its fraction is exact, |e| at most a quarter
     * of an ulp's worth, so frac - 1/2 + e has the sign of frac - 1/2
     * unless that is 0 (a tie in p, decided by e, then by parity) */
    double fp = floor(p);
    long whole = (long)fp;
    double d = (p - fp) - 0.5;
    return whole + ((d > 0 || (d == 0 && (e > 0 || (e == 0 && (whole & 1))))) ? 1 : 0);
}

/* a (finite, > 0) to `digits` significant digits: count in
 * [10^(digits-1), 10^digits) and the exponent, as %e rounds; 0 where
 * 10^s would not be exact. */
static int round_digits(double a, int digits, int *exponent, long *count)
{
    /* from the binary exponent: the decimal one or one below it (a log10
     * costs more than the extra rounding); the rounding may also carry */
    int ex = (int)floor((double)ilogb(a) * 0.30102999566398120);
    for (int i = 0; i < 3; ++i) {
        int s = digits - 1 - ex;
        if (s < 0 || s > 22)
            return 0;
        long c = scaled_rounded(a, s);
        if (c >= POW10[digits]) {
            ex += 1;
        } else if (c < POW10[digits - 1]) {
            ex -= 1;
        } else {
            *exponent = ex;
            *count = c;
            return 1;
        }
    }
    return 0;
}

/* v's `n` decimal digits (leading zeros kept) at o; n at most 9, where
 * 32-bit division (a multiply by a constant) serves. */
static void put_digits9(__global uchar *o, uint v, int n)
{
    for (int i = n - 1; i >= 0; --i) {
        o[i] = (uchar)('0' + v % 10u);
        v /= 10u;
    }
}

/* v's `n` decimal digits (leading zeros kept) at o: nine at a time, from
 * the right (n at most 19: two rounds at most). */
static void put_digits(__global uchar *o, long v, int n)
{
    while (n > 9) {
        long high = v / 1000000000L;
        put_digits9(o + n - 9, (uint)(v - high * 1000000000L), 9);
        n -= 9;
        v = high;
    }
    put_digits9(o, (uint)v, n);
}

static int digit_count(long v)
{
    int n = 1;
    while (n < 19 && v >= POW10[n])
        ++n;
    return n;
}

/* '%.{digits}g' % x at o: its length, or -1 (left to the host). */
static int put_general(__global uchar *o, double x, int digits)
{
    if (isnan(x) || isinf(x))
        return -1;
    int n = 0;
    if (signbit(x))
        o[n++] = '-';
    double a = fabs(x);
    if (a == 0.0) {
        o[n++] = '0';
        return n;
    }
    int ex;
    long c;
    if (!round_digits(a, digits, &ex, &c))
        return -1;
    /* %g drops the fraction's trailing zeros (and a point left bare) */
    int last = digits - 1;
    while (last > 0 && c % 10 == 0) {
        c /= 10;
        --last;
    }
    int kept = last + 1; /* c holds the digits d0 .. d(last) */
    if (ex >= -4 && ex < digits) { /* fixed notation */
        if (ex >= 0) {
            int whole = ex + 1;
            if (kept <= whole) { /* no fraction: pad the integer with zeros */
                put_digits(o + n, c * POW10[whole - kept], whole);
                return n + whole;
            }
            put_digits(o + n, c / POW10[kept - whole], whole);
            n += whole;
            o[n++] = '.';
            put_digits(o + n, c % POW10[kept - whole], kept - whole);
            return n + kept - whole;
        }
        o[n++] = '0';
        o[n++] = '.';
        for (int i = 0; i < -ex - 1; ++i)
            o[n++] = '0';
        put_digits(o + n, c, kept);
        return n + kept;
    }
    /* exponent notation: d0[.d1..]e+XX */
    put_digits(o + n, c / POW10[kept - 1], 1);
    n += 1;
    if (kept > 1) {
        o[n++] = '.';
        put_digits(o + n, c % POW10[kept - 1], kept - 1);
        n += kept - 1;
    }
    o[n++] = 'e';
    o[n++] = ex < 0 ? '-' : '+';
    int ax = ex < 0 ? -ex : ex;
    int w = ax >= 100 ? 3 : 2;
    put_digits(o + n, ax, w);
    return n + w;
}

/* '%.{decimals}f' % x at o: its length, or -1 (left to the host). */
static int put_fixed(__global uchar *o, double x, int decimals)
{
    if (isnan(x) || isinf(x) || fabs(x) >= 1e9)
        return -1;
    int n = 0;
    if (signbit(x))
        o[n++] = '-';
    long c = scaled_rounded(fabs(x), decimals);
    long whole = c / POW10[decimals];
    int w = digit_count(whole);
    put_digits(o + n, whole, w);
    n += w;
    if (decimals > 0) {
        o[n++] = '.';
        put_digits(o + n, c - whole * POW10[decimals], decimals);
        n += decimals;
    }
    return n;
}

/* One line of `cols` numbers: head, then ' ' and a number each, then '\n'.
 * values: (n, cols) float64, row-major; head1 0 for a one-letter head.
 * precision: %g's digits (fixed 0) or %f's decimals (fixed 1). */
__kernel void number_lines(__global const double *values, const int n, const int cols,
                           const int fixed, const int precision, const uchar head0,
                           const uchar head1, const int slot, __global uchar *text,
                           __global int *len)
{
    int i = get_global_id(0);
    if (i >= n)
        return;
    __global uchar *o = text + (long)i * slot;
    int k = 0;
    o[k++] = head0;
    if (head1)
        o[k++] = head1;
    for (int c = 0; c < cols; ++c) {
        o[k++] = ' ';
        double x = values[(long)i * cols + c];
        int m = fixed ? put_fixed(o + k, x, precision) : put_general(o + k, x, precision);
        if (m < 0) {
            len[i] = -1;
            return;
        }
        k += m;
    }
    o[k++] = '\n';
    len[i] = k;
}

/* "f a/a/a b/b/b c/c/c\n": position, UV and normal share an index.
 * faces: (n, 3) int64, 1-based (positive); slot fits the widest line. */
__kernel void face_lines(__global const long *faces, const int n, const int slot,
                         __global uchar *text, __global int *len)
{
    int i = get_global_id(0);
    if (i >= n)
        return;
    __global uchar *o = text + (long)i * slot;
    int k = 0;
    o[k++] = 'f';
    for (int c = 0; c < 3; ++c) {
        long v = faces[(long)i * 3 + c];
        int w = digit_count(v);
        for (int r = 0; r < 3; ++r) {
            o[k++] = r ? '/' : ' ';
            put_digits(o + k, v, w);
            k += w;
        }
    }
    o[k++] = '\n';
    len[i] = k;
}

/* The lines one after the other: line i (len[i] bytes of its slot) at
 * offset[i] of out. */
__kernel void squeeze(__global const uchar *text, __global const int *len,
                      __global const long *offset, const int n, const int slot,
                      __global uchar *out)
{
    int i = get_global_id(0);
    if (i >= n)
        return;
    __global const uchar *src = text + (long)i * slot;
    __global uchar *dst = out + offset[i];
    int m = len[i];
    for (int j = 0; j < m; ++j)
        dst[j] = src[j];
}
