/* svgkit._core.track_windows: svgkit.scenes.windows.track_windows in one call.
 *
 * The reference (windows._reference) is a dozen numpy passes over the track table; this is
 * one pass per job with the same arithmetic, operation for operation (built without
 * contraction): the frame of a point is found as searchsorted + nearest-neighbour + the
 * tolerance, the city -> frame map is (a x + c y) + e, coordinates are rounded to float32
 * when placed, a later point on a frame overwrites an earlier one, the agent distance is
 * float32 hypot and the agent order a stable sort with NaN last, as numpy's. */

#include "_core.h"

#include <math.h>
#include <string.h>

/* numpy's order for a stable sort: NaN after every number. */
static int less_nan_last(float a, float b) { return a < b || (isnan(b) && !isnan(a)); }

static Py_ssize_t frame_of(const double *frames, Py_ssize_t F, double t, double tol) {
    Py_ssize_t lo = 0, hi = F;  /* searchsorted(frames, t, "left") */
    while (lo < hi) { Py_ssize_t mid = lo + (hi - lo) / 2; if (frames[mid] < t) lo = mid + 1; else hi = mid; }
    Py_ssize_t a = lo - 1 < 0 ? 0 : lo - 1, b = lo < F - 1 ? lo : F - 1;
    Py_ssize_t i = fabs(frames[a] - t) <= fabs(frames[b] - t) ? a : b;
    return fabs(frames[i] - t) <= tol ? i : -1;
}

const char svgk_track_windows_doc[] =
    "track_windows(track, ts, xy, frames, (a, b, c, d, e, f), n_tracks, focal, observed, T, H, N, tol,\n"
    "              hist, hist_mask, fut, fut_mask, agents, agents_mask, chosen) -> (n_obs, n_chosen)\n\n"
    "svgkit.scenes.windows.track_windows into zeroed output buffers: track [n] int64, ts [n] and\n"
    "xy [n, 2] float64, frames [F] float64; hist [T, 2] f32, hist_mask [T] bool, fut [H, 2] f32,\n"
    "fut_mask [H] bool, agents [N, T, 2] f32, agents_mask [N, T] bool, chosen [N] int64.";

PyObject *svgk_track_windows(PyObject *self, PyObject *args) {
    Py_buffer tb, sb, xb, fb, hb, hmb, ub, umb, ab, amb, cb;
    double A, B, C, D, E, Fo, tol;
    Py_ssize_t n_tracks, focal, observed, T, H, N;
    if (!PyArg_ParseTuple(args, "y*y*y*y*(dddddd)nnnnnndw*w*w*w*w*w*w*", &tb, &sb, &xb, &fb, &A, &B, &C, &D, &E,
                          &Fo, &n_tracks, &focal, &observed, &T, &H, &N, &tol, &hb, &hmb, &ub, &umb, &ab, &amb, &cb))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t *idx = NULL, *row = NULL, *counts = NULL, *owner = NULL;  /* owner: the track of each grid row */
    float *grid = NULL;
    unsigned char *seen = NULL;
    Py_ssize_t *cand = NULL;
    float *dist = NULL;
    const int64_t *track = tb.buf;
    const double *ts = sb.buf, *xy = xb.buf, *frames = fb.buf;
    Py_ssize_t n = tb.len / 8, F = fb.len / 8;
    float *hist = hb.buf, *fut = ub.buf, *agents = ab.buf;
    unsigned char *hist_mask = hmb.buf, *fut_mask = umb.buf, *agents_mask = amb.buf;
    int64_t *chosen = cb.buf;
    if (sb.len != 8 * n || xb.len != 16 * n || F < 1 || n_tracks < 0 || T < 0 || H < 0 || N < 0 ||
        hb.len != 8 * T || hmb.len != T || ub.len != 8 * H || umb.len != H || ab.len != 8 * N * T ||
        amb.len != N * T || cb.len != 8 * N) {
        PyErr_SetString(PyExc_ValueError, "track_windows: inconsistent arrays");
        goto done;
    }
    for (Py_ssize_t p = 0; p < n; p++)
        if (track[p] < 0 || track[p] >= n_tracks) {
            PyErr_SetString(PyExc_ValueError, "track_windows: a track index out of range");
            goto done;
        }
    Py_ssize_t start = observed - T, lo_obs = start > 0 ? start : 0, n_obs = 0;
    idx = PyMem_Malloc(sizeof(Py_ssize_t) * (size_t)(n + 1));
    counts = PyMem_Calloc((size_t)n_tracks + 1, sizeof(Py_ssize_t));
    row = PyMem_Malloc(sizeof(Py_ssize_t) * ((size_t)n_tracks + 1));
    owner = PyMem_Malloc(sizeof(Py_ssize_t) * ((size_t)n_tracks + 1));
    if (!idx || !counts || !row || !owner) { PyErr_NoMemory(); goto done; }
    for (Py_ssize_t p = 0; p < n; p++) {
        idx[p] = frame_of(frames, F, ts[p], tol);
        counts[track[p]]++;
    }
    /* The focal track, in table order (a later point on a frame wins). */
    for (Py_ssize_t p = 0; p < n; p++) {
        if (track[p] != focal) continue;
        Py_ssize_t i = idx[p];
        if (i < 0) continue;
        if (i >= lo_obs && i < observed) n_obs++;
        double x = xy[2 * p], y = xy[2 * p + 1];
        float fx = (float)(A * x + C * y + E), fy = (float)(B * x + D * y + Fo);
        Py_ssize_t k = i - start;
        if (k >= 0 && k < T) { hist[2 * k] = fx; hist[2 * k + 1] = fy; hist_mask[k] = 1; }
        k = i - observed;
        if (k >= 0 && k < H) { fut[2 * k] = fx; fut[2 * k + 1] = fy; fut_mask[k] = 1; }
    }
    /* The other tracks with any point, in table order, each a row of the grid. */
    Py_ssize_t n_others = 0;
    for (Py_ssize_t k = 0; k < n_tracks; k++) {
        row[k] = (k != focal && counts[k]) ? n_others : -1;
        if (row[k] >= 0) owner[n_others++] = k;
    }
    Py_ssize_t n_chosen = 0;
    if (n_others && T > 0) {
        grid = PyMem_Calloc((size_t)(n_others * T * 2), sizeof(float));
        seen = PyMem_Calloc((size_t)(n_others * T), 1);
        cand = PyMem_Malloc(sizeof(Py_ssize_t) * (size_t)n_others);
        dist = PyMem_Malloc(sizeof(float) * (size_t)n_others);
        if (!grid || !seen || !cand || !dist) { PyErr_NoMemory(); goto done; }
        for (Py_ssize_t p = 0; p < n; p++) {
            Py_ssize_t r = row[track[p]], i = idx[p], k = i - start;
            if (r < 0 || i < 0 || k < 0 || k >= T) continue;
            double x = xy[2 * p], y = xy[2 * p + 1];
            grid[2 * (r * T + k)] = (float)(A * x + C * y + E);
            grid[2 * (r * T + k) + 1] = (float)(B * x + D * y + Fo);
            seen[r * T + k] = 1;
        }
        Py_ssize_t m = 0;
        for (Py_ssize_t r = 0; r < n_others; r++) {
            Py_ssize_t k = T - 1;
            while (k >= 0 && !seen[r * T + k]) k--;
            if (k < 0) continue;
            float d = hypotf(grid[2 * (r * T + k)], grid[2 * (r * T + k) + 1]);
            Py_ssize_t j = m++;  /* stable insertion: move past every later-sorting entry */
            while (j > 0 && less_nan_last(d, dist[j - 1])) { dist[j] = dist[j - 1]; cand[j] = cand[j - 1]; j--; }
            dist[j] = d;
            cand[j] = r;
        }
        n_chosen = m < N ? m : N;
        for (Py_ssize_t j = 0; j < n_chosen; j++) {
            Py_ssize_t r = cand[j];
            memcpy(agents + 2 * j * T, grid + 2 * r * T, sizeof(float) * 2 * (size_t)T);
            memcpy(agents_mask + j * T, seen + r * T, (size_t)T);
            chosen[j] = owner[r];
        }
    }
    result = Py_BuildValue("nn", n_obs, n_chosen);
done:
    PyMem_Free(idx);
    PyMem_Free(row);
    PyMem_Free(owner);
    PyMem_Free(counts);
    PyMem_Free(grid);
    PyMem_Free(seen);
    PyMem_Free(cand);
    PyMem_Free(dist);
    PyBuffer_Release(&tb); PyBuffer_Release(&sb); PyBuffer_Release(&xb); PyBuffer_Release(&fb);
    PyBuffer_Release(&hb); PyBuffer_Release(&hmb); PyBuffer_Release(&ub); PyBuffer_Release(&umb);
    PyBuffer_Release(&ab); PyBuffer_Release(&amb); PyBuffer_Release(&cb);
    return result;
}

/* ---- track_table_flat: svgkit.scenes.scene._flat_track_table's loop and gather in C ---- */

typedef struct { int64_t k, key, pos, a, b, c, e; } Part;

static int part_cmp(const void *p, const void *q) {
    const Part *x = p, *y = q;  /* (track, order key), then the file order: list.sort's stable order */
    if (x->k != y->k) return x->k < y->k ? -1 : 1;
    if (x->key != y->key) return x->key < y->key ? -1 : 1;
    return x->pos < y->pos ? -1 : x->pos > y->pos;
}

static PyObject *S_agent, *S_map, *S_future, *S_track_id, *S_attention, *S_observed, *S_role, *S_other;

static int intern_names(void) {
    if (S_agent) return 0;
    S_agent = PyUnicode_InternFromString("agent");
    S_map = PyUnicode_InternFromString("map");
    S_future = PyUnicode_InternFromString("future");
    S_track_id = PyUnicode_InternFromString("track-id");
    S_attention = PyUnicode_InternFromString("attention");
    S_observed = PyUnicode_InternFromString("observed");
    S_role = PyUnicode_InternFromString("role");
    S_other = PyUnicode_InternFromString("other");
    return (S_agent && S_map && S_future && S_track_id && S_attention && S_observed && S_role && S_other) ? 0 : -1;
}

/* str.isdigit() for an ASCII str: 1 or 0; -2 for a non-ASCII one (the caller falls back). */
static int ascii_isdigit(PyObject *s) {
    if (!PyUnicode_Check(s) || !PyUnicode_IS_ASCII(s)) return -2;
    Py_ssize_t n = PyUnicode_GET_LENGTH(s);
    const char *p = (const char *)PyUnicode_1BYTE_DATA(s);
    if (n == 0) return 0;
    for (Py_ssize_t i = 0; i < n; i++) if (p[i] < '0' || p[i] > '9') return 0;
    return 1;
}

const char svgk_track_table_flat_doc[] =
    "track_table_flat(classes, datas, numspans, numbers, future) -> (ids, roles, track, ts, xy) or None\n\n"
    "svgkit.scenes.scene._flat_track_table over a FlatDrawing's lists: the track ids and roles\n"
    "in order of first appearance and the points as bytearrays (int64 [n], float64 [n],\n"
    "float64 [n, 2]); None where the reference answers None (or for input it leaves to it).";

PyObject *svgk_track_table_flat(PyObject *self, PyObject *args) {
    PyObject *classes, *datas, *numspans;
    Py_buffer nb;
    int future;
    if (!PyArg_ParseTuple(args, "O!O!O!y*p", &PyList_Type, &classes, &PyList_Type, &datas, &PyList_Type, &numspans,
                          &nb, &future))
        return NULL;
    PyObject *result = NULL, *index = NULL, *ids = NULL, *roles = NULL, *track = NULL, *ts = NULL, *xy = NULL;
    Part *parts = NULL;
    Py_ssize_t np_ = 0, n_items = PyList_GET_SIZE(classes);
    const double *nums = nb.buf;
    int64_t n_nums = nb.len / 8;
    if (intern_names() < 0) goto done;
    if (PyList_GET_SIZE(datas) != n_items || PyList_GET_SIZE(numspans) != n_items) {
        PyErr_SetString(PyExc_ValueError, "track_table_flat: lists of different lengths");
        goto done;
    }
    index = PyDict_New();
    ids = PyList_New(0);
    roles = PyList_New(0);
    parts = PyMem_Malloc(sizeof(Part) * (size_t)(n_items + 1));
    if (!index || !ids || !roles || !parts) { if (!parts) PyErr_NoMemory(); goto done; }
    int fallback = 0;
    for (Py_ssize_t i = 0; i < n_items && !fallback; i++) {
        PyObject *cls = PyList_GET_ITEM(classes, i), *data = PyList_GET_ITEM(datas, i);
        int r = PySequence_Contains(cls, S_agent);
        if (r < 0) goto done;
        if (!r) continue;
        if ((r = PySequence_Contains(cls, S_map)) != 0) { if (r < 0) goto done; continue; }
        int is_future = PySequence_Contains(cls, S_future);
        if (is_future < 0) goto done;
        if (is_future && !future) continue;
        if (!PyDict_Check(data)) { fallback = 1; break; }
        PyObject *s = PyList_GET_ITEM(numspans, i);
        PyObject *tid = PyDict_GetItemWithError(data, S_track_id);
        if (!tid && PyErr_Occurred()) goto done;
        int has_att = PyDict_Contains(data, S_attention);
        if (has_att < 0) goto done;
        if (s == Py_None || !tid || has_att || !PyTuple_Check(s) || PyTuple_GET_SIZE(s) != 4) { fallback = 1; break; }
        int64_t q[4];
        for (int j = 0; j < 4; j++) {
            q[j] = PyLong_AsLongLong(PyTuple_GET_ITEM(s, j));
            if (q[j] == -1 && PyErr_Occurred()) goto done;
        }
        if (q[0] < 0 || q[2] < 0 || 2 * (q[1] - q[0]) != q[3] - q[2] || q[1] > n_nums || q[3] > n_nums ||
            q[1] < q[0]) { fallback = 1; break; }
        PyObject *kobj = PyDict_GetItemWithError(index, tid);
        if (!kobj && PyErr_Occurred()) goto done;
        int64_t k, key;
        if (!kobj) {
            PyObject *obs = PyDict_GetItemWithError(data, S_observed);
            if (!obs && PyErr_Occurred()) goto done;
            int dig = obs ? ascii_isdigit(obs) : 1;  /* the default "0" is digits */
            if (dig != 1) { fallback = 1; break; }
            k = PyList_GET_SIZE(roles);
            PyObject *kv = PyLong_FromLongLong(k);
            if (!kv || PyDict_SetItem(index, tid, kv) < 0) { Py_XDECREF(kv); goto done; }
            Py_DECREF(kv);
            PyObject *role = PyDict_GetItemWithError(data, S_role);
            if (!role && PyErr_Occurred()) goto done;
            if (PyList_Append(ids, tid) < 0 || PyList_Append(roles, role ? role : S_other) < 0) goto done;
            key = 0;
        } else {  /* from_drawing prepends a later observed part and appends a later future one */
            k = PyLong_AsLongLong(kobj);
            key = is_future ? (int64_t)i : -(int64_t)i;
        }
        parts[np_++] = (Part){k, key, (int64_t)np_, q[0], q[1], q[2], q[3]};
    }
    if (fallback) { result = Py_None; Py_INCREF(result); goto done; }
    qsort(parts, (size_t)np_, sizeof(Part), part_cmp);
    int64_t n = 0;
    for (Py_ssize_t j = 0; j < np_; j++) n += parts[j].b - parts[j].a;
    track = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)(8 * n));
    ts = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)(8 * n));
    xy = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)(16 * n));
    if (!track || !ts || !xy) goto done;
    int64_t *tr = (int64_t *)PyByteArray_AS_STRING(track);
    double *t = (double *)PyByteArray_AS_STRING(ts), *p = (double *)PyByteArray_AS_STRING(xy);
    for (Py_ssize_t j = 0; j < np_; j++) {
        int64_t m = parts[j].b - parts[j].a;
        for (int64_t u = 0; u < m; u++) *tr++ = parts[j].k;
        memcpy(t, nums + parts[j].a, sizeof(double) * (size_t)m);
        memcpy(p, nums + parts[j].c, sizeof(double) * 2 * (size_t)m);
        t += m;
        p += 2 * m;
    }
    result = Py_BuildValue("OOOOO", ids, roles, track, ts, xy);
done:
    Py_XDECREF(index); Py_XDECREF(ids); Py_XDECREF(roles);
    Py_XDECREF(track); Py_XDECREF(ts); Py_XDECREF(xy);
    PyMem_Free(parts);
    PyBuffer_Release(&nb);
    return result;
}
