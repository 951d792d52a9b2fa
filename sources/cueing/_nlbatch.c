/*
 * The on-line step of the nonlinear optimal washout's table solver, four modes together, in C.
 *
 * The same computation as the numpy path of cuesim.models.cueing.nonlinear._TableBatch (which
 * stays the reference and the fallback; a test holds the two equal to round-off): per mode
 *
 *   alpha = z' W z clipped to [0, alpha_max]                       (eq. 5.7, one quadratic form)
 *   when alpha changed: s = local coordinate of alpha in the table,
 *       T      = sum_{j<4}  s^j T_j[interval]    (the closed-loop step matrix, cubic in s)
 *       stats  = sum_{j<13} s^j S_j[interval]    (|G(P)|^2, <G(P),P>, |P|^2: degree 12, 9, 6)
 *       energy = |G(P_prev) - 2 dalpha P_prev|^2 / 2 from the previous stats (eq. 5.8 is affine)
 *       residual = |G(P)| / (|R_1| + 2 |A_a| |P| + |S| |P|^2)
 *   z <- T z
 *
 * Python calls it once per step; the per-call overhead of a dozen small numpy operations
 * (about 1 to 3 microseconds each) is what this removes, and the data it reads is kept small
 * (each mode's own matrices, no padding): between two steps the rest of a simulation (JSBSim,
 * the other models) evicts it from the caches, so every byte read is a byte fetched again.
 * All state lives in one float64 array owned by Python (copies and pickles of the model stay
 * plain numpy), the constants and the tables in three more.
 *
 * Layout (all float64; integers stored as doubles):
 *   con: header [k, n_u, 0...] of 8; per mode 8 integers (z offset, nr, m, rc = nr + m, offset
 *        of W in con, of T in ws, of its tT table, of its tS table); uidx[n_u]; per mode
 *        amax, inv_dalpha, last_interval, |R_1|, |A|, sqrt(n), |S|; the W blocks (Z_i^2,
 *        Z_i = nr + 2m, over the mode's z = (x_r, u_A, u_s))
 *   ws:  z (the modes' z_i one after another), diag[4k] (alpha, energy, residual, iterations),
 *        stats[3k], has_stats[k], fresh[1], scratch[rc_max], then the evaluated step matrices
 *        T_i (rc_i^2: (x_r, u_A) -> (x_r', u_s'))
 *   tT:  per mode [K_i][4][rc_i^2]      tS: per mode [K_i][13][3]
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define HDR 8
#define PER_MODE 8
#define CONSTS 7
#define NPOW_T 4
#define NPOW_S 13
#define MAXK 8
#define MAXRC 64

static int get_buffer(PyObject *obj, Py_buffer *view, int writable, const char *name) {
    if (PyObject_GetBuffer(obj, view, (writable ? PyBUF_WRITABLE : 0) | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0) {
        PyErr_Format(PyExc_TypeError, "%s must be a contiguous float64 array", name);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *nl_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "step(ws, con, tT, tS, u) takes 5 arguments");
        return NULL;
    }
    Py_buffer bws, bcon, bt, bs;
    if (get_buffer(args[0], &bws, 1, "ws") < 0) return NULL;
    if (get_buffer(args[1], &bcon, 0, "con") < 0) { PyBuffer_Release(&bws); return NULL; }
    if (get_buffer(args[2], &bt, 0, "tT") < 0) { PyBuffer_Release(&bws); PyBuffer_Release(&bcon); return NULL; }
    if (get_buffer(args[3], &bs, 0, "tS") < 0) {
        PyBuffer_Release(&bws); PyBuffer_Release(&bcon); PyBuffer_Release(&bt); return NULL;
    }
    PyObject *result = NULL;
    double *ws = (double *)bws.buf;
    const double *con = (const double *)bcon.buf;
    const double *tT = (const double *)bt.buf, *tS = (const double *)bs.buf;
    const Py_ssize_t n_ws = bws.len / 8, n_con = bcon.len / 8, n_tT = bt.len / 8, n_tS = bs.len / 8;
    const long k = n_con >= HDR ? (long)con[0] : 0, n_u = n_con >= HDR ? (long)con[1] : 0;
    const double *modes = con + HDR, *uidx = modes + PER_MODE * k, *cst = uidx + n_u;
    long zlen = 0, rcmax = 0;
    int ok = k >= 1 && k <= MAXK && n_con >= HDR + (PER_MODE + CONSTS) * k + n_u;
    for (long i = 0; ok && i < k; ++i) {
        const double *md = modes + PER_MODE * i;
        long zo = (long)md[0], nr = (long)md[1], m = (long)md[2], rc = (long)md[3], Zi = nr + 2 * m;
        long K = (long)cst[CONSTS * i + 2] + 1;
        ok = rc == nr + m && rc <= MAXRC && zo >= 0 && (long)md[4] + Zi * Zi <= n_con && (long)md[5] >= 0 &&
             (long)md[5] + rc * rc <= n_ws && (long)md[6] + K * NPOW_T * rc * rc <= n_tT &&
             (long)md[7] + K * NPOW_S * 3 <= n_tS;
        if (zo + Zi > zlen) zlen = zo + Zi;
        if (rc > rcmax) rcmax = rc;
    }
    if (!ok || n_ws < zlen + 8 * k + 1 + rcmax) {
        PyErr_SetString(PyExc_ValueError, "step: arrays too small for the layout in con");
        goto done;
    }
    double *z = ws, *diag = ws + zlen, *stats = diag + 4 * k, *has = stats + 3 * k, *fresh = has + k;
    double *scratch = fresh + 1;
    PyObject *u = PySequence_Fast(args[4], "u must be a sequence");
    if (u == NULL) goto done;
    if (PySequence_Fast_GET_SIZE(u) != n_u) {
        PyErr_Format(PyExc_ValueError, "u must have %ld values", n_u);
        Py_DECREF(u);
        goto done;
    }
    PyObject **items = PySequence_Fast_ITEMS(u);
    for (long j = 0; j < n_u; ++j) {
        double x = PyFloat_AsDouble(items[j]);
        if (x == -1.0 && PyErr_Occurred()) { Py_DECREF(u); goto done; }
        long at = (long)uidx[j];
        if (at < 0 || at >= zlen) { PyErr_SetString(PyExc_ValueError, "step: input slot out of range"); Py_DECREF(u); goto done; }
        z[at] = x;
    }
    Py_DECREF(u);

    for (long i = 0; i < k; ++i) {
        const double *md = modes + PER_MODE * i, *c = cst + CONSTS * i;
        const long nr = (long)md[1], m = (long)md[2], rc = (long)md[3], Zi = nr + 2 * m;
        double *zi = z + (long)md[0];
        const double *W = con + (long)md[4];
        double *Ti = ws + (long)md[5];
        /* eq. 5.7 as one quadratic form over the mode's z */
        double a = 0.0;
        for (long p = 0; p < Zi; ++p) {
            const double *row = W + p * Zi;
            double acc = 0.0;
            for (long q = 0; q < Zi; ++q) acc += row[q] * zi[q];
            a += zi[p] * acc;
        }
        if (!(a > 0.0)) a = 0.0;  /* also NaN */
        if (a > c[0]) a = c[0];
        double *d = diag + 4 * i;
        if (a != d[0] || fresh[0] != 0.0) {
            double r = a * c[1];
            long kk = (long)r;
            if (kk > (long)c[2]) kk = (long)c[2];
            if (kk < 0) kk = 0;
            double s = r - (double)kk, pw[NPOW_S];
            pw[0] = 1.0;
            for (int j = 1; j < NPOW_S; ++j) pw[j] = pw[j - 1] * s;
            const long rr = rc * rc;
            const double *Tc = tT + (long)md[6] + kk * NPOW_T * rr;
            for (long e = 0; e < rr; ++e)
                Ti[e] = Tc[e] + s * (Tc[rr + e] + s * (Tc[2 * rr + e] + s * Tc[3 * rr + e]));
            const double *Sc = tS + (long)md[7] + kk * NPOW_S * 3;
            double st[3] = {0.0, 0.0, 0.0};
            for (int j = 0; j < NPOW_S; ++j) {
                st[0] += pw[j] * Sc[3 * j];
                st[1] += pw[j] * Sc[3 * j + 1];
                st[2] += pw[j] * Sc[3 * j + 2];
            }
            if (st[0] < 0.0) st[0] = 0.0;  /* a round-off below zero of a square */
            double *sp = stats + 3 * i;
            double energy = 0.0;
            if (has[i] != 0.0) {
                double cc = 2.0 * (a - d[0]);
                double e2 = sp[0] - 2.0 * cc * sp[1] + cc * cc * sp[2];
                energy = 0.5 * (e2 > 0.0 ? e2 : 0.0);
            }
            double nP = st[2] > 0.0 ? sqrt(st[2]) : 0.0;
            double den = c[3] + 2.0 * (c[4] + a * c[5]) * nP + c[6] * st[2];
            d[1] = energy;
            d[2] = den > 0.0 ? sqrt(st[0]) / den : 0.0;
            d[0] = a;
            sp[0] = st[0]; sp[1] = st[1]; sp[2] = st[2];
            has[i] = 1.0;
        } else {
            d[1] = 0.0;
        }
        d[3] = 0.0;
        /* (x_r, u_A) -> (x_r', u_s'): x_r' in place of x_r, u_s' after u_A (kept) */
        for (long p = 0; p < rc; ++p) {
            const double *row = Ti + p * rc;
            double acc = 0.0;
            for (long q = 0; q < rc; ++q) acc += row[q] * zi[q];
            scratch[p] = acc;
        }
        memcpy(zi, scratch, (size_t)nr * sizeof(double));
        memcpy(zi + nr + m, scratch + nr, (size_t)m * sizeof(double));
    }
    fresh[0] = 0.0;
    Py_INCREF(Py_None);
    result = Py_None;
done:
    PyBuffer_Release(&bws);
    PyBuffer_Release(&bcon);
    PyBuffer_Release(&bt);
    PyBuffer_Release(&bs);
    return result;
}

static PyMethodDef nl_methods[] = {
    {"step", (PyCFunction)(void (*)(void))nl_step, METH_FASTCALL,
     "step(ws, con, tT, tS, u): one step of the batched table solver (module docstring)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef nl_module = {
    PyModuleDef_HEAD_INIT, "_nlbatch",
    "The nonlinear washout's batched table step in C (see cuesim.models.cueing.nonlinear).", -1, nl_methods,
};

PyMODINIT_FUNC PyInit__nlbatch(void) { return PyModule_Create(&nl_module); }
