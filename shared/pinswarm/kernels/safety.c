/* The safety filter (pinswarm.model.safety): barrier rows (S1, S2) and the per-agent QP
 *     u_i = argmin ‖u - u_nom,i‖²  s.t.  g_kᵀ u <= h_k,  ‖u‖ <= u_max,
 * solved by enumerating its candidate optima in a fixed order (radial, each row's projection, each row's
 * line ∩ circle (+, then -), each pair of lines, k < l) and keeping the first feasible one closest to
 * u_nom; when none is feasible, the rows are relaxed by the least common slack (bisection). */
#include <stdlib.h>

#include "common.h"

#define FEASIBILITY_TOL 1e-9
#define BISECTION_STEPS 50
enum { UNTOUCHED = 0, SATURATED = 1, CONSTRAINED = 2, INFEASIBLE = 3 };

/* S2: the least relative opening acceleration that keeps the next tick in the safe set S1. */
static inline double min_accel(double s, double v, double reach, double brake, double dt) {
    const double gap = s - reach, ad = brake * dt;
    const double closing_ok = ad - sqrt(ad * ad + 2.0 * brake * np_max(gap, 0.0));
    const double v_next = gap >= 0.0 ? closing_ok : -gap / dt;
    return (v_next - v) / dt;
}

void pk_min_accel(int64_t n, const double *s, const double *v, const double *reach, const double *brake,
                  double dt, double *out) {
    for (int64_t i = 0; i < n; i++) out[i] = min_accel(s[i], v[i], reach[i], brake[i], dt);
}

/* Rows for hazards at dq (hazard - agent) moving at dp relative to the agent: g = dq / ‖dq‖,
 * h = -share a_min(‖dq‖, gᵀdp, reach, brake). Where dq = 0, g is fallback[k] (fallback given), or, for
 * a pair of agents (fallback NULL), ±x by id order: +x when nbr_id[k] > ids[owner[k]].
 * reach: an array, or NULL for reach_scalar everywhere. */
void pk_barrier_rows(int64_t nk, const double *dq, const double *dp, const double *reach, double reach_scalar,
                     const double *fallback, const int64_t *owner, const int64_t *nbr_id, const int64_t *ids,
                     double brake, double dt, double share, double *g, double *h) {
    for (int64_t k = 0; k < nk; k++) {
        const double x = dq[2 * k], y = dq[2 * k + 1];
        const double s = sqrt(x * x + y * y);
        double nx, ny;
        if (s > 0.0) {
            nx = x / s;
            ny = y / s;
        } else if (fallback) {
            nx = fallback[2 * k];
            ny = fallback[2 * k + 1];
        } else {
            nx = nbr_id[k] > ids[owner[k]] ? 1.0 : -1.0;
            ny = 0.0;
        }
        const double v = nx * dp[2 * k] + ny * dp[2 * k + 1];
        g[2 * k] = nx;
        g[2 * k + 1] = ny;
        h[k] = -share * min_accel(s, v, reach ? reach[k] : reach_scalar, brake, dt);
    }
}

/* One row per moving agent: p̂ᵀ(p + u dt) <= v_row, i.e. g = p / ‖p‖, h = (v_row - ‖p‖) / dt. */
int64_t pk_speed_rows(int64_t n, const double *p, double v_row, double dt, int64_t *owner, double *g, double *h) {
    int64_t k = 0;
    for (int64_t i = 0; i < n; i++) {
        const double px = p[2 * i], py = p[2 * i + 1];
        const double speed = sqrt(px * px + py * py);
        if (!(speed > 0.0)) continue;
        owner[k] = i;
        g[2 * k] = px / speed;
        g[2 * k + 1] = py / speed;
        h[k] = (v_row - speed) / dt;
        k++;
    }
    return k;
}

/* Is candidate (cx, cy) feasible for rows rg, rh (m) relaxed by slack? And its squared distance. */
static inline int feasible(double cx, double cy, const double *rg, const double *rh, double slack, int64_t m,
                           double u_max) {
    if (isnan(cx)) return 0;
    for (int64_t j = 0; j < m; j++) {
        const double hj = rh[j] + slack;
        if (!(rg[2 * j] * cx + rg[2 * j + 1] * cy <= hj + FEASIBILITY_TOL)) return 0;
    }
    return cx * cx + cy * cy <= (u_max * u_max) * (1.0 + 1e-12);
}

/* The first feasible candidate closest to (ux, uy) for the rows relaxed by slack (0: exact rows; the
 * relaxed h is h + slack, as the bisection forms it). Returns 1 and the candidate, or 0. */
static int best_candidate(double ux, double uy, const double *rg, const double *rh, int64_t m, double slack,
                          int relaxed, double u_max, double *out) {
    double best = INFINITY, bx = 0.0, by = 0.0;
    int found = 0;
#define HJ(j) (relaxed ? rh[j] + slack : rh[j])
#define TRY(X, Y)                                                                 \
    do {                                                                          \
        const double cx_ = (X), cy_ = (Y);                                        \
        if (feasible(cx_, cy_, rg, rh, relaxed ? slack : 0.0, m, u_max)) {        \
            const double dx_ = cx_ - ux, dy_ = cy_ - uy;                          \
            const double d_ = dx_ * dx_ + dy_ * dy_;                              \
            if (d_ < best) {                                                      \
                best = d_;                                                        \
                bx = cx_;                                                         \
                by = cy_;                                                         \
                found = 1;                                                        \
            }                                                                     \
        }                                                                         \
    } while (0)
    const double norm = sqrt(ux * ux + uy * uy);
    const double scale = norm > u_max ? u_max / (norm > 0 ? norm : 1.0) : 1.0;
    TRY(ux * scale, uy * scale);
    for (int64_t j = 0; j < m; j++) {
        const double gx = rg[2 * j], gy = rg[2 * j + 1], hj = HJ(j);
        const double excess = (gx * ux + gy * uy) - hj;
        TRY(ux - excess * gx, uy - excess * gy);
    }
    for (int sign = 1; sign >= -1; sign -= 2) {
        for (int64_t j = 0; j < m; j++) {
            const double gx = rg[2 * j], gy = rg[2 * j + 1], hj = HJ(j);
            const double rad2 = u_max * u_max - hj * hj;
            if (!(rad2 >= 0.0)) continue;
            const double root = sqrt(rad2);
            if (sign > 0) TRY(hj * gx + root * -gy, hj * gy + root * gx);
            else TRY(hj * gx - root * -gy, hj * gy - root * gx);
        }
    }
    for (int64_t k = 0; k < m; k++) {
        for (int64_t l = k + 1; l < m; l++) {
            const double g1x = rg[2 * k], g1y = rg[2 * k + 1], g2x = rg[2 * l], g2y = rg[2 * l + 1];
            const double h1 = HJ(k), h2 = HJ(l);
            const double det = g1x * g2y - g1y * g2x;
            if (!(fabs(det) > 1e-12)) continue;
            TRY((h1 * g2y - h2 * g1y) / det, (g1x * h2 - g2x * h1) / det);
        }
    }
#undef TRY
#undef HJ
    out[0] = bx;
    out[1] = by;
    return found;
}

/* Solve one agent's QP over its m rows (rg: m x 2, rh: m). Returns 1 when feasible; else the
 * least-common-slack fallback is written (0 when even that finds nothing). */
static int solve_one(double ux, double uy, const double *rg, const double *rh, int64_t m, double u_max,
                     double *out) {
    if (best_candidate(ux, uy, rg, rh, m, 0.0, 0, u_max, out)) return 1;
    /* u = 0 satisfies every row relaxed by max(-h): an upper bound on the slack. */
    double hi = 0.0;
    for (int64_t j = 0; j < m; j++) {
        const double relax = np_max(-rh[j], 0.0);
        hi = j == 0 ? relax : np_max(hi, relax);
    }
    hi += FEASIBILITY_TOL;
    double lo = 0.0, tmp[2];
    for (int step = 0; step < BISECTION_STEPS; step++) {
        const double mid = 0.5 * (lo + hi);
        if (best_candidate(ux, uy, rg, rh, m, mid, 1, u_max, tmp)) hi = mid;
        else lo = mid;
    }
    if (!best_candidate(ux, uy, rg, rh, m, hi, 1, u_max, out)) out[0] = out[1] = 0.0;
    return 0;
}

/* solve_qp over m agents with rows padded to width w (valid marks real rows). */
void pk_solve_qp(int64_t m, int64_t w, const double *u_nom, const double *g, const double *h,
                 const uint8_t *valid, double u_max, double *u, uint8_t *ok, double *rg, double *rh) {
    for (int64_t a = 0; a < m; a++) {
        int64_t c = 0;
        for (int64_t j = 0; j < w; j++) {
            if (!valid[a * w + j]) continue;
            rg[2 * c] = g[2 * (a * w + j)];
            rg[2 * c + 1] = g[2 * (a * w + j) + 1];
            rh[c] = h[a * w + j];
            c++;
        }
        ok[a] = (uint8_t)solve_one(u_nom[2 * a], u_nom[2 * a + 1], rg, rh, c, u_max, u + 2 * a);
    }
}

/* filter_inputs: saturate every u_nom at u_max; each active agent with a violated live row (h < u_max)
 * gets its QP over its live rows in table order. active: NULL (all) or n bytes; inactive rows get 0.
 * Returns 0, or -1 when out of memory. */
int pk_filter(int64_t n, const double *u_nom, const uint8_t *active, int64_t nk, const int64_t *owner,
              const double *g, const double *h, double u_max, double *u, int8_t *mode) {
    for (int64_t i = 0; i < n; i++) {
        const double ux = u_nom[2 * i], uy = u_nom[2 * i + 1];
        const double norm = sqrt(ux * ux + uy * uy);
        const int over = norm > u_max;
        const double f = u_max / (over ? norm : 1.0);
        u[2 * i] = over ? ux * f : ux;
        u[2 * i + 1] = over ? uy * f : uy;
        mode[i] = over ? SATURATED : UNTOUCHED;
    }
    int64_t *count = calloc((size_t)n + 1, sizeof(int64_t));
    uint8_t *hit = calloc((size_t)n + 1, 1);
    if (!count || !hit) {
        free(count);
        free(hit);
        return -1;
    }
    for (int64_t k = 0; k < nk; k++) {
        if (!(h[k] < u_max)) continue;
        const int64_t o = owner[k];
        count[o]++;
        if (g[2 * k] * u[2 * o] + g[2 * k + 1] * u[2 * o + 1] > h[k] + FEASIBILITY_TOL) hit[o] = 1;
    }
    int64_t width = 0;
    for (int64_t i = 0; i < n; i++) {
        if (active && !active[i]) hit[i] = 0;
        if (hit[i] && count[i] > width) width = count[i];
    }
    int status = 0;
    if (width > 0) {
        /* start[i]: the first slot of agent i's live rows, gathered in table order */
        int64_t *start = malloc(((size_t)n + 1) * sizeof(int64_t));
        int64_t *fill = calloc((size_t)n + 1, sizeof(int64_t));
        int64_t total = 0;
        for (int64_t i = 0; i < n; i++) total += hit[i] ? count[i] : 0;
        double *rg = malloc((size_t)(2 * total + 2) * sizeof(double));
        double *rh = malloc((size_t)(total + 1) * sizeof(double));
        if (!start || !fill || !rg || !rh) {
            status = -1;
        } else {
            int64_t at = 0;
            for (int64_t i = 0; i < n; i++) {
                start[i] = at;
                at += hit[i] ? count[i] : 0;
            }
            for (int64_t k = 0; k < nk; k++) {
                const int64_t o = owner[k];
                if (!(h[k] < u_max) || !hit[o]) continue;
                const int64_t slot = start[o] + fill[o]++;
                rg[2 * slot] = g[2 * k];
                rg[2 * slot + 1] = g[2 * k + 1];
                rh[slot] = h[k];
            }
            for (int64_t i = 0; i < n; i++) {
                if (!hit[i]) continue;
                const int ok = solve_one(u_nom[2 * i], u_nom[2 * i + 1], rg + 2 * start[i], rh + start[i],
                                         count[i], u_max, u + 2 * i);
                mode[i] = ok ? CONSTRAINED : INFEASIBLE;
            }
        }
        free(start);
        free(fill);
        free(rg);
        free(rh);
    }
    free(count);
    free(hit);
    if (active)
        for (int64_t i = 0; i < n; i++)
            if (!active[i]) u[2 * i] = u[2 * i + 1] = 0.0;
    return status;
}
