/* Running-bond planks: a wood floor of boards `board.y` wide in rows along
 * x, each row shifted half a board from the last, every board's ends moved
 * by up to `jitter` / 2 of the mean length `board.x` (a hash of its row and
 * index), each board its own tone between wood_a and wood_b, and a seam of
 * width `gap` at its start and along its row.  Colour form
 * (pattern_colour): --aa none, ssaa:N and adaptive:N; it says where its
 * edges can be, so adaptive:N samples only texels near a seam.  The hash
 * repeats every 64 boards and 64 rows: the pattern's period.
 *
 * @pattern planks
 * @dim 2
 * @param board  vec2   0.6,0.1          [1e-6, 1e6]  a board's mean length and its width, pattern units
 * @param jitter float  0.6              [0, 0.95]    how far board ends move, a fraction of the length
 * @param gap    float  0.006            [0, 1e6]     the seam between boards and rows
 * @param wood_a colour 0.52,0.33,0.18                the darkest board tone
 * @param wood_b colour 0.78,0.58,0.36                the lightest board tone
 * @param seam   colour 0.18,0.11,0.06                the seams
 * @feature board.y
 * @period 64 * board.x, 64 * board.y, 0
 */

inline uint plank_hash(uint x, uint y)
{
    uint h = (x * 0x8da6b343u) ^ (y * 0xd8163841u);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return h;
}

/* a hash in [0, 1): its top 24 bits, exact in float */
inline real plank_unit(uint h)
{
    return (real)(h >> 8) * (real)(1.0 / 16777216.0);
}

/* where board k of row r starts (x, pattern units) */
inline real plank_start(int k, int r, __constant real *P)
{
    real shift = (r & 1) ? (real)0.5 : (real)0;
    real u = plank_unit(plank_hash((uint)(k & 63), (uint)(r & 63)));
    return ((real)k + shift + P[P_JITTER] * (u - (real)0.5)) * P[P_BOARD];
}

/* the board holding x in row r: its index, start and end */
inline int plank_board(real x, int r, __constant real *P, real *x0, real *x1)
{
    real shift = (r & 1) ? (real)0.5 : (real)0;
    int k = (int)floor(x / P[P_BOARD] - shift);
    real s = plank_start(k, r, P), e = plank_start(k + 1, r, P);
    if (x < s) {
        e = s;
        k -= 1;
        s = plank_start(k, r, P);
    } else if (x >= e) {
        s = e;
        k += 1;
        e = plank_start(k + 1, r, P);
    }
    *x0 = s;
    *x1 = e;
    return k;
}

inline real3 plank_colour(__constant real *P, int offset)
{
    return (real3)(P[offset], P[offset + 1], P[offset + 2]);
}

inline real3 pattern_colour(real3 p, __constant real *P)
{
    real w = P[P_BOARD + 1];
    int r = (int)floor(p.y / w);
    real x0, x1;
    int k = plank_board(p.x, r, P, &x0, &x1);
    if (p.x - x0 < P[P_GAP] || p.y - (real)r * w < P[P_GAP])
        return plank_colour(P, P_SEAM);
    real t = plank_unit(plank_hash((uint)(k & 63), (uint)(r & 63) + 64u));
    return mix(plank_colour(P, P_WOOD_A), plank_colour(P, P_WOOD_B), t);
}

/* Constant over the footprint (half-widths rx, ry per axis) unless a row
 * edge, a seam's edge or a board's end lies that close, with a margin for
 * float rounding. */
inline int pattern_may_cross(real3 p, real3 qi, real3 qj, __constant real *P)
{
    real w = P[P_BOARD + 1], g = P[P_GAP];
    real m = (real)1e-5 * (P[P_BOARD] + w);
    real rx = (real)0.5 * (fabs(qi.x) + fabs(qj.x)) * (real)1.001 + m;
    real ry = (real)0.5 * (fabs(qi.y) + fabs(qj.y)) * (real)1.001 + m;
    int r = (int)floor(p.y / w);
    real fy = p.y - (real)r * w;
    if (fy <= ry || fabs(fy - g) <= ry || w - fy <= ry)
        return 1;
    real x0, x1;
    plank_board(p.x, r, P, &x0, &x1);
    real dx = p.x - x0;
    return dx <= rx || fabs(dx - g) <= rx || x1 - p.x <= rx;
}
