/* The CPython module _pk: one METH_FASTCALL wrapper per kernel, so a call costs about 0.1 µs plus
 * ~20 ns per argument (ctypes cost several µs, which outweighed a 10-agent tick's arithmetic).
 * Arguments are checked for kind, dtype size and C-contiguity (a wrong one raises TypeError naming
 * the kernel and the argument); sizes are the Python callers' (pinswarm.kernels and its users). */
#define PY_SSIZE_T_CLEAN
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <Python.h>
#include <numpy/arrayobject.h>
#include <stdarg.h>

#include "kernels.h"

/* fmt: one letter per argument: i int64, d double, F float64 array, L int64 array, B 1-byte array
 * (bool, uint8, int8); an array letter in lower case (f, l, b) also takes None (a NULL pointer). */
static int take(const char *name, PyObject *const *args, Py_ssize_t nargs, const char *fmt, ...) {
    const Py_ssize_t want = (Py_ssize_t)strlen(fmt);
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s: %zd arguments, expected %zd", name, nargs, want);
        return 0;
    }
    va_list ap;
    va_start(ap, fmt);
    for (Py_ssize_t a = 0; a < nargs; a++) {
        const char c = fmt[a];
        PyObject *o = args[a];
        if (c == 'i') {
            int64_t v = PyLong_AsLongLong(o);
            if (v == -1 && PyErr_Occurred()) goto fail;
            *va_arg(ap, int64_t *) = v;
        } else if (c == 'd') {
            double v = PyFloat_AsDouble(o);
            if (v == -1.0 && PyErr_Occurred()) goto fail;
            *va_arg(ap, double *) = v;
        } else {
            void **out = va_arg(ap, void **);
            if (o == Py_None && (c == 'f' || c == 'l' || c == 'b')) {
                *out = NULL;
                continue;
            }
            const int size = (c == 'F' || c == 'f' || c == 'L' || c == 'l') ? 8 : 1;
            const char kind = (c == 'F' || c == 'f') ? 'f' : 'i';
            if (!PyArray_Check(o) || !PyArray_IS_C_CONTIGUOUS((PyArrayObject *)o) ||
                PyArray_ITEMSIZE((PyArrayObject *)o) != size ||
                (kind == 'f') != (PyArray_DESCR((PyArrayObject *)o)->kind == 'f')) {
                PyErr_Format(PyExc_TypeError, "%s: argument %zd must be a C-contiguous %s array", name, a,
                             c == 'F' || c == 'f' ? "float64" : (size == 8 ? "int64" : "1-byte"));
                goto fail;
            }
            *out = PyArray_DATA((PyArrayObject *)o);
        }
    }
    va_end(ap);
    return 1;
fail:
    va_end(ap);
    return 0;
}

#define WRAP(fn) static PyObject *w_##fn(PyObject *self, PyObject *const *args, Py_ssize_t nargs)

WRAP(proximity_edges) {
    int64_t n, block, cap;
    double *q, r;
    uint8_t *active;
    int64_t *out;
    if (!take("proximity_edges", args, nargs, "iFbidiL", &n, &q, &active, &block, &r, &cap, &out)) return NULL;
    return PyLong_FromLongLong(pk_proximity_edges(n, q, active, block, r, cap, out));
}

WRAP(neighbours) {
    int64_t ne, *edges, *row_of, *owner, *nbr_id;
    double *q, *p, *dq, *dp;
    if (!take("neighbours", args, nargs, "iLLFFLLFF", &ne, &edges, &row_of, &q, &p, &owner, &nbr_id, &dq, &dp))
        return NULL;
    return PyLong_FromLongLong(pk_neighbours(ne, edges, row_of, q, p, owner, nbr_id, dq, dp));
}

WRAP(beta_agents) {
    int64_t n, mc, mw, *agent, *kind, *index;
    double *q, *p, *centers, *radii, *starts, *ends, r_prime, s_in, *q_hat, *p_hat;
    uint8_t *active, *inside;
    if (!take("beta_agents", args, nargs, "iFFbiFFiFFddLLLFFB", &n, &q, &p, &active, &mc, &centers, &radii, &mw,
              &starts, &ends, &r_prime, &s_in, &agent, &kind, &index, &q_hat, &p_hat, &inside))
        return NULL;
    return PyLong_FromLongLong(pk_beta_agents(n, q, p, active, mc, centers, radii, mw, starts, ends, r_prime,
                                              s_in, agent, kind, index, q_hat, p_hat, inside));
}

WRAP(sight_blocked) {
    int64_t ne, mw, mc;
    double *a, *b, *starts, *ends, *centers, *radii;
    uint8_t *out;
    if (!take("sight_blocked", args, nargs, "iFFiFFiFFB", &ne, &a, &b, &mw, &starts, &ends, &mc, &centers, &radii,
              &out))
        return NULL;
    pk_sight_blocked(ne, a, b, mw, starts, ends, mc, centers, radii, out);
    Py_RETURN_NONE;
}

WRAP(static_hazards) {
    int64_t n, mc, mw, nf, swarm, *ids, *failed_ids, *owner;
    double *q, *centers, *radii, *starts, *ends, *failed_q, rng, clearance, d_safe, *dq, *reach, *dir;
    uint8_t *active;
    if (!take("static_hazards", args, nargs, "iFLBiFFiFFiFLidddLFFF", &n, &q, &ids, &active, &mc, &centers, &radii,
              &mw, &starts, &ends, &nf, &failed_q, &failed_ids, &swarm, &rng, &clearance, &d_safe, &owner, &dq,
              &reach, &dir))
        return NULL;
    return PyLong_FromLongLong(pk_static_hazards(n, q, ids, active, mc, centers, radii, mw, starts, ends, nf,
                                                 failed_q, failed_ids, swarm, rng, clearance, d_safe, owner, dq,
                                                 reach, dir));
}

WRAP(pair_rows) {
    int64_t term, ne;
    double *dq, *dp, *k, *out;
    if (!take("pair_rows", args, nargs, "iiFFFF", &term, &ne, &dq, &dp, &k, &out)) return NULL;
    pk_pair_rows((int)term, ne, dq, dp, k, out);
    Py_RETURN_NONE;
}

WRAP(pair_sum) {
    int64_t term, n, ne, repulse, *owner;
    double *dq, *dp, *k, *u, *scratch;
    uint8_t *select;
    if (!take("pair_sum", args, nargs, "iiiLFFbiFFf", &term, &n, &ne, &owner, &dq, &dp, &select, &repulse, &k, &u,
              &scratch))
        return NULL;
    pk_pair_sum((int)term, n, ne, owner, dq, dp, select, (int)repulse, k, u, scratch);
    Py_RETURN_NONE;
}

WRAP(min_accel) {
    int64_t n;
    double *s, *v, *reach, *brake, dt, *out;
    if (!take("min_accel", args, nargs, "iFFFFdF", &n, &s, &v, &reach, &brake, &dt, &out)) return NULL;
    pk_min_accel(n, s, v, reach, brake, dt, out);
    Py_RETURN_NONE;
}

WRAP(barrier_rows) {
    int64_t nk, *owner, *nbr_id, *ids;
    double *dq, *dp, *reach, reach_scalar, *fallback, brake, dt, share, *g, *h;
    if (!take("barrier_rows", args, nargs, "iFFfdfLlldddFF", &nk, &dq, &dp, &reach, &reach_scalar, &fallback, &owner,
              &nbr_id, &ids, &brake, &dt, &share, &g, &h))
        return NULL;
    pk_barrier_rows(nk, dq, dp, reach, reach_scalar, fallback, owner, nbr_id, ids, brake, dt, share, g, h);
    Py_RETURN_NONE;
}

WRAP(speed_rows) {
    int64_t n, *owner;
    double *p, v_row, dt, *g, *h;
    if (!take("speed_rows", args, nargs, "iFddLFF", &n, &p, &v_row, &dt, &owner, &g, &h)) return NULL;
    return PyLong_FromLongLong(pk_speed_rows(n, p, v_row, dt, owner, g, h));
}

WRAP(solve_qp) {
    int64_t m, w;
    double *u_nom, *g, *h, u_max, *u, *rg, *rh;
    uint8_t *valid, *ok;
    if (!take("solve_qp", args, nargs, "iiFFFBdFBFF", &m, &w, &u_nom, &g, &h, &valid, &u_max, &u, &ok, &rg, &rh))
        return NULL;
    pk_solve_qp(m, w, u_nom, g, h, valid, u_max, u, ok, rg, rh);
    Py_RETURN_NONE;
}

WRAP(filter) {
    int64_t n, nk, *owner;
    double *u_nom, *g, *h, u_max, *u;
    uint8_t *active;
    int8_t *mode;
    if (!take("filter", args, nargs, "iFbiLFFdFB", &n, &u_nom, &active, &nk, &owner, &g, &h, &u_max, &u, &mode))
        return NULL;
    return PyLong_FromLong(pk_filter(n, u_nom, active, nk, owner, g, h, u_max, u, mode));
}

WRAP(merge_tables) {
    int64_t n_msgs, *recipient_start, *recipients, *entry_start, *ids, *stamps, *row_of, block, *table_stamp;
    double *q, *p, *table_q, *table_p;
    uint8_t *ok;
    if (!take("merge_tables", args, nargs, "iLLBLLLFFLiLFF", &n_msgs, &recipient_start, &recipients, &ok,
              &entry_start, &ids, &stamps, &q, &p, &row_of, &block, &table_stamp, &table_q, &table_p))
        return NULL;
    pk_merge_tables(n_msgs, recipient_start, recipients, ok, entry_start, ids, stamps, q, p, row_of, block,
                    table_stamp, table_q, table_p);
    Py_RETURN_NONE;
}

#define ENTRY(fn) {#fn, (PyCFunction)(void (*)(void))w_##fn, METH_FASTCALL, NULL}
static PyMethodDef methods[] = {
    ENTRY(proximity_edges), ENTRY(neighbours), ENTRY(beta_agents), ENTRY(sight_blocked), ENTRY(static_hazards),
    ENTRY(pair_rows),       ENTRY(pair_sum),   ENTRY(min_accel),   ENTRY(barrier_rows),  ENTRY(speed_rows),
    ENTRY(solve_qp),        ENTRY(filter),     ENTRY(merge_tables), {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_pk", "pinswarm's compiled tick kernels", -1, methods};

PyMODINIT_FUNC PyInit__pk(void) {
    import_array();
    return PyModule_Create(&module);
}
