/* svgkit._core.csv_columns: the columns of a plain CSV of decimal numbers and short strings
 * (the Argoverse forecasting files), for svgkit.datasets.argoverse1.read_sequence.
 *
 * It answers only the plain case, exactly as pyarrow reads it, and None for anything else
 * (quotes, a field that is not a plain decimal, an empty field, rows of other lengths,
 * invalid UTF-8, a missing column): the caller then runs pyarrow, whose reading and error
 * messages stay the definition. Numbers are read by the core's one decimal parser
 * (svgk_number_value: correctly rounded, what float() gives); string
 * columns are dictionary-encoded in order of first appearance, as pyarrow's dictionary
 * columns are for one block. */

#include "_core.h"

#include <string.h>

/* A string column's dictionary: distinct byte spans in order of first appearance. */
typedef struct {
    Py_ssize_t *start, *len;  /* of each distinct value, into the data */
    Py_ssize_t n, cap;
    Py_ssize_t *slots;        /* open addressing: index + 1, 0 empty */
    Py_ssize_t nslots;
    Py_ssize_t last;          /* the previous row's code: cities and types repeat row after row */
} Dict;

/* FNV-1a over 8-byte words (ids are 36 characters: a byte at a time is a long multiply chain). */
static uint64_t span_hash(const char *s, Py_ssize_t n) {
    uint64_t h = 1469598103934665603ull ^ (uint64_t)n;
    Py_ssize_t i = 0;
    for (; i + 8 <= n; i += 8) {
        uint64_t w;
        memcpy(&w, s + i, 8);
        h = (h ^ w) * 1099511628211ull;
        h ^= h >> 29;
    }
    for (; i < n; i++) h = (h ^ (unsigned char)s[i]) * 1099511628211ull;
    return h ^ (h >> 32);
}

static int dict_grow(Dict *d, const char *data) {
    Py_ssize_t ns = d->nslots ? d->nslots * 2 : 64;
    Py_ssize_t *slots = PyMem_Calloc((size_t)ns, sizeof(Py_ssize_t));
    if (!slots) return -1;
    for (Py_ssize_t k = 0; k < d->n; k++) {
        uint64_t h = span_hash(data + d->start[k], d->len[k]);
        Py_ssize_t j = (Py_ssize_t)(h & (uint64_t)(ns - 1));
        while (slots[j]) j = (j + 1) & (ns - 1);
        slots[j] = k + 1;
    }
    PyMem_Free(d->slots);
    d->slots = slots;
    d->nslots = ns;
    return 0;
}

/* The code of data[a:b] in d (added when new), -1 on a memory error. */
static Py_ssize_t dict_code(Dict *d, const char *data, Py_ssize_t a, Py_ssize_t b) {
    if (2 * (d->n + 1) > d->nslots && dict_grow(d, data)) return -1;
    Py_ssize_t n = b - a, k0 = d->last;
    if (k0 < d->n && d->len[k0] == n && memcmp(data + d->start[k0], data + a, (size_t)n) == 0) return k0;
    uint64_t h = span_hash(data + a, n);
    Py_ssize_t j = (Py_ssize_t)(h & (uint64_t)(d->nslots - 1));
    while (d->slots[j]) {
        Py_ssize_t k = d->slots[j] - 1;
        if (d->len[k] == n && memcmp(data + d->start[k], data + a, (size_t)n) == 0) return d->last = k;
        j = (j + 1) & (d->nslots - 1);
    }
    if (d->n == d->cap) {
        Py_ssize_t cap = d->cap ? 2 * d->cap : 16;
        Py_ssize_t *st = PyMem_Realloc(d->start, (size_t)cap * sizeof(Py_ssize_t));
        if (!st) return -1;
        d->start = st;
        Py_ssize_t *ln = PyMem_Realloc(d->len, (size_t)cap * sizeof(Py_ssize_t));
        if (!ln) return -1;
        d->len = ln;
        d->cap = cap;
    }
    d->start[d->n] = a;
    d->len[d->n] = n;
    d->slots[j] = d->n + 1;
    return d->last = d->n++;
}

#define MAX_COLS 64

const char svgk_csv_columns_doc[] =
    "csv_columns(data: bytes, floats: tuple[str, ...], strings: tuple[str, ...])\n"
    "    -> (rows, {name: float64 bytes}, {name: (int64 codes bytes, [values])}) | None\n\n"
    "The named columns of a plain CSV with a header line (see svgkit/_csv.c); None for any\n"
    "file outside that case.";

PyObject *svgk_csv_columns(PyObject *self, PyObject *args) {
    Py_buffer db;
    PyObject *floats, *strings;
    if (!PyArg_ParseTuple(args, "y*O!O!", &db, &PyTuple_Type, &floats, &PyTuple_Type, &strings)) return NULL;
    const char *s = db.buf;
    Py_ssize_t n = db.len, nf = PyTuple_GET_SIZE(floats), nstr = PyTuple_GET_SIZE(strings);
    PyObject *result = NULL, *fdict = NULL, *sdict = NULL;
    Buf fcol[MAX_COLS] = {{0}}, scol[MAX_COLS] = {{0}};
    Dict dicts[MAX_COLS];
    memset(dicts, 0, sizeof(dicts));
    int role[MAX_COLS];       /* per file column: -1 skipped, k float k, MAX_COLS + k string k */
    Py_ssize_t ncols = 0, rows = 0, i = 0;
    int found[MAX_COLS] = {0};
    if (nf + nstr > MAX_COLS || memchr(s, '"', (size_t)n)) goto none;
    if (n >= 3 && memcmp(s, "\xEF\xBB\xBF", 3) == 0) i = 3; /* a UTF-8 byte order mark */
    /* the header */
    for (;;) {
        Py_ssize_t a = i;
        while (i < n && s[i] != ',' && s[i] != '\n' && s[i] != '\r') i++;
        if (ncols == MAX_COLS) goto none;
        role[ncols] = -1;
        for (Py_ssize_t k = 0; k < nf + nstr; k++) {
            PyObject *name = PyTuple_GET_ITEM(k < nf ? floats : strings, k < nf ? k : k - nf);
            Py_ssize_t len;
            const char *u = PyUnicode_AsUTF8AndSize(name, &len);
            if (!u) goto fail;
            if (len == i - a && memcmp(u, s + a, (size_t)len) == 0 && !found[k]) {
                role[ncols] = k < nf ? (int)k : MAX_COLS + (int)(k - nf);
                found[k] = 1;
                break;
            }
        }
        ncols++;
        if (i < n && s[i] == ',') { i++; continue; }
        break;
    }
    for (Py_ssize_t k = 0; k < nf + nstr; k++) if (!found[k]) goto none;
    if (i < n && s[i] == '\r') i++;
    if (i < n && s[i] == '\n') i++;
    /* the rows */
    while (i < n) {
        if (s[i] == '\n' || s[i] == '\r') goto none; /* a blank line: pyarrow's case */
        for (Py_ssize_t c = 0; c < ncols; c++) {
            Py_ssize_t a = i;
            while (i < n && s[i] != ',' && s[i] != '\n' && s[i] != '\r') i++;
            if (i == a) goto none;
            int r = role[c];
            if (r >= MAX_COLS) {
                Py_ssize_t code = dict_code(&dicts[r - MAX_COLS], s, a, i);
                if (code < 0 || svgk_buf_reserve(&scol[r - MAX_COLS], sizeof(int64_t))) { PyErr_NoMemory(); goto fail; }
                ((int64_t *)scol[r - MAX_COLS].data)[rows] = code;
                scol[r - MAX_COLS].len += sizeof(int64_t);
            } else if (r >= 0) {
                double v; /* float() of the field; one not wholly an SVG number goes to pyarrow */
                Py_ssize_t len = svgk_number_value(s, a, i, &v);
                if (len < 0) goto fail;
                if (len != i - a) goto none;
                if (svgk_buf_reserve(&fcol[r], sizeof(double))) goto fail;
                ((double *)fcol[r].data)[rows] = v;
                fcol[r].len += sizeof(double);
            }
            if (c + 1 < ncols) {
                if (i >= n || s[i] != ',') goto none;
                i++;
            } else if (i < n && s[i] == ',') {
                goto none;
            }
        }
        if (i < n && s[i] == '\r') i++;
        if (i < n && s[i] == '\n') i++;
        else if (i < n) goto none;
        rows++;
    }
    if (rows == 0) goto none;
    fdict = PyDict_New();
    sdict = PyDict_New();
    if (!fdict || !sdict) goto fail;
    for (Py_ssize_t k = 0; k < nf; k++) {
        PyObject *b = PyBytes_FromStringAndSize(fcol[k].data, (Py_ssize_t)fcol[k].len);
        if (!b || PyDict_SetItem(fdict, PyTuple_GET_ITEM(floats, k), b)) { Py_XDECREF(b); goto fail; }
        Py_DECREF(b);
    }
    for (Py_ssize_t k = 0; k < nstr; k++) {
        Dict *d = &dicts[k];
        PyObject *vals = PyList_New(d->n);
        if (!vals) goto fail;
        for (Py_ssize_t j = 0; j < d->n; j++) {
            PyObject *u = PyUnicode_DecodeUTF8(s + d->start[j], d->len[j], NULL);
            if (!u) { Py_DECREF(vals); PyErr_Clear(); goto none; } /* invalid UTF-8: pyarrow says so */
            PyList_SET_ITEM(vals, j, u);
        }
        PyObject *codes = PyBytes_FromStringAndSize(scol[k].data, (Py_ssize_t)scol[k].len);
        PyObject *pair = codes ? PyTuple_Pack(2, codes, vals) : NULL;
        Py_XDECREF(codes);
        Py_DECREF(vals);
        if (!pair || PyDict_SetItem(sdict, PyTuple_GET_ITEM(strings, k), pair)) { Py_XDECREF(pair); goto fail; }
        Py_DECREF(pair);
    }
    result = Py_BuildValue("nOO", rows, fdict, sdict);
    goto out;
none:
    result = Py_None;
    Py_INCREF(result);
    goto out;
fail:
    if (!PyErr_Occurred()) PyErr_NoMemory();
out:
    Py_XDECREF(fdict);
    Py_XDECREF(sdict);
    for (int k = 0; k < MAX_COLS; k++) {
        svgk_buf_free(&fcol[k]);
        svgk_buf_free(&scol[k]);
        PyMem_Free(dicts[k].start);
        PyMem_Free(dicts[k].len);
        PyMem_Free(dicts[k].slots);
    }
    PyBuffer_Release(&db);
    return result;
}
