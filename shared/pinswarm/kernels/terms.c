/* Eq 3's pair terms, u^α and u^β (pinswarm.model.terms, pinswarm.components.controller).
 * One row function per term gives a pair's contribution; the *_pairs kernels return the rows, the
 * *_sum kernels sum them per owner in row order from 0.0, as np.bincount does. */
#include "common.h"

/* The constants of eqs 3-10, packed by pinswarm.kernels.model_constants in this order. */
enum { K_EPS, K_R_ALPHA, K_D_ALPHA, K_H, K_A, K_B, K_C_PHI, K_C1A, K_C2A, K_D_BETA, K_C1B, K_C2B, K_COUNT };

/* Bump ρ_h (eq 9): 0.5 (1 + cos(π (clip(x, h, 1) - h) / (1 - h))) on [0, 1], 0 elsewhere. */
static inline double bump(double x, double h) {
    if (!(x >= 0.0 && x <= 1.0)) return 0.0;
    return 0.5 * (1.0 + cos(3.141592653589793 * (np_clip(x, h, 1.0) - h) / (1.0 - h)));
}

/* Scalar σ₁ (eq 4, M = 1): x / hypot(1, x). */
static inline double sigma1(double x) { return x / hypot(1.0, x); }

/* φ (eq 7): 0.5 ((a + b) σ₁(x + c) + (a - b)). */
static inline double phi(double x, const double *k) {
    return 0.5 * ((k[K_A] + k[K_B]) * sigma1(x + k[K_C_PHI]) + (k[K_A] - k[K_B]));
}

/* ‖z‖_σ (eq 5, corrected), and root = sqrt(1 + ε‖z‖²) of its gradient n = z / root (eq 6). */
static inline double sigma_parts(double zx, double zy, double eps, double *root) {
    const double z2 = dot2(zx, zy, zx, zy);
    *root = sqrt(1.0 + eps * z2);
    return z2 / (*root + 1.0);
}

/* α row (eq 3, first line): c₁^α φ_α(s) n_ij + c₂^α a_ij dp, s = ‖dq‖_σ, a_ij = ρ_h(s / r_α),
 * φ_α(s) = a_ij φ(s - d_α) (eqs 6, 7, 10). */
static inline void alpha_row(const double *z, const double *v, const double *k, double *out) {
    double root;
    const double s = sigma_parts(z[0], z[1], k[K_EPS], &root);
    const double a_ij = bump(s / k[K_R_ALPHA], k[K_H]);
    const double g = k[K_C1A] * (a_ij * phi(s - k[K_D_ALPHA], k)), c = k[K_C2A] * a_ij;
    out[0] = g * (z[0] / root) + c * v[0];
    out[1] = g * (z[1] / root) + c * v[1];
}

/* Repulsion row of a broken pair (safe model): c₁^α min(φ_α(s), 0) n_ij. */
static inline void repulsion_row(const double *z, const double *k, double *out) {
    double root;
    const double s = sigma_parts(z[0], z[1], k[K_EPS], &root);
    const double g = k[K_C1A] * np_min(bump(s / k[K_R_ALPHA], k[K_H]) * phi(s - k[K_D_ALPHA], k), 0.0);
    out[0] = g * (z[0] / root);
    out[1] = g * (z[1] / root);
}

/* β row (eq 3, second line): c₁^β φ_β(s) n̂_ik + c₂^β b_ik dp̂, s = ‖dq̂‖_σ, b_ik = ρ_h(s / d_β),
 * φ_β(s) = b_ik (σ₁(s - d_β) - 1) (eqs 6, 8, 10). */
static inline void beta_row(const double *z, const double *v, const double *k, double *out) {
    double root;
    const double s = sigma_parts(z[0], z[1], k[K_EPS], &root);
    const double b_ik = bump(s / k[K_D_BETA], k[K_H]);
    const double g = k[K_C1B] * (b_ik * (sigma1(s - k[K_D_BETA]) - 1.0)), c = k[K_C2B] * b_ik;
    out[0] = g * (z[0] / root) + c * v[0];
    out[1] = g * (z[1] / root) + c * v[1];
}

/* term: 0 α, 1 repulsion (dp unused), 2 β. Rows (ne x 2) into out. */
void pk_pair_rows(int term, int64_t ne, const double *dq, const double *dp, const double *k, double *out) {
    for (int64_t e = 0; e < ne; e++) {
        if (term == 0) alpha_row(dq + 2 * e, dp + 2 * e, k, out + 2 * e);
        else if (term == 1) repulsion_row(dq + 2 * e, k, out + 2 * e);
        else beta_row(dq + 2 * e, dp + 2 * e, k, out + 2 * e);
    }
}

static inline void add_row(double *u, int64_t o, const double *row) {
    u[2 * o] += row[0];
    u[2 * o + 1] += row[1];
}

/* u (n x 2) = Σ per owner of the rows of term (0 α, 2 β) over the pairs with select[e] (every pair when
 * select is NULL); for α with repulse set, plus the separately summed repulsion rows of the pairs
 * outside select (scratch: n x 2). */
void pk_pair_sum(int term, int64_t n, int64_t ne, const int64_t *owner, const double *dq, const double *dp,
                 const uint8_t *select, int repulse, const double *k, double *u, double *scratch) {
    double row[2];
    for (int64_t i = 0; i < 2 * n; i++) u[i] = 0.0;
    for (int64_t e = 0; e < ne; e++) {
        if (select && !select[e]) continue;
        if (term == 0) alpha_row(dq + 2 * e, dp + 2 * e, k, row);
        else beta_row(dq + 2 * e, dp + 2 * e, k, row);
        add_row(u, owner[e], row);
    }
    if (term != 0 || !repulse || !select) return;
    for (int64_t i = 0; i < 2 * n; i++) scratch[i] = 0.0;
    for (int64_t e = 0; e < ne; e++) {
        if (select[e]) continue;
        repulsion_row(dq + 2 * e, k, row);
        add_row(scratch, owner[e], row);
    }
    for (int64_t i = 0; i < 2 * n; i++) u[i] += scratch[i];
}
