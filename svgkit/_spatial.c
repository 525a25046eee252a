/* svgkit._core.polylines_near: svgkit.scenes.spatial.PolylineIndex.query in one call.
 *
 * The same cells, the same inner-cell shortcut and the same point-to-segment arithmetic,
 * operation for operation as the numpy reference writes it (built without contraction), so
 * the answer is the reference's to the last bit of every comparison. */

#include "_core.h"

#include <math.h>
#include <string.h>

static Py_ssize_t lower_bound(const int64_t *k, Py_ssize_t n, int64_t v) {
    Py_ssize_t lo = 0, hi = n;
    while (lo < hi) { Py_ssize_t mid = lo + (hi - lo) / 2; if (k[mid] < v) lo = mid + 1; else hi = mid; }
    return lo;
}

static Py_ssize_t upper_bound(const int64_t *k, Py_ssize_t n, int64_t v) {
    Py_ssize_t lo = 0, hi = n;
    while (lo < hi) { Py_ssize_t mid = lo + (hi - lo) / 2; if (k[mid] <= v) lo = mid + 1; else hi = mid; }
    return lo;
}

const char svgk_polylines_near_doc[] =
    "polylines_near(keys, a, b, owner, size, cx, cy, radius, reach, cell) -> int64 bytes\n\n"
    "PolylineIndex.query's answer (sorted polyline indices) from its arrays: keys [m] int64,\n"
    "a, b [m, 2] float64, owner [m] int64.";

PyObject *svgk_polylines_near(PyObject *self, PyObject *args) {
    Py_buffer kb, ab_, bb, ob;
    Py_ssize_t size;
    double cx, cy, radius, reach, c;
    if (!PyArg_ParseTuple(args, "y*y*y*y*nddddd", &kb, &ab_, &bb, &ob, &size, &cx, &cy, &radius, &reach, &c))
        return NULL;
    PyObject *result = NULL;
    unsigned char *found = NULL;
    int64_t *out = NULL;
    const int64_t *keys = kb.buf, *owner = ob.buf;
    const double *A = ab_.buf, *B = bb.buf;
    Py_ssize_t m = kb.len / (Py_ssize_t)sizeof(int64_t);
    if (ab_.len != 16 * m || bb.len != 16 * m || ob.len != 8 * m || size < 0 || !(c > 0)) {
        PyErr_SetString(PyExc_ValueError, "polylines_near: inconsistent arrays");
        goto done;
    }
    found = PyMem_Calloc((size_t)size + 1, 1);
    if (!found) { PyErr_NoMemory(); goto done; }
    const int64_t SHIFT = (int64_t)1 << 32;
    double r = radius + reach;
    int64_t c0 = (int64_t)floor((cx - r) / c), c1 = (int64_t)floor((cx + r) / c);
    int64_t j0 = (int64_t)floor((cy - r) / c), j1 = (int64_t)floor((cy + r) / c);
    double r_in = radius - reach, rr = radius * radius;
    for (int64_t col = c0; col <= c1; col++) {
        double e0 = fabs((double)col * c - cx), e1 = fabs((double)(col + 1) * c - cx);
        double dx_far = e0 > e1 ? e0 : e1;
        double room = r_in * r_in - dx_far * dx_far;
        int64_t i_lo = 1, i_hi = 0;
        if (room > 0 && r_in > 0) {
            double half = sqrt(room);
            i_lo = (int64_t)ceil((cy - half) / c);
            i_hi = (int64_t)floor((cy + half) / c) - 1;
        }
        int has_inner = i_hi >= i_lo;
        if (has_inner) {
            Py_ssize_t lo = lower_bound(keys, m, col * SHIFT + i_lo), hi = upper_bound(keys, m, col * SHIFT + i_hi);
            for (Py_ssize_t s = lo; s < hi; s++) {
                int64_t o = owner[s];
                if (o >= 0 && o < size) found[o] = 1;
            }
        }
        int64_t ring[2][2] = {{j0, has_inner ? i_lo - 1 : j1}, {i_hi + 1, j1}};
        for (int part = 0; part < 1 + has_inner; part++) {
            if (ring[part][1] < ring[part][0]) continue;
            Py_ssize_t lo = lower_bound(keys, m, col * SHIFT + ring[part][0]);
            Py_ssize_t hi = upper_bound(keys, m, col * SHIFT + ring[part][1]);
            for (Py_ssize_t s = lo; s < hi; s++) {
                int64_t o = owner[s];
                if (o < 0 || o >= size || found[o]) continue;
                double ax = A[2 * s], ay = A[2 * s + 1];
                double abx = B[2 * s] - ax, aby = B[2 * s + 1] - ay;
                double denom = abx * abx + aby * aby;
                double t = ((cx - ax) * abx + (cy - ay) * aby) / (denom > 0 ? denom : 1.0);
                t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
                double dx = ax + t * abx - cx, dy = ay + t * aby - cy;
                if (dx * dx + dy * dy <= rr) found[o] = 1;
            }
        }
    }
    Py_ssize_t n = 0;
    for (Py_ssize_t i = 0; i < size; i++) n += found[i];
    out = PyMem_Malloc((size_t)(n + 1) * sizeof(int64_t));
    if (!out) { PyErr_NoMemory(); goto done; }
    n = 0;
    for (Py_ssize_t i = 0; i < size; i++) if (found[i]) out[n++] = i;
    result = PyBytes_FromStringAndSize((const char *)out, n * (Py_ssize_t)sizeof(int64_t));
done:
    PyMem_Free(found);
    PyMem_Free(out);
    PyBuffer_Release(&kb);
    PyBuffer_Release(&ab_);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&ob);
    return result;
}
