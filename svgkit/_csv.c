/* svgkit._core.csv_columns: the columns of a plain CSV of decimal numbers and short strings
 * (the Argoverse forecasting files), for svgkit.datasets.argoverse1.read_sequence.
 *
 * It answers only the plain case, exactly as pyarrow reads it, and None for anything else
 * (quotes, a field that is not a plain decimal, an empty field, rows of other lengths,
 * invalid UTF-8, a missing column): the caller then runs pyarrow, whose reading and error
 * messages stay the definition. Numbers are correctly rounded (what float() gives); string
 * columns are dictionary-encoded in order of first appearance, as pyarrow's dictionary
 * columns are for one block. */

#include "_core.h"

#include <float.h>
#include <math.h>
#include <string.h>

static const double P10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

#if LDBL_MANT_DIG == 64
/* 10^0 .. 10^27, each exact in a 64-bit significand (5^27 < 2^64). */
static long double LP10[28];
static void init_lp10(void) {
    if (LP10[0] != 0.0L) return;
    long double p = 1.0L;
    for (int k = 0; k < 28; k++) { LP10[k] = p; p *= 10.0L; }
}
#else
static void init_lp10(void) {}
#endif

/* float(s[a:b]) for a whole field [-+]?digits[.digits]([eE][-+]?digits)?: 1 done, 0 not a
 * plain decimal, -1 Python error. Three exact routes: Clinger's fast path (<= 15 digits);
 * with an x87-style 64-bit long double, m (< 2^64) and 10^k (k <= 27) are exact, one
 * division or product rounds once to 64 bits, and rounding that to 53 bits is the correct
 * double unless the 64-bit result sits exactly on a 53-bit halfway point (then strtod);
 * otherwise strtod through PyOS_string_to_double. */
static int field_float(const char *s, Py_ssize_t a, Py_ssize_t b, double *out) {
    Py_ssize_t i = a;
    int neg = 0;
    if (i < b && (s[i] == '-' || s[i] == '+')) { neg = s[i] == '-'; i++; }
    uint64_t m = 0;
    int digits = 0, any = 0;
    long exp10 = 0;
    for (; i < b && s[i] >= '0' && s[i] <= '9'; i++) {
        any = 1;
        if (m == 0 && s[i] == '0') continue;
        if (++digits <= 19) m = m * 10 + (uint64_t)(s[i] - '0');
        else exp10++;
    }
    if (i < b && s[i] == '.') {
        for (i++; i < b && s[i] >= '0' && s[i] <= '9'; i++) {
            any = 1;
            if (m == 0 && s[i] == '0') { exp10--; continue; }
            if (++digits <= 19) { m = m * 10 + (uint64_t)(s[i] - '0'); exp10--; }
        }
    }
    if (!any) return 0;
    if (i < b && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        int eneg = 0;
        if (i < b && (s[i] == '-' || s[i] == '+')) { eneg = s[i] == '-'; i++; }
        if (i >= b) return 0;
        long e = 0;
        for (; i < b && s[i] >= '0' && s[i] <= '9'; i++)
            if (e < 100000) e = e * 10 + (s[i] - '0');
        exp10 += eneg ? -e : e;
    }
    if (i != b) return 0;
    double v;
    if (m == 0) { *out = neg ? -0.0 : 0.0; return 1; }
    if (digits <= 15 && exp10 >= -22 && exp10 <= 22) {
        v = exp10 >= 0 ? (double)m * P10[exp10] : (double)m / P10[-exp10];
        *out = neg ? -v : v;
        return 1;
    }
#if LDBL_MANT_DIG == 64
    if (digits <= 19 && exp10 >= -27 && exp10 <= 27) {
        long double p = LP10[exp10 < 0 ? -exp10 : exp10];
        long double q = exp10 < 0 ? (long double)m / p : (long double)m * p;
        uint64_t bits;                  /* x87 extended: the explicit 64-bit significand first */
        memcpy(&bits, &q, sizeof bits);
        if ((bits & 0x7FF) != 0x400) {  /* not on a halfway point of doubles */
            v = (double)q;              /* 1e-27 <= q < 1e46: a normal double either way */
            *out = neg ? -v : v;
            return 1;
        }
    }
#endif
    char small[128];
    Py_ssize_t len = b - a;
    if (len >= (Py_ssize_t)sizeof(small)) return 0;
    memcpy(small, s + a, (size_t)len);
    small[len] = 0;
    char *end;
    v = PyOS_string_to_double(small, &end, NULL);
    if (v == -1.0 && PyErr_Occurred()) { PyErr_Clear(); return 0; }
    if (end != small + len) return 0;
    *out = v;
    return 1;
}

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
    init_lp10();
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
                double v;
                int ok = field_float(s, a, i, &v);
                if (ok <= 0) goto none;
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
