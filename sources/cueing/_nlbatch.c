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
 * (about 1 to 3 microseconds each) is what this removes. All state lives in one float64
 * array owned by Python (copies and pickles of the model stay plain numpy), the constants
 * and the tables in two more.
 *
 * Layout (all float64):
 *   con: [k, Z, Kmax, n_u, 0...] header of 8, then uidx[n_u], W[(kZ)^2], amax[k], inv_dalpha[k],
 *        last_interval[k], norms[4k] (|R_1|, |A|, sqrt(n), |S|)
 *   ws:  z[kZ], zn[kZ], diag[4k] (alpha, energy, residual, iterations per mode), stats[3k],
 *        has_stats[k], fresh[1], T[k Z^2]
 *   tT:  [k][Kmax][4][Z^2]      tS: [k][Kmax][13][3]
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define HDR 8
#define NPOW_T 4
#define NPOW_S 13
#define MAXK 8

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
    const long k = (long)con[0], Z = (long)con[1], Kmax = (long)con[2], n_u = (long)con[3];
    const long kZ = k * Z, ZZ = Z * Z;
    const double *uidx = con + HDR;
    const double *W = uidx + n_u;
    const double *amax = W + kZ * kZ, *inv = amax + k, *last = inv + k, *norms = last + k;
    double *z = ws, *zn = ws + kZ, *diag = zn + kZ, *stats = diag + 4 * k, *has = stats + 3 * k;
    double *fresh = has + k, *T = fresh + 1;
    if (k < 1 || k > MAXK || bcon.len / 8 < HDR + n_u + kZ * kZ + 7 * k ||
        bws.len / 8 < 2 * kZ + 8 * k + 1 + k * ZZ ||
        bt.len / 8 < k * Kmax * NPOW_T * ZZ || bs.len / 8 < k * Kmax * NPOW_S * 3) {
        PyErr_SetString(PyExc_ValueError, "step: arrays too small for the layout in con");
        goto done;
    }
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
        z[(long)uidx[j]] = x;
    }
    Py_DECREF(u);

    for (long i = 0; i < k; ++i) {
        const double *zi = z + i * Z;
        /* eq. 5.7: the block i of the block-diagonal W */
        double a = 0.0;
        for (long p = 0; p < Z; ++p) {
            const double *row = W + (i * Z + p) * kZ + i * Z;
            double acc = 0.0;
            for (long q = 0; q < Z; ++q) acc += row[q] * zi[q];
            a += zi[p] * acc;
        }
        if (!(a > 0.0)) a = 0.0;  /* also NaN: the table's end, as the numpy path's maximum */
        if (a > amax[i]) a = amax[i];
        double *d = diag + 4 * i;
        if (a != d[0] || fresh[0] != 0.0) {
            double r = a * inv[i];
            long kk = (long)r;
            if (kk > (long)last[i]) kk = (long)last[i];
            if (kk < 0) kk = 0;
            double s = r - (double)kk, pw[NPOW_S];
            pw[0] = 1.0;
            for (int j = 1; j < NPOW_S; ++j) pw[j] = pw[j - 1] * s;
            const double *Tc = tT + ((i * Kmax + kk) * NPOW_T) * ZZ;
            double *Ti = T + i * ZZ;
            for (long e = 0; e < ZZ; ++e)
                Ti[e] = Tc[e] + s * (Tc[ZZ + e] + s * (Tc[2 * ZZ + e] + s * Tc[3 * ZZ + e]));
            const double *Sc = tS + ((i * Kmax + kk) * NPOW_S) * 3;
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
                double c = 2.0 * (a - d[0]);
                double e2 = sp[0] - 2.0 * c * sp[1] + c * c * sp[2];
                energy = 0.5 * (e2 > 0.0 ? e2 : 0.0);
            }
            const double *nm = norms + 4 * i;
            double nP = st[2] > 0.0 ? sqrt(st[2]) : 0.0;
            double den = nm[0] + 2.0 * (nm[1] + a * nm[2]) * nP + nm[3] * st[2];
            d[1] = energy;
            d[2] = den > 0.0 ? sqrt(st[0]) / den : 0.0;
            d[0] = a;
            sp[0] = st[0]; sp[1] = st[1]; sp[2] = st[2];
            has[i] = 1.0;
        } else {
            d[1] = 0.0;
        }
        d[3] = 0.0;
    }
    fresh[0] = 0.0;
    for (long i = 0; i < k; ++i) {
        const double *Ti = T + i * ZZ, *zi = z + i * Z;
        double *o = zn + i * Z;
        for (long p = 0; p < Z; ++p) {
            const double *row = Ti + p * Z;
            double acc = 0.0;
            for (long q = 0; q < Z; ++q) acc += row[q] * zi[q];
            o[p] = acc;
        }
    }
    memcpy(z, zn, (size_t)kZ * sizeof(double));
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
