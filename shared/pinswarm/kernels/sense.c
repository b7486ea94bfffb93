/* Sensing kernels: β-agents (Olfati-Saber 2006 §VII; eq 3), static hazards and line of sight.
 * Each loop evaluates, row by row, the same expressions as the numpy code documented in
 * pinswarm.model.beta_agents, pinswarm.components.world and pinswarm.geometry. */
#include "common.h"

#define COINCIDENT_TOL 1e-12

/* The inside-obstacle rule (pinswarm.model.beta_agents): the β-agent mirrored through q at ``depth``
 * along -a, moving with the tangential velocity t and the outward normal part max(pn, 0) a. */
static inline void mirrored(double qx, double qy, double ax, double ay, double depth, double tx, double ty,
                            double pn, double *q_hat, double *p_hat) {
    const double push = np_max(pn, 0.0);
    q_hat[0] = qx - depth * ax;
    q_hat[1] = qy - depth * ay;
    p_hat[0] = tx + push * ax;
    p_hat[1] = ty + push * ay;
}

/* The closest point (cx, cy) of wall segment j to (qx, qy), its parameter t in [0, 1], and the segment
 * (gx, gy) = end - start (pinswarm.geometry.closest_point_on_segments, einsum's dot products). */
static inline double closest_on_wall(const double *starts, const double *ends, int64_t j, double qx, double qy,
                                     double *cx, double *cy, double *gx, double *gy) {
    const double sx = starts[2 * j], sy = starts[2 * j + 1];
    *gx = ends[2 * j] - sx;
    *gy = ends[2 * j + 1] - sy;
    double len2 = dot2(*gx, *gy, *gx, *gy);
    len2 = len2 > 0.0 ? len2 : 1.0;
    const double t = np_clip(dot2(qx - sx, qy - sy, *gx, *gy) / len2, 0.0, 1.0);
    *cx = sx + t * *gx;
    *cy = sy + t * *gy;
    return t;
}

/* β-agents of n agents (q, p: n x 2) for m_c circles and m_w walls, rows ordered by (agent, kind,
 * index), circles before walls. Writes at most n * (m_c + m_w) rows; returns the row count.
 * active: NULL, or n bytes (0: the agent senses nothing). */
int64_t pk_beta_agents(int64_t n, const double *q, const double *p, const uint8_t *active,
                       int64_t mc, const double *centers, const double *radii,
                       int64_t mw, const double *starts, const double *ends,
                       double r_prime, double s_in,
                       int64_t *agent, int64_t *kind, int64_t *index, double *q_hat, double *p_hat,
                       uint8_t *inside) {
    int64_t k = 0;
    for (int64_t i = 0; i < n; i++) {
        if (active && !active[i]) continue;
        const double qx = q[2 * i], qy = q[2 * i + 1], px = p[2 * i], py = p[2 * i + 1];
        for (int64_t j = 0; j < mc; j++) {
            const double R = radii[j], yx = centers[2 * j], yy = centers[2 * j + 1];
            const double dx = qx - yx, dy = qy - yy;
            const double dd = sqrt(dot2(dx, dy, dx, dy));
            const int in = dd < R;
            if (!(in || dd - R < r_prime)) continue;
            const int coincident = dd <= COINCIDENT_TOL;
            const double safe = coincident ? 1.0 : dd;
            const double ax = coincident ? 1.0 : dx / safe, ay = coincident ? 0.0 : dy / safe;
            const double pn = dot2(px, py, ax, ay);
            const double tx = px - pn * ax, ty = py - pn * ay;
            if (in) {
                mirrored(qx, qy, ax, ay, np_min(R - dd, s_in), tx, ty, pn, q_hat + 2 * k, p_hat + 2 * k);
            } else {
                const double mu = coincident ? 0.0 : R / safe;
                q_hat[2 * k] = yx + R * ax;
                q_hat[2 * k + 1] = yy + R * ay;
                p_hat[2 * k] = mu * tx;
                p_hat[2 * k + 1] = mu * ty;
            }
            agent[k] = i;
            kind[k] = 0;
            index[k] = j;
            inside[k] = (uint8_t)in;
            k++;
        }
        for (int64_t j = 0; j < mw; j++) {
            double cx, cy, gx, gy;
            const double t = closest_on_wall(starts, ends, j, qx, qy, &cx, &cy, &gx, &gy);
            const double dx = qx - cx, dy = qy - cy;
            const double dist = sqrt(dot2(dx, dy, dx, dy));
            if (!(dist < r_prime)) continue;
            const double length = sqrt(dot2(gx, gy, gx, gy));
            double ux = 1.0, uy = 0.0;
            if (length > 0.0) {
                ux = gx / length;
                uy = gy / length;
            }
            const double ax = -uy, ay = ux; /* the left normal */
            const int on = dist <= COINCIDENT_TOL;
            const int interior = t > 0.0 && t < 1.0;
            const double pn = dot2(px, py, ax, ay);
            const double tx = px - pn * ax, ty = py - pn * ay;
            if (on) {
                mirrored(qx, qy, ax, ay, s_in, tx, ty, pn, q_hat + 2 * k, p_hat + 2 * k);
            } else {
                q_hat[2 * k] = cx;
                q_hat[2 * k + 1] = cy;
                p_hat[2 * k] = interior ? tx : 0.0;
                p_hat[2 * k + 1] = interior ? ty : 0.0;
            }
            agent[k] = i;
            kind[k] = 1;
            index[k] = j;
            inside[k] = (uint8_t)on;
            k++;
        }
    }
    return k;
}

/* The segments a[e]-b[e] that cross a wall or pass through a circle (pinswarm.geometry.sight_blocked). */
void pk_sight_blocked(int64_t ne, const double *a, const double *b, int64_t mw, const double *starts,
                      const double *ends, int64_t mc, const double *centers, const double *radii,
                      uint8_t *out) {
    for (int64_t e = 0; e < ne; e++) {
        const double px = a[2 * e], py = a[2 * e + 1], qx = b[2 * e], qy = b[2 * e + 1];
        int blocked = 0;
        for (int64_t j = 0; j < mw && !blocked; j++) {
            const double sx = starts[2 * j], sy = starts[2 * j + 1], ex = ends[2 * j], ey = ends[2 * j + 1];
            const double d1 = (qx - px) * (sy - py) - (qy - py) * (sx - px);
            const double d2 = (qx - px) * (ey - py) - (qy - py) * (ex - px);
            const double d3 = (ex - sx) * (py - sy) - (ey - sy) * (px - sx);
            const double d4 = (ex - sx) * (qy - sy) - (ey - sy) * (qx - sx);
            blocked = d1 * d2 <= 0 && d3 * d4 <= 0;
        }
        if (!blocked && mc) {
            const double dx = qx - px, dy = qy - py;
            const double len2 = dx * dx + dy * dy;
            const double den = len2 > 0 ? len2 : 1.0;
            for (int64_t j = 0; j < mc && !blocked; j++) {
                const double cx0 = centers[2 * j], cy0 = centers[2 * j + 1];
                const double t = np_clip(((cx0 - px) * dx + (cy0 - py) * dy) / den, 0.0, 1.0);
                const double cx = px + t * dx - cx0, cy = py + t * dy - cy0;
                blocked = cx * cx + cy * cy < radii[j] * radii[j];
            }
        }
        out[e] = (uint8_t)blocked;
    }
}

/* The static hazards active agents sense within rng (pinswarm.components.world._static_part): per agent,
 * circles (reach R + clearance), walls (their closest point, reach clearance), then the failed agents of
 * its own swarm (reach d_safe). ids: the agents' global ids; failed_q/failed_ids: the failed agents. */
int64_t pk_static_hazards(int64_t n, const double *q, const int64_t *ids, const uint8_t *active,
                          int64_t mc, const double *centers, const double *radii,
                          int64_t mw, const double *starts, const double *ends,
                          int64_t nf, const double *failed_q, const int64_t *failed_ids, int64_t swarm,
                          double rng, double clearance, double d_safe,
                          int64_t *owner, double *dq, double *reach, double *dir) {
    int64_t k = 0;
    for (int64_t i = 0; i < n; i++) {
        if (!active[i]) continue;
        const double qx = q[2 * i], qy = q[2 * i + 1];
        for (int64_t j = 0; j < mc; j++) {
            const double dx = centers[2 * j] - qx, dy = centers[2 * j + 1] - qy;
            const double dist = sqrt(dx * dx + dy * dy);
            if (!(dist - radii[j] < rng)) continue;
            owner[k] = i;
            dq[2 * k] = dx;
            dq[2 * k + 1] = dy;
            reach[k] = radii[j] + clearance;
            dir[2 * k] = -1.0;
            dir[2 * k + 1] = 0.0;
            k++;
        }
        for (int64_t j = 0; j < mw; j++) {
            double cx, cy, gx, gy;
            closest_on_wall(starts, ends, j, qx, qy, &cx, &cy, &gx, &gy);
            const double dx = cx - qx, dy = cy - qy;
            const double dist = sqrt(dx * dx + dy * dy);
            if (!(dist < rng)) continue;
            const double length = sqrt(gx * gx + gy * gy);
            const double div = length > 0.0 ? length : 1.0;
            owner[k] = i;
            dq[2 * k] = dx;
            dq[2 * k + 1] = dy;
            reach[k] = clearance;
            dir[2 * k] = gy / div;
            dir[2 * k + 1] = -(gx / div);
            k++;
        }
        for (int64_t j = 0; j < nf; j++) {
            if (failed_ids[j] / swarm != ids[i] / swarm) continue;
            const double dx = failed_q[2 * j] - qx, dy = failed_q[2 * j + 1] - qy;
            const double dist = sqrt(dx * dx + dy * dy);
            if (!(dist < rng)) continue;
            owner[k] = i;
            dq[2 * k] = dx;
            dq[2 * k + 1] = dy;
            reach[k] = d_safe;
            dir[2 * k] = -1.0;
            dir[2 * k + 1] = 0.0;
            k++;
        }
    }
    return k;
}

/* The neighbour rows of a shard from the undirected edges (E x 2, i < j, lexicographic): first every
 * edge as (i -> j), then every edge as (j -> i), each kept when its source is in the shard (row_of >= 0).
 * So each owner's rows come as its j > i ascending, then its j < i ascending, whatever the shard.
 * Writes owner (the source's shard row), nbr_id (the target), dq = q[target] - q[source] and
 * dp = p[target] - p[source]; returns the row count (at most 2 E). */
int64_t pk_neighbours(int64_t ne, const int64_t *edges, const int64_t *row_of, const double *q, const double *p,
                      int64_t *owner, int64_t *nbr_id, double *dq, double *dp) {
    int64_t k = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int64_t e = 0; e < ne; e++) {
            const int64_t src = edges[2 * e + pass], dst = edges[2 * e + 1 - pass];
            const int64_t row = row_of[src];
            if (row < 0) continue;
            owner[k] = row;
            nbr_id[k] = dst;
            dq[2 * k] = q[2 * dst] - q[2 * src];
            dq[2 * k + 1] = q[2 * dst + 1] - q[2 * src + 1];
            dp[2 * k] = p[2 * dst] - p[2 * src];
            dp[2 * k + 1] = p[2 * dst + 1] - p[2 * src + 1];
            k++;
        }
    }
    return k;
}
