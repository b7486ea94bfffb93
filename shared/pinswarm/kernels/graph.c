/* The proximity graph of §2.2 (pinswarm.network.graph.proximity_edges): an edge (i, j), i < j, iff
 * hypot(q_j - q_i) < r, found through a hashed uniform grid of cell side r, and written in
 * lexicographic order: exactly the brute-force O(n²) test, in O(n + E). */
#include <stdlib.h>

#include "common.h"

static inline int64_t cell_of(double x, double r) {
    double c = floor(x / r);
    if (c > 4e18) c = 4e18; /* far-off agents share a cell: still compared exactly, only slower */
    if (c < -4e18) c = -4e18;
    return (int64_t)c;
}

static inline uint64_t cell_hash(int64_t cx, int64_t cy, uint64_t mask) {
    return (((uint64_t)cx * 0x9E3779B97F4A7C15ULL) ^ ((uint64_t)cy * 0xC2B2AE3D27D4EB4FULL)) >> 17 & mask;
}

static int cmp_i64(const void *a, const void *b) {
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* Edges of n agents in independent swarms of block agents (agents of different swarms are never
 * neighbours); active: NULL or n bytes. Writes at most cap edges (cap x 2) into out and returns the edge
 * count; -2 when cap is too small (call again with more room), -1 when out of memory. */
int64_t pk_proximity_edges(int64_t n, const double *q, const uint8_t *active, int64_t block, double r,
                           int64_t cap, int64_t *out) {
    if (!(r > 0.0) || block < 2) return 0;
    uint64_t size = 1;
    while (size < 2 * (uint64_t)block) size <<= 1;
    int64_t *head = malloc(size * sizeof(int64_t));
    int64_t *next = malloc((size_t)block * sizeof(int64_t));
    int64_t *cx = malloc((size_t)block * sizeof(int64_t));
    int64_t *cy = malloc((size_t)block * sizeof(int64_t));
    int64_t *found = malloc((size_t)block * sizeof(int64_t));
    if (!head || !next || !cx || !cy || !found) {
        free(head), free(next), free(cx), free(cy), free(found);
        return -1;
    }
    int64_t count = 0;
    int full = 0;
    const double r2_cut = r * r * (1.0 + 1e-9);
    for (int64_t s = 0; s < n && !full; s += block) {
        for (uint64_t c = 0; c < size; c++) head[c] = -1;
        for (int64_t a = 0; a < block; a++) {
            const int64_t i = s + a;
            next[a] = -2; /* not in the grid */
            if ((active && !active[i]) || !isfinite(q[2 * i]) || !isfinite(q[2 * i + 1])) continue;
            cx[a] = cell_of(q[2 * i], r);
            cy[a] = cell_of(q[2 * i + 1], r);
            const uint64_t hsh = cell_hash(cx[a], cy[a], size - 1);
            next[a] = head[hsh];
            head[hsh] = a;
        }
        for (int64_t a = 0; a < block && !full; a++) {
            if (next[a] == -2) continue;
            const int64_t i = s + a;
            int64_t m = 0;
            for (int64_t dx = -1; dx <= 1; dx++) {
                for (int64_t dy = -1; dy <= 1; dy++) {
                    const int64_t gx = cx[a] + dx, gy = cy[a] + dy;
                    /* the same bucket can hold several cells (and a clamped cell its neighbours):
                     * take each candidate once, from the bucket of its own cell */
                    for (int64_t b = head[cell_hash(gx, gy, size - 1)]; b >= 0; b = next[b]) {
                        if (b <= a || cx[b] != gx || cy[b] != gy) continue;
                        const int64_t j = s + b;
                        const double ex = q[2 * j] - q[2 * i], ey = q[2 * j + 1] - q[2 * i + 1];
                        /* a conservative cut on the square (hypot is within an ulp or two of it),
                         * then the exact test */
                        if (ex * ex + ey * ey > r2_cut) continue;
                        if (hypot(ex, ey) < r) found[m++] = j;
                    }
                }
            }
            if (m > 1) qsort(found, (size_t)m, sizeof(int64_t), cmp_i64);
            if (count + m > cap) {
                full = 1;
                break;
            }
            for (int64_t t = 0; t < m; t++) {
                out[2 * (count + t)] = i;
                out[2 * (count + t) + 1] = found[t];
            }
            count += m;
        }
    }
    free(head), free(next), free(cx), free(cy), free(found);
    return full ? -2 : count;
}
