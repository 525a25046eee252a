/* svgkit._core: what _core.c (path data, arcs, packing) shares with _ingest.c (the
 * whole-document fast path). Every function here is the one implementation of its job;
 * _ingest.c calls them rather than keeping copies. */
#ifndef SVGKIT_CORE_H
#define SVGKIT_CORE_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#define LINE 1
#define CUBIC 2
#define CMD_M 0
#define CMD_L 1
#define CMD_C 2
#define CMD_Z 3
#define CMD_END 4

/* Growable byte buffer (PyMem). */
typedef struct {
    char *data;
    size_t len, cap; /* bytes */
} Buf;

int svgk_buf_reserve(Buf *b, size_t extra);
void svgk_buf_free(Buf *b);

/* Python's str.isspace() on ASCII, which is what re's \s matches there. */
static inline int svgk_is_space(unsigned char c) {
    return c == ' ' || (c >= 9 && c <= 13) || (c >= 28 && c <= 31);
}

/* Length of the SVG number [-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)? at s[i:n], 0 if none. */
Py_ssize_t svgk_number_len(const char *s, Py_ssize_t i, Py_ssize_t n);
/* The SVG number at s[i:n] and its float() value in *v: its length, 0 if none, -1 on a
 * Python error (memory). */
Py_ssize_t svgk_number_value(const char *s, Py_ssize_t i, Py_ssize_t n, double *v);
/* float(s[a:b]) when s[a:b] is exactly one SVG number: 0 on success, -1 otherwise. */
int svgk_span_float(const char *s, Py_ssize_t a, Py_ssize_t b, double *out);

/* Segments: kinds (uint8 LINE/CUBIC) and coords (8 float64 per segment). */
typedef struct {
    Buf kinds;
    Buf coords;
} Segs;

typedef struct { Py_ssize_t first; int closed; } Sub;

int svgk_push_seg(Segs *g, int kind, double x0, double y0, double x1, double y1,
                  double x2, double y2, double x3, double y3);
/* curves.arc_to_cubics: 1 = pieces pushed (possibly none), 0 = a line instead, -1 = error. */
int svgk_push_arc(Segs *g, double x1, double y1, double rx, double ry, double phi_deg,
                  int large_arc, int sweep, double x2, double y2);
/* Every point of g mapped by m (a, b, c, d, e, f), as Affine.apply. */
void svgk_transform(Segs *g, const double *m);
/* m is not the identity, compared as Affine.is_identity does. */
int svgk_not_identity(const double *m);

/* pathdata.parse_path on ASCII text, then every point mapped by m (NULL: none).
 * subs gets the (first, closed) of the subpaths that have segments. *err is NULL or the
 * message of the first error (errbuf holds it when formatted), *err_off its char offset.
 * 0 on success, -1 on a Python error (memory). */
int svgk_path_parse(const char *s, Py_ssize_t len, const double *m, Segs *g, Buf *subs,
                    const char **err, char errbuf[64], Py_ssize_t *err_off);

/* One command of the stream that pack places into rows. */
typedef struct {
    unsigned char cmd;
    double a[8];
} Entry;

/* Append one subpath's entries (M, its segments, Z when closed) to stream (of Entry).
 * 0 ok, -1 Python error, 1 a kind that is neither LINE nor CUBIC. */
int svgk_stream_sub(Buf *stream, const unsigned char *kinds, const double *pts, Py_ssize_t ns, int closed);
/* Any value of the entries beyond the float32 range (infinities included). */
int svgk_stream_too_big(const Entry *st, Py_ssize_t n);

/* The output tensors and the row cursor of svgkit.tensors' placement. */
typedef struct {
    unsigned char *cmds, *mask, *cont;
    int32_t *pidx;
    float *a32;
    double *a64;
    int f64;
    Py_ssize_t P, S, row, dropped;
} Rows;

/* Place one path's stream (path index pi) as svgkit.tensors._split_rows does. */
void svgk_place(Rows *r, const Entry *st, Py_ssize_t end, Py_ssize_t pi);

/* The output buffers: commands [P*S] uint8, args [P*S*8] float32 or float64, arg_mask
 * [P*S*4], path_index [P] int32, continues [P]; views[5] to release with svgk_rows_release. */
int svgk_rows_acquire(Rows *r, Py_buffer views[5], Py_ssize_t P, Py_ssize_t S, PyObject *cmd,
                      PyObject *args, PyObject *mask, PyObject *pidx, PyObject *cont, int *have);
void svgk_rows_release(Py_buffer views[5], int have);

/* _spatial.c */
extern const char svgk_track_windows_doc[];
PyObject *svgk_track_windows(PyObject *self, PyObject *args);
extern const char svgk_track_table_flat_doc[];
PyObject *svgk_track_table_flat(PyObject *self, PyObject *args);
extern const char svgk_polylines_near_doc[];
PyObject *svgk_polylines_near(PyObject *self, PyObject *args);

/* _csv.c */
extern const char svgk_csv_columns_doc[];
PyObject *svgk_csv_columns(PyObject *self, PyObject *args);

/* _ingest.c */
extern const char svgk_tensorize_doc[];
PyObject *svgk_tensorize(PyObject *self, PyObject *args);
extern const char svgk_flatten_doc[];
PyObject *svgk_flatten(PyObject *self, PyObject *args);

#endif
