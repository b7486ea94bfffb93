/* The kernels' prototypes (each documented at its definition), for module.c. */
#ifndef PINSWARM_KERNELS_H
#define PINSWARM_KERNELS_H
#include <stdint.h>

int64_t pk_proximity_edges(int64_t n, const double *q, const uint8_t *active, int64_t block, double r,
                           int64_t cap, int64_t *out);
int64_t pk_neighbours(int64_t ne, const int64_t *edges, const int64_t *row_of, const double *q, const double *p,
                      int64_t *owner, int64_t *nbr_id, double *dq, double *dp);
int64_t pk_beta_agents(int64_t n, const double *q, const double *p, const uint8_t *active, int64_t mc,
                       const double *centers, const double *radii, int64_t mw, const double *starts,
                       const double *ends, double r_prime, double s_in, int64_t *agent, int64_t *kind,
                       int64_t *index, double *q_hat, double *p_hat, uint8_t *inside);
void pk_sight_blocked(int64_t ne, const double *a, const double *b, int64_t mw, const double *starts,
                      const double *ends, int64_t mc, const double *centers, const double *radii, uint8_t *out);
int64_t pk_static_hazards(int64_t n, const double *q, const int64_t *ids, const uint8_t *active, int64_t mc,
                          const double *centers, const double *radii, int64_t mw, const double *starts,
                          const double *ends, int64_t nf, const double *failed_q, const int64_t *failed_ids,
                          int64_t swarm, double rng, double clearance, double d_safe, int64_t *owner, double *dq,
                          double *reach, double *dir);
void pk_pair_rows(int term, int64_t ne, const double *dq, const double *dp, const double *k, double *out);
void pk_pair_sum(int term, int64_t n, int64_t ne, const int64_t *owner, const double *dq, const double *dp,
                 const uint8_t *select, int repulse, const double *k, double *u, double *scratch);
void pk_min_accel(int64_t n, const double *s, const double *v, const double *reach, const double *brake, double dt,
                  double *out);
void pk_barrier_rows(int64_t nk, const double *dq, const double *dp, const double *reach, double reach_scalar,
                     const double *fallback, const int64_t *owner, const int64_t *nbr_id, const int64_t *ids,
                     double brake, double dt, double share, double *g, double *h);
int64_t pk_speed_rows(int64_t n, const double *p, double v_row, double dt, int64_t *owner, double *g, double *h);
void pk_solve_qp(int64_t m, int64_t w, const double *u_nom, const double *g, const double *h, const uint8_t *valid,
                 double u_max, double *u, uint8_t *ok, double *rg, double *rh);
int pk_filter(int64_t n, const double *u_nom, const uint8_t *active, int64_t nk, const int64_t *owner,
              const double *g, const double *h, double u_max, double *u, int8_t *mode);
void pk_merge_tables(int64_t n_msgs, const int64_t *recipient_start, const int64_t *recipients, const uint8_t *ok,
                     const int64_t *entry_start, const int64_t *ids, const int64_t *stamps, const double *q,
                     const double *p, const int64_t *row_of, int64_t block, int64_t *table_stamp,
                     double *table_q, double *table_p);
#endif
