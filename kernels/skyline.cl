/* Bottom-left skyline placement of chart boxes, one work-item
 * (baker/unwrap/skyline.py).  NumPy twin: baker/unwrap/layouts.py
 * numpy_skyline_layout, with exactly its placements (integer cells: no
 * rounding anywhere; tests/test_skyline.py compares them for equality).
 *
 * The layout is sequential (each box sits on the skyline the boxes before
 * it left), so it is one work-item; what makes it cheap is the skyline's
 * form.  The twin keeps one height per cell and takes, for every box, the
 * maximum under every window of fx cells (the leftmost of the lowest
 * wins).  Here the skyline is its runs of equal height, S of them
 * (segment i covers cells [sx[i], sx[i + 1]) at height sh[i]; sx[S] =
 * cells; no two neighbours of the same height), and only the runs' starts
 * are tried: the leftmost lowest start x* of a box is 0 or a cell where the
 * window's maximum drops going right, f(x*) < f(x* - 1), which needs
 * tops[x* - 1] > tops[x*], the start of a run.  The maxima under the
 * windows starting at the runs' starts come from a monotone queue of runs
 * (the window's both ends only move right): O(S) per box, S <= cells.
 *
 * Boxes come in placement order (the host's tallest, widest, index sort):
 *   fx, fy:  cells each box takes with its gap (ceil((n + gap) / s)), int32
 *   last:    the last cell each box may start at ((width - nx) / s >= 0)
 *   ny:      its height in texels (the fit test is y * s + ny <= height)
 *   sx, sh, dq: scratch, cells + 1 int32 each
 *   at:      (n_boxes, 2) int32 lower-left cell (x, y) of each box, in order
 *   placed:  [0] the number of boxes placed: n_boxes when all fit, else the
 *            index of the first that does not (the host's layout is None)
 */

__kernel void skyline(__global const int *fx, __global const int *fy,
                      __global const int *last, __global const int *ny,
                      const int n_boxes, const int cells, const int s, const long height,
                      __global int *sx, __global int *sh, __global int *dq,
                      __global int *at, __global int *placed)
{
    if (get_global_id(0) != 0)
        return;
    int n = 1;  /* runs */
    sx[0] = 0;
    sh[0] = 0;
    sx[1] = cells;
    int b = 0;
    for (; b < n_boxes; ++b) {
        const int k = fx[b], lim = last[b];
        /* the lowest window maximum over the runs' starts <= lim, leftmost
         * on a tie (strictly lower replaces); bj: the window's last run */
        int best = INT_MAX, bi = 0, bj = 0;
        int head = 0, tail = 0, j = -1;
        for (int i = 0; i < n && sx[i] <= lim; ++i) {
            const int end = sx[i] + k;
            while (j + 1 < n && sx[j + 1] < end) {
                ++j;
                while (tail > head && sh[dq[tail - 1]] <= sh[j])
                    --tail;
                dq[tail++] = j;
            }
            while (dq[head] < i)
                ++head;
            const int f = sh[dq[head]];
            if (f < best) {
                best = f;
                bi = i;
                bj = j;
            }
        }
        if ((long)best * s + ny[b] > height)
            break;
        const int x = sx[bi], top = best + fy[b], stop = x + k;
        at[2 * b] = x;
        at[2 * b + 1] = best;
        /* cells [x, stop) become one run at `top`: runs bi..bj go, the rest
         * of run bj past stop stays, and runs of equal height join */
        const int rest = sh[bj];
        int ins_x[2], ins_h[2], m = 0;
        const bool joins_left = bi > 0 && sh[bi - 1] == top;
        if (!joins_left) {
            ins_x[m] = x;
            ins_h[m++] = top;
        }
        int from = bj + 1;  /* the first run kept after the box */
        if (stop < sx[bj + 1] && rest != top) {
            ins_x[m] = stop;
            ins_h[m++] = rest;
        } else if (from < n && sh[from] == top) {
            ++from;  /* (a rest of height top joins the box's run as well) */
        }
        const int to = bi + m, count = n - from;
        if (to < from) {
            for (int t = 0; t < count; ++t) {
                sx[to + t] = sx[from + t];
                sh[to + t] = sh[from + t];
            }
        } else if (to > from) {
            for (int t = count - 1; t >= 0; --t) {
                sx[to + t] = sx[from + t];
                sh[to + t] = sh[from + t];
            }
        }
        for (int t = 0; t < m; ++t) {
            sx[bi + t] = ins_x[t];
            sh[bi + t] = ins_h[t];
        }
        n = to + count;
        sx[n] = cells;
    }
    placed[0] = b;
}
