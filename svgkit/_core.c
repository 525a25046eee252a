/* svgkit._core: the compiled hot path of svgkit's ingestion.
 *
 * Three jobs, each the exact counterpart of a pure-Python reference that stays in the
 * package (svgkit/pathdata.py, svgkit/curves.py, svgkit/tensors.py, and for the third
 * the whole of svgkit.loads + to_tensors) and that tests compare against this module:
 *
 *   parse_path(d, ctm)   path data -> absolute Line/Cubic segments, transformed by ctm
 *   pack(paths, ...)     a drawing's paths -> command tensors, written in place
 *   tensorize(data, ...) SVG bytes -> command tensors, for the documents it fully
 *                        understands (_ingest.c; svgkit.ingest lists them)
 *   flatten(data, ...)   SVG bytes -> each path's geometry, tag, id, classes and data-*
 *                        (the same scanner and walk in a second mode: _ingest.c)
 *   pack_flat(...)       pack for chosen paths of flatten's arrays, no Path objects
 *   nearest_flat(...)    the paths of flatten's arrays nearest to the origin, in order
 *
 * This file holds the first two and what the third shares with them (_core.h): the
 * path parser, the arc math, the command stream and the row placement.
 *
 * Numbers go through the same SVG number grammar as svgkit.lexer and are converted
 * exactly as float() converts them: Clinger's fast path (one correctly rounded
 * operation on exact doubles) for up to 15 significant digits and exponents within 22,
 * else CPython's own correctly rounded, locale-independent PyOS_string_to_double. Arithmetic follows the Python expressions term by
 * term (compiled with -ffp-contract=off: no fused multiply-add), so results agree with
 * the reference to the last bit in practice and within 1e-9 of the drawing's size by
 * the tests' contract. Anything this module does not handle exactly (path data with
 * non-ASCII characters, whose whitespace and digits follow Unicode in Python's regex)
 * is answered with None, and the caller uses the reference.
 */
#include "_core.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* ---------------------------------------------------------------- growable buffers */

int svgk_buf_reserve(Buf *b, size_t extra) {
    if (b->len + extra <= b->cap) return 0;
    size_t cap = b->cap ? b->cap : 256;
    while (cap < b->len + extra) cap *= 2;
    char *p = PyMem_Realloc(b->data, cap);
    if (!p) { PyErr_NoMemory(); return -1; }
    b->data = p;
    b->cap = cap;
    return 0;
}

void svgk_buf_free(Buf *b) { PyMem_Free(b->data); b->data = NULL; b->len = b->cap = 0; }

/* ---------------------------------------------------------------- tokens */

enum { TOK_CMD, TOK_NUM, TOK_OTHER };

typedef struct {
    Py_ssize_t start, end; /* [start, end) in the text; start moves as packed arc flags are taken */
    Py_ssize_t orig;       /* the token's original start, for error offsets */
    double v;              /* a number's value, read as the token is found */
    int type;
} Tok;

#define is_space svgk_is_space
#define buf_reserve svgk_buf_reserve
#define buf_free svgk_buf_free

static inline int is_digit(unsigned char c) { return c >= '0' && c <= '9'; }

static inline int is_command(unsigned char c) {
    switch (c) {
    case 'M': case 'm': case 'Z': case 'z': case 'L': case 'l': case 'H': case 'h':
    case 'V': case 'v': case 'C': case 'c': case 'S': case 's': case 'Q': case 'q':
    case 'T': case 't': case 'A': case 'a':
        return 1;
    default:
        return 0;
    }
}

Py_ssize_t svgk_number_len(const char *s, Py_ssize_t i, Py_ssize_t n) {
    Py_ssize_t j = i;
    if (j < n && (s[j] == '-' || s[j] == '+')) j++;
    if (j < n && is_digit(s[j])) {
        while (j < n && is_digit(s[j])) j++;
        if (j < n && s[j] == '.') {
            j++;
            while (j < n && is_digit(s[j])) j++;
        }
    } else if (j + 1 < n && s[j] == '.' && is_digit(s[j + 1])) {
        j++;
        while (j < n && is_digit(s[j])) j++;
    } else {
        return 0;
    }
    if (j < n && (s[j] == 'e' || s[j] == 'E')) {
        Py_ssize_t k = j + 1;
        if (k < n && (s[k] == '-' || s[k] == '+')) k++;
        if (k < n && is_digit(s[k])) {
            while (k < n && is_digit(s[k])) k++;
            j = k;
        }
    }
    return j - i;
}

#define number_len svgk_number_len

/* The tokens of svgkit.pathdata._TOKEN: commands, numbers, any other single character. */
/* Scratch buffers reused from call to call (every caller holds the GIL); released when a
 * call left them large. */
static Buf tok_scratch, sub_scratch;

static void trim_scratch(Buf *b) {
    if (b->cap > (1u << 20)) buf_free(b);
}

static Tok *tokenize(const char *s, Py_ssize_t n, Py_ssize_t *count) {
    tok_scratch.len = 0;
    if (buf_reserve(&tok_scratch, sizeof(Tok) * (size_t)(n + 1))) return NULL;
    Tok *toks = (Tok *)tok_scratch.data;
    Py_ssize_t i = 0, k = 0;
    while (i < n) {
        unsigned char c = (unsigned char)s[i];
        if (is_space(c) || c == ',') { i++; continue; }
        Tok *t = &toks[k++]; /* filled in place: a copy from the stack stalls on store forwarding */
        t->start = t->orig = i;
        if (is_command(c)) {
            t->type = TOK_CMD;
            t->end = i + 1;
        } else {
            Py_ssize_t m = svgk_number_value(s, i, n, &t->v);
            if (m > 0) { t->type = TOK_NUM; t->end = i + m; }
            else if (m < 0) { tok_scratch.len = 0; return NULL; }
            else { t->type = TOK_OTHER; t->end = i + 1; }
        }
        i = t->end;
    }
    *count = k;
    return toks;
}

/* 10^0 .. 10^22: every one exactly a double. */
static const double POW10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

#if LDBL_MANT_DIG == 64
/* 10^0 .. 10^27, each exact in a 64-bit significand (5^27 < 2^64); set on first use. */
static long double LPOW10[28];
#endif

/* float() of s[a:b], one whole SVG number, without strtod where that is exact: 1 = done.
 * Clinger's fast path: significant digits m < 2^53 and |e| <= 22 make m * 10^e (or / 10^-e)
 * one correctly rounded operation on two exact doubles. With an x87-style 64-bit long double,
 * up to 19 digits (m < 2^64) and |e| <= 27 are exact operands too: the one division or product
 * rounds once to 64 bits, and rounding that to a double is the correctly rounded value unless
 * the 64-bit result sits exactly on a halfway point between two doubles (then 0: strtod).
 * (Where the x87 precision control is set to 53 bits the result is rounded once, to a double,
 * and is exact as well.) The 16-19 digit route reads Argoverse's CSV numbers. */
static int fast_decimal(const char *s, Py_ssize_t a, Py_ssize_t b, double *out) {
    Py_ssize_t i = a;
    int neg = 0;
    if (s[i] == '-' || s[i] == '+') { neg = s[i] == '-'; i++; }
    uint64_t m = 0;
    int digits = 0;   /* significant digits in m */
    long exp10 = 0;
    for (; i < b && is_digit(s[i]); i++) {
        if (m == 0 && s[i] == '0') continue;
        if (++digits > 19) return 0;
        m = m * 10 + (uint64_t)(s[i] - '0');
    }
    if (i < b && s[i] == '.') {
        for (i++; i < b && is_digit(s[i]); i++) {
            exp10--;
            if (m == 0 && s[i] == '0') continue;
            if (++digits > 19) return 0;
            m = m * 10 + (uint64_t)(s[i] - '0');
        }
    }
    if (i < b) { /* exponent */
        i++;
        int eneg = 0;
        if (s[i] == '-' || s[i] == '+') { eneg = s[i] == '-'; i++; }
        long e = 0;
        for (; i < b; i++) {
            e = e * 10 + (s[i] - '0');
            if (e > 1000) return 0;
        }
        exp10 += eneg ? -e : e;
    }
    double v;
    if (m == 0) v = 0.0;
    else if (digits <= 15 && exp10 >= 0 && exp10 <= 22) v = (double)m * POW10[exp10];
    else if (digits <= 15 && exp10 < 0 && exp10 >= -22) v = (double)m / POW10[-exp10];
#if LDBL_MANT_DIG == 64
    else if (exp10 >= -27 && exp10 <= 27) {
        if (LPOW10[0] == 0.0L) {
            long double p = 1.0L;
            for (int k = 0; k < 28; k++) { LPOW10[k] = p; p *= 10.0L; }
        }
        long double q = exp10 < 0 ? (long double)m / LPOW10[-exp10] : (long double)m * LPOW10[exp10];
        uint64_t bits; /* x87 extended: the explicit 64-bit significand comes first */
        memcpy(&bits, &q, sizeof bits);
        if ((bits & 0x7FF) == 0x400) return 0; /* on a halfway point of doubles */
        v = (double)q; /* 1e-27 <= q < 1e46: a normal double either way */
    }
#endif
    else return 0;
    *out = neg ? -v : v;
    return 1;
}

/* float() of s[a:b], which is one whole SVG number: 0 on success. */
static int number_float(const char *s, Py_ssize_t a, Py_ssize_t b, double *out) {
    if (fast_decimal(s, a, b, out)) return 0;
    Py_ssize_t len = b - a;
    char small[64];
    char *tmp = small;
    if (len >= (Py_ssize_t)sizeof(small)) {
        tmp = PyMem_Malloc((size_t)len + 1);
        if (!tmp) return -1;
    }
    memcpy(tmp, s + a, (size_t)len);
    tmp[len] = 0;
    char *end;
    double v = PyOS_string_to_double(tmp, &end, NULL); /* no overflow exception: +-inf, as float() */
    int ok = (end == tmp + len) && !(v == -1.0 && PyErr_Occurred());
    if (tmp != small) PyMem_Free(tmp);
    if (!ok) { PyErr_Clear(); return -1; }
    *out = v;
    return 0;
}

Py_ssize_t svgk_number_value(const char *s, Py_ssize_t i, Py_ssize_t n, double *v) {
    /* The significant digits (leading zeros skipped) accumulate in m; m wraps past 19 of
     * them, but then there are more than 15 and m is not used (float() is). */
    Py_ssize_t j = i;
    int neg = 0;
    if (j < n && (s[j] == '-' || s[j] == '+')) { neg = s[j] == '-'; j++; }
    uint64_t m = 0;
    Py_ssize_t digits = 0;
    long exp10 = 0;
    if (j < n && is_digit(s[j])) {
        while (j < n && s[j] == '0') j++;
        Py_ssize_t d0 = j;
        for (; j < n && is_digit(s[j]); j++) m = m * 10 + (uint64_t)(s[j] - '0');
        digits = j - d0;
        if (j < n && s[j] == '.') {
            Py_ssize_t f0 = ++j;
            if (digits == 0) while (j < n && s[j] == '0') j++; /* zeros before the first significant digit */
            Py_ssize_t f1 = j;
            for (; j < n && is_digit(s[j]); j++) m = m * 10 + (uint64_t)(s[j] - '0');
            digits += j - f1;
            exp10 = -(long)(j - f0);
        }
    } else if (j + 1 < n && s[j] == '.' && is_digit(s[j + 1])) {
        Py_ssize_t f0 = ++j;
        while (j < n && s[j] == '0') j++;
        Py_ssize_t f1 = j;
        for (; j < n && is_digit(s[j]); j++) m = m * 10 + (uint64_t)(s[j] - '0');
        digits = j - f1;
        exp10 = -(long)(j - f0);
    } else {
        return 0;
    }
    int fast = digits <= 15;
    if (j < n && (s[j] == 'e' || s[j] == 'E')) {
        Py_ssize_t k = j + 1;
        int eneg = 0;
        if (k < n && (s[k] == '-' || s[k] == '+')) { eneg = s[k] == '-'; k++; }
        if (k < n && is_digit(s[k])) {
            long e = 0;
            for (; k < n && is_digit(s[k]); k++)
                if (e < 100000) e = e * 10 + (s[k] - '0');
            exp10 += eneg ? -e : e;
            j = k;
        }
    }
    if (fast) {
        double r;
        if (m == 0) r = 0.0;
        else if (exp10 >= 0 && exp10 <= 22) r = (double)m * POW10[exp10];
        else if (exp10 < 0 && exp10 >= -22) r = (double)m / POW10[-exp10];
        else fast = 0;
        if (fast) { *v = neg ? -r : r; return j - i; }
    }
    if (number_float(s, i, j, v)) { if (!PyErr_Occurred()) PyErr_NoMemory(); return -1; }
    return j - i;
}

/* float(s[a:b]): 0 on success. A span is a float exactly when it matches the number grammar
 * in full (a packed-flag remainder such as "." or "e5" does not, and float() refuses it). */
int svgk_span_float(const char *s, Py_ssize_t a, Py_ssize_t b, double *out) {
    if (b - a <= 0 || number_len(s, a, b) != b - a) return -1;
    return number_float(s, a, b, out);
}

static inline int tok_float(const char *s, const Tok *t, double *out) {
    if (t->type == TOK_NUM && t->start == t->orig) { *out = t->v; return 0; } /* a whole match, read already */
    return svgk_span_float(s, t->start, t->end, out);
}

/* ---------------------------------------------------------------- curves (svgkit.curves) */

int svgk_push_seg(Segs *g, int kind, double x0, double y0, double x1, double y1,
                    double x2, double y2, double x3, double y3) {
    if (buf_reserve(&g->kinds, 1) || buf_reserve(&g->coords, 8 * sizeof(double))) return -1;
    g->kinds.data[g->kinds.len++] = (char)kind;
    double *c = (double *)(g->coords.data + g->coords.len);
    c[0] = x0; c[1] = y0; c[2] = x1; c[3] = y1; c[4] = x2; c[5] = y2; c[6] = x3; c[7] = y3;
    g->coords.len += 8 * sizeof(double);
    return 0;
}

#define push_seg svgk_push_seg

static int push_quad(Segs *g, double x0, double y0, double qx, double qy, double x3, double y3) {
    return push_seg(g, CUBIC, x0, y0,
                    x0 + 2.0 / 3.0 * (qx - x0), y0 + 2.0 / 3.0 * (qy - y0),
                    x3 + 2.0 / 3.0 * (qx - x3), y3 + 2.0 / 3.0 * (qy - y3),
                    x3, y3);
}

/* Python's float % for a positive divisor. */
static double py_mod(double x, double m) {
    double r = fmod(x, m);
    if (r != 0.0) {
        if ((m < 0) != (r < 0)) r += m;
    } else {
        r = copysign(0.0, m);
    }
    return r;
}

/* arc_to_cubics: 1 = pieces pushed (possibly none), 0 = draw a line instead, -1 = error. */
int svgk_push_arc(Segs *g, double x1, double y1, double rx, double ry, double phi_deg,
                    int large_arc, int sweep, double x2, double y2) {
    const double half_pi = M_PI / 2;
    if (x1 == x2 && y1 == y2) return 1;
    rx = fabs(rx);
    ry = fabs(ry);
    if (rx == 0.0 || ry == 0.0) return 0;
    double phi = py_mod(phi_deg, 360.0) * (M_PI / 180.0);
    double cos_phi = cos(phi), sin_phi = sin(phi);
    double dx = (x1 - x2) / 2.0, dy = (y1 - y2) / 2.0;
    double x1p = cos_phi * dx + sin_phi * dy;
    double y1p = -sin_phi * dx + cos_phi * dy;
    double qx = x1p / rx, qy = y1p / ry;
    double root_lam = hypot(qx, qy);
    if (root_lam < 1e-12) return 0;
    if (root_lam > 1.0) {
        double s = root_lam;
        rx = rx * s; ry = ry * s; qx = qx / s; qy = qy / s;
    }
    double lam = root_lam * root_lam;
    if (lam > 1.0) lam = 1.0;
    double num = (1.0 - lam) / lam;
    double coef = sqrt(num > 0.0 ? num : 0.0);
    if (large_arc == sweep) coef = -coef;
    double cxp = coef * qy * rx;
    double cyp = -coef * qx * ry;
    double cx = cos_phi * cxp - sin_phi * cyp + (x1 + x2) / 2.0;
    double cy = sin_phi * cxp + cos_phi * cyp + (y1 + y2) / 2.0;
    double ux = qx - cxp / rx, uy = qy - cyp / ry;
    double vx = -qx - cxp / rx, vy = -qy - cyp / ry;
    double theta1 = atan2(uy, ux);
    double dtheta = atan2(ux * vy - uy * vx, ux * vx + uy * vy);
    if (!sweep && dtheta > 0) dtheta -= 2 * M_PI;
    else if (sweep && dtheta < 0) dtheta += 2 * M_PI;
    double nf = ceil(fabs(dtheta) / half_pi - 1e-9);
    long n = nf > 1.0 ? (long)nf : 1;
    double delta = dtheta / (double)n;
    double k = 4.0 / 3.0 * tan(delta / 4.0);
    double a = rx * cos_phi, b = rx * sin_phi, c = -ry * sin_phi, d = ry * cos_phi;
    double ct0 = cos(theta1), st0 = sin(theta1);
    double px = x1, py = y1;
    for (long i = 0; i < n; i++) {
        double t1 = theta1 + (double)(i + 1) * delta;
        double ct1 = cos(t1), st1 = sin(t1);
        double e1x = ct0 - k * st0, e1y = st0 + k * ct0;
        double e2x = ct1 + k * st1, e2y = st1 - k * ct1;
        double ex, ey;
        if (i == n - 1) { ex = x2; ey = y2; }
        else { ex = cx + a * ct1 + c * st1; ey = cy + b * ct1 + d * st1; }
        if (push_seg(g, CUBIC, px, py,
                     cx + a * e1x + c * e1y, cy + b * e1x + d * e1y,
                     cx + a * e2x + c * e2y, cy + b * e2x + d * e2y,
                     ex, ey)) return -1;
        px = ex; py = ey; ct0 = ct1; st0 = st1;
    }
    return 1;
}

/* ---------------------------------------------------------------- parse_path */

#define push_arc svgk_push_arc

void svgk_transform(Segs *g, const double *m) {
    double *c = (double *)g->coords.data;
    Py_ssize_t npts = (Py_ssize_t)(g->coords.len / (2 * sizeof(double)));
    for (Py_ssize_t j = 0; j < npts; j++) {
        double px = c[2 * j], py = c[2 * j + 1];
        c[2 * j] = m[0] * px + m[2] * py + m[4];
        c[2 * j + 1] = m[1] * px + m[3] * py + m[5];
    }
}

int svgk_not_identity(const double *m) {
    return !(m[0] == 1 && m[1] == 0 && m[2] == 0 && m[3] == 1 && m[4] == 0 && m[5] == 0);
}

static int arity(char up) {
    switch (up) {
    case 'M': case 'L': case 'T': return 2;
    case 'H': case 'V': return 1;
    case 'C': return 6;
    case 'S': case 'Q': return 4;
    default: return 7;
    }
}

PyDoc_STRVAR(parse_path_doc,
"parse_path(d, ctm) -> (kinds, points, subpaths, error) or None\n\n"
"svgkit.pathdata.parse_path, then every point mapped by ctm (a, b, c, d, e, f; None for\n"
"the identity). kinds: bytearray of LINE/CUBIC; points: bytearray of float64, 8 per\n"
"segment; subpaths: list of (first segment, closed); error: str or None.\n"
"None when d is not ASCII (the caller then uses the reference).");

int svgk_path_parse(const char *s, Py_ssize_t len, const double *m, Segs *out, Buf *subs_out,
                    const char **err_out, char errbuf[64], Py_ssize_t *err_off) {
    Py_ssize_t n;
    Tok *toks = tokenize(s, len, &n);
    if (!toks) return -1;
    Segs g = *out; /* its buffers are reused */
    g.kinds.len = g.coords.len = 0;
    Buf subs = sub_scratch;
    subs.len = 0;
    const char *err = NULL;
    Py_ssize_t err_at = 0;
    double x = 0, y = 0, sx = 0, sy = 0;
    char cmd = 0;
    double last_c2x = 0, last_c2y = 0, last_qx = 0, last_qy = 0;
    char last_kind = 0;
    int in_sub = 0;
    Py_ssize_t i = 0;
    int fail = 0;
#define NSEG ((Py_ssize_t)g.kinds.len)
#define SUBS ((Sub *)subs.data)
#define NSUBS ((Py_ssize_t)(subs.len / sizeof(Sub)))
#define ADD_SUB(pos) do { if (buf_reserve(&subs, sizeof(Sub))) { fail = 1; goto done; } \
        SUBS[NSUBS].first = (pos); SUBS[NSUBS].closed = 0; subs.len += sizeof(Sub); } while (0)
#define PUSH(expr) do { if ((expr) < 0) { fail = 1; goto done; } } while (0)

    while (i < n) {
        Tok *t = &toks[i];
        if (t->type == TOK_CMD && t->end - t->start == 1) {
            char tc = s[t->start];
            if (cmd == 0 && tc != 'M' && tc != 'm') { err = "path data must start with M"; err_at = i; break; }
            cmd = tc;
            i++;
            if (tc == 'Z' || tc == 'z') {
                if (in_sub) SUBS[NSUBS - 1].closed = 1;
                x = sx; y = sy;
                in_sub = 0;
                last_kind = 'Z';
                if (i < n && toks[i].type != TOK_CMD) { err = "numbers after Z"; err_at = i; break; }
                continue;
            }
            if (i >= n || toks[i].type == TOK_CMD) {
                snprintf(errbuf, 64, "no numbers after %c", tc);
                err = errbuf; err_at = i; break;
            }
            continue;
        }
        if (cmd == 0) { err = "path data must start with M"; err_at = i; break; }
        if (cmd == 'Z' || cmd == 'z') { err = "numbers after Z"; err_at = i; break; }
        char up = (char)(cmd & ~0x20);
        int rel = cmd != up;
        Py_ssize_t start_i = i;
        double v[7];
        int flags[2] = {0, 0};
        if (up == 'A') {
            int bad = 0;
            if (i + 2 >= n || tok_float(s, &toks[i], &v[0]) || tok_float(s, &toks[i + 1], &v[1])
                || tok_float(s, &toks[i + 2], &v[2])) bad = 1;
            if (!bad) {
                i += 3;
                for (int f = 0; f < 2 && !bad; f++) {
                    if (i >= n) { bad = 1; break; }
                    Tok *ft = &toks[i];
                    char c0 = s[ft->start];
                    if (c0 != '0' && c0 != '1') { bad = 1; break; }
                    flags[f] = c0 == '1';
                    if (ft->end - ft->start > 1) ft->start++; /* packed flags: "110" is 1, 1, then "0" */
                    else i++;
                }
            }
            if (!bad) {
                if (i + 1 >= n || tok_float(s, &toks[i], &v[3]) || tok_float(s, &toks[i + 1], &v[4])) bad = 1;
                else i += 2;
            }
            if (bad) {
                snprintf(errbuf, 64, "bad arc arguments after %c", cmd);
                err = errbuf; err_at = start_i; break;
            }
        } else {
            int k = arity(up);
            int bad = i + k > n;
            for (int j = 0; j < k && !bad; j++)
                if (tok_float(s, &toks[i + j], &v[j])) bad = 1;
            if (bad) {
                snprintf(errbuf, 64, "expected %d numbers after %c", k, cmd);
                err = errbuf; err_at = i; break;
            }
            i += k;
        }
        if (up == 'M') {
            if (rel) { x += v[0]; y += v[1]; }
            else { x = v[0]; y = v[1]; }
            sx = x; sy = y;
            if (in_sub && SUBS[NSUBS - 1].first == NSEG) SUBS[NSUBS - 1].first = NSEG;
            else ADD_SUB(NSEG);
            in_sub = 1;
            cmd = rel ? 'l' : 'L';
            last_kind = 'M';
            continue;
        }
        if (!in_sub) { ADD_SUB(NSEG); in_sub = 1; }
        double nx, ny;
        if (up == 'L' || up == 'H' || up == 'V' || up == 'T') {
            if (up == 'L') {
                if (rel) { nx = x + v[0]; ny = y + v[1]; } else { nx = v[0]; ny = v[1]; }
            } else if (up == 'H') {
                nx = rel ? x + v[0] : v[0]; ny = y;
            } else if (up == 'V') {
                nx = x; ny = rel ? y + v[0] : v[0];
            } else {
                double qx, qy;
                if (last_kind == 'Q') { qx = 2 * x - last_qx; qy = 2 * y - last_qy; }
                else { qx = x; qy = y; }
                if (rel) { nx = x + v[0]; ny = y + v[1]; } else { nx = v[0]; ny = v[1]; }
                PUSH(push_quad(&g, x, y, qx, qy, nx, ny));
                last_qx = qx; last_qy = qy; last_kind = 'Q';
                x = nx; y = ny;
                continue;
            }
            PUSH(push_seg(&g, LINE, x, y, x, y, nx, ny, nx, ny));
            x = nx; y = ny;
            last_kind = 'L';
        } else if (up == 'C' || up == 'S') {
            double c1x, c1y, c2x, c2y;
            if (up == 'C') {
                if (rel) {
                    c1x = x + v[0]; c1y = y + v[1]; c2x = x + v[2]; c2y = y + v[3]; nx = x + v[4]; ny = y + v[5];
                } else {
                    c1x = v[0]; c1y = v[1]; c2x = v[2]; c2y = v[3]; nx = v[4]; ny = v[5];
                }
            } else {
                if (last_kind == 'C') { c1x = 2 * x - last_c2x; c1y = 2 * y - last_c2y; }
                else { c1x = x; c1y = y; }
                if (rel) { c2x = x + v[0]; c2y = y + v[1]; nx = x + v[2]; ny = y + v[3]; }
                else { c2x = v[0]; c2y = v[1]; nx = v[2]; ny = v[3]; }
            }
            PUSH(push_seg(&g, CUBIC, x, y, c1x, c1y, c2x, c2y, nx, ny));
            last_c2x = c2x; last_c2y = c2y; last_kind = 'C';
            x = nx; y = ny;
        } else if (up == 'Q') {
            double qx, qy;
            if (rel) { qx = x + v[0]; qy = y + v[1]; nx = x + v[2]; ny = y + v[3]; }
            else { qx = v[0]; qy = v[1]; nx = v[2]; ny = v[3]; }
            PUSH(push_quad(&g, x, y, qx, qy, nx, ny));
            last_qx = qx; last_qy = qy; last_kind = 'Q';
            x = nx; y = ny;
        } else { /* A */
            if (rel) { nx = x + v[3]; ny = y + v[4]; } else { nx = v[3]; ny = v[4]; }
            int r = push_arc(&g, x, y, v[0], v[1], v[2], flags[0], flags[1], nx, ny);
            if (r < 0) { fail = 1; goto done; }
            if (r == 0) PUSH(push_seg(&g, LINE, x, y, x, y, nx, ny, nx, ny));
            x = nx; y = ny;
            last_kind = 'A';
        }
    }

done:;
    int rc = 0;
    if (fail) {
        rc = -1;
    } else {
        Py_ssize_t nseg = NSEG;
        if (m && svgk_not_identity(m)) svgk_transform(&g, m);
        /* Drop subpaths without segments (a lone "M x y" draws nothing). */
        subs_out->len = 0;
        for (Py_ssize_t j = 0; j < NSUBS; j++) {
            Py_ssize_t end = j + 1 < NSUBS ? SUBS[j + 1].first : nseg;
            if (end > SUBS[j].first) {
                if (buf_reserve(subs_out, sizeof(Sub))) { rc = -1; break; }
                ((Sub *)subs_out->data)[subs_out->len / sizeof(Sub)] = SUBS[j];
                subs_out->len += sizeof(Sub);
            }
        }
        *err_out = err;
        *err_off = err ? (err_at < n ? toks[err_at].orig : len) : 0;
    }
    sub_scratch = subs;
    trim_scratch(&tok_scratch);
    trim_scratch(&sub_scratch);
    *out = g;
    return rc;
#undef NSEG
#undef SUBS
#undef NSUBS
#undef ADD_SUB
#undef PUSH
}

static PyObject *py_parse_path(PyObject *self, PyObject *args) {
    PyObject *dobj, *ctmobj;
    if (!PyArg_ParseTuple(args, "UO", &dobj, &ctmobj)) return NULL;
    if (!PyUnicode_IS_ASCII(dobj)) Py_RETURN_NONE;
    double m[6] = {1, 0, 0, 1, 0, 0};
    int transform = 0;
    if (ctmobj != Py_None) {
        if (!PyArg_ParseTuple(ctmobj, "dddddd", &m[0], &m[1], &m[2], &m[3], &m[4], &m[5])) return NULL;
        transform = 1;
    }
    Py_ssize_t len;
    const char *s = PyUnicode_AsUTF8AndSize(dobj, &len);
    if (!s) return NULL;
    Segs g = {{0}, {0}};
    Buf subs = {0};
    const char *err = NULL;
    char errbuf[64];
    Py_ssize_t err_off = 0;
    if (svgk_path_parse(s, len, transform ? m : NULL, &g, &subs, &err, errbuf, &err_off) < 0) {
        buf_free(&g.kinds);
        buf_free(&g.coords);
        buf_free(&subs);
        return NULL;
    }
    PyObject *result = NULL;
    Py_ssize_t nseg = (Py_ssize_t)g.kinds.len;
    Py_ssize_t nsubs = (Py_ssize_t)(subs.len / sizeof(Sub));
    const Sub *sp = (const Sub *)subs.data;
    PyObject *kinds = PyByteArray_FromStringAndSize(g.kinds.data ? g.kinds.data : "", nseg);
    PyObject *pts = PyByteArray_FromStringAndSize(g.coords.data ? g.coords.data : "", (Py_ssize_t)g.coords.len);
    PyObject *sublist = PyList_New(nsubs);
    PyObject *error = NULL;
    int fail = !(kinds && pts && sublist);
    for (Py_ssize_t j = 0; j < nsubs && !fail; j++) {
        PyObject *item = Py_BuildValue("(nO)", sp[j].first, sp[j].closed ? Py_True : Py_False);
        if (!item) fail = 1;
        else PyList_SET_ITEM(sublist, j, item);
    }
    if (!fail) {
        if (err) error = PyUnicode_FromFormat("path data error at char %zd: %s", err_off, err);
        else { error = Py_None; Py_INCREF(Py_None); }
        if (!error) fail = 1;
    }
    if (!fail) result = PyTuple_Pack(4, kinds, pts, sublist, error);
    Py_XDECREF(kinds);
    Py_XDECREF(pts);
    Py_XDECREF(sublist);
    Py_XDECREF(error);
    buf_free(&g.kinds);
    buf_free(&g.coords);
    buf_free(&subs);
    return result;
}

/* ---------------------------------------------------------------- pack (svgkit.tensors) */

static const unsigned char SLOTS[5][4] = {
    {0, 0, 0, 1}, /* M */
    {1, 0, 0, 1}, /* L */
    {1, 1, 1, 1}, /* C */
    {1, 0, 0, 1}, /* Z */
    {0, 0, 0, 0}, /* END */
};

int svgk_stream_sub(Buf *stream, const unsigned char *kinds, const double *pts, Py_ssize_t ns, int closed) {
    if (buf_reserve(stream, sizeof(Entry) * (size_t)(ns + 2)) < 0) return -1;
    Entry *e = (Entry *)(stream->data + stream->len);
    memset(e, 0, sizeof(Entry) * (size_t)(ns + 1 + closed));
    e[0].cmd = CMD_M;
    e[0].a[6] = pts[0];
    e[0].a[7] = pts[1];
    for (Py_ssize_t j = 0; j < ns; j++) {
        Entry *q = &e[1 + j];
        const double *p = pts + 8 * j;
        if (kinds[j] == LINE) {
            q->cmd = CMD_L;
            q->a[0] = p[0]; q->a[1] = p[1]; q->a[6] = p[6]; q->a[7] = p[7];
        } else if (kinds[j] == CUBIC) {
            q->cmd = CMD_C;
            memcpy(q->a, p, 8 * sizeof(double));
        } else {
            return 1;
        }
    }
    if (closed) {
        Entry *z = &e[1 + ns];
        z->cmd = CMD_Z;
        z->a[0] = pts[8 * (ns - 1) + 6];
        z->a[1] = pts[8 * (ns - 1) + 7];
        z->a[6] = pts[0];
        z->a[7] = pts[1];
    }
    stream->len += sizeof(Entry) * (size_t)(ns + 1 + closed);
    return 0;
}

int svgk_stream_too_big(const Entry *st, Py_ssize_t n) {
    const double fmax = FLT_MAX;
    for (Py_ssize_t j = 0; j < n; j++)
        for (int q = 0; q < 8; q++)
            if (fabs(st[j].a[q]) > fmax) return 1;
    return 0;
}

void svgk_place(Rows *r, const Entry *st, Py_ssize_t end, Py_ssize_t pi) {
    Py_ssize_t P = r->P, S = r->S;
    unsigned char *cmds = r->cmds, *mask = r->mask;
    if (r->row >= P) { r->dropped++; return; }
    Py_ssize_t i = 0;
    int first = 1;
    while (i < end && r->row < P) {
        Py_ssize_t col = 0;
        Py_ssize_t base = r->row * S;
        if (!first) {
            /* A continuation row starts with an M at the current point. */
            cmds[base] = CMD_M;
            memcpy(mask + base * 4, SLOTS[CMD_M], 4);
            for (int q = 0; q < 8; q++) {
                double val = q >= 6 ? st[i - 1].a[q] : 0.0;
                if (r->f64) r->a64[base * 8 + q] = val; else r->a32[base * 8 + q] = (float)val;
            }
            col = 1;
        }
        Py_ssize_t take = S - col < end - i ? S - col : end - i;
        /* Never end a row on an M when more follows: it moves to the next row with its subpath. */
        if (take > 1 && i + take < end && st[i + take - 1].cmd == CMD_M) take--;
        for (Py_ssize_t j = 0; j < take; j++) {
            const Entry *src = &st[i + j];
            Py_ssize_t at = base + col + j;
            cmds[at] = src->cmd;
            memcpy(mask + at * 4, SLOTS[src->cmd], 4);
            if (r->f64) memcpy(r->a64 + at * 8, src->a, 8 * sizeof(double));
            else {
                float *d32 = r->a32 + at * 8;
                for (int q = 0; q < 8; q++) d32[q] = (float)src->a[q];
            }
        }
        r->pidx[r->row] = (int32_t)pi;
        r->cont[r->row] = !first;
        i += take;
        r->row++;
        first = 0;
    }
    if (i < end) r->dropped++;
}

/* A writable C-contiguous buffer of exactly `count` items of `itemsize` bytes. */
static int out_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t count, Py_ssize_t itemsize, const char *what) {
    if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) return -1;
    if (view->len != count * itemsize) {
        PyErr_Format(PyExc_ValueError, "pack: %s has %zd bytes, expected %zd", what, view->len, count * itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

int svgk_rows_acquire(Rows *r, Py_buffer views[5], Py_ssize_t P, Py_ssize_t S, PyObject *o_cmd,
                      PyObject *o_args, PyObject *o_mask, PyObject *o_pidx, PyObject *o_cont, int *have) {
    *have = 0;
    if (P < 1 || S < 2) {
        PyErr_SetString(PyExc_ValueError, "pack: P must be at least 1 and S at least 2");
        return -1;
    }
    if (out_buffer(o_cmd, &views[0], P * S, 1, "commands") < 0) return -1;
    *have = 1;
    if (PyObject_GetBuffer(o_args, &views[1], PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) return -1;
    *have = 2;
    int f64 = views[1].len == P * S * 8 * 8;
    if (!f64 && views[1].len != P * S * 8 * 4) {
        PyErr_SetString(PyExc_ValueError, "pack: args must hold P*S*8 float32 or float64");
        return -1;
    }
    if (out_buffer(o_mask, &views[2], P * S * 4, 1, "arg_mask") < 0) return -1;
    *have = 3;
    if (out_buffer(o_pidx, &views[3], P, 4, "path_index") < 0) return -1;
    *have = 4;
    if (out_buffer(o_cont, &views[4], P, 1, "continues") < 0) return -1;
    *have = 5;
    r->cmds = views[0].buf;
    r->a32 = views[1].buf;
    r->a64 = views[1].buf;
    r->f64 = f64;
    r->mask = views[2].buf;
    r->pidx = views[3].buf;
    r->cont = views[4].buf;
    r->P = P;
    r->S = S;
    r->row = 0;
    r->dropped = 0;
    return 0;
}

void svgk_rows_release(Py_buffer views[5], int have) {
    for (int k = 0; k < have; k++) PyBuffer_Release(&views[k]);
}

/* A subpath's kinds (uint8) and points (float64, n x 8) as contiguous buffers; 1 = not usable here. */
static int sub_buffers(PyObject *sp, Py_buffer *kb, Py_buffer *pb, int *closed) {
    PyObject *k = PyObject_GetAttrString(sp, "kinds");
    PyObject *p = k ? PyObject_GetAttrString(sp, "points") : NULL;
    PyObject *c = p ? PyObject_GetAttrString(sp, "closed") : NULL;
    int r = -1;
    if (!c) goto out;
    *closed = PyObject_IsTrue(c);
    if (*closed < 0) goto out;
    if (PyObject_GetBuffer(k, kb, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) { PyErr_Clear(); r = 1; goto out; }
    if (PyObject_GetBuffer(p, pb, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyErr_Clear(); PyBuffer_Release(kb); r = 1; goto out;
    }
    if (kb->itemsize != 1 || strcmp(kb->format ? kb->format : "B", "B") != 0
        || pb->itemsize != 8 || strcmp(pb->format ? pb->format : "d", "d") != 0
        || pb->len != kb->len * 64 || kb->len == 0) {
        PyBuffer_Release(kb); PyBuffer_Release(pb); r = 1; goto out;
    }
    r = 0;
out:
    Py_XDECREF(k); Py_XDECREF(p); Py_XDECREF(c);
    return r;
}

PyDoc_STRVAR(pack_doc,
"pack(paths, P, S, commands, args, arg_mask, path_index, continues, check) -> (dropped, too_big) or None\n\n"
"svgkit.tensors' command stream and row placement, written into the given zeroed\n"
"buffers: commands [P*S] uint8 (filled with END), args [P*S*8] float32 or float64,\n"
"arg_mask [P*S*4] bool, path_index [P] int32 (filled with -1), continues [P] bool.\n"
"too_big: check is true and a coordinate is beyond the float32 range (nothing more is\n"
"written then). None when a subpath is not\n"
"uint8 kinds and (n, 4, 2) float64 points with LINE/CUBIC kinds (the caller then\n"
"uses the reference).");

static PyObject *py_pack(PyObject *self, PyObject *args) {
    PyObject *paths, *o_cmd, *o_args, *o_mask, *o_pidx, *o_cont;
    Py_ssize_t P, S;
    int check;
    if (!PyArg_ParseTuple(args, "OnnOOOOOp", &paths, &P, &S, &o_cmd, &o_args, &o_mask, &o_pidx, &o_cont, &check))
        return NULL;
    PyObject *seq = PySequence_Fast(paths, "pack: paths must be a sequence");
    if (!seq) return NULL;
    Py_buffer views[5];
    Rows rows;
    PyObject *result = NULL;
    Buf stream = {0};
    int have = 0;
    if (svgk_rows_acquire(&rows, views, P, S, o_cmd, o_args, o_mask, o_pidx, o_cont, &have) < 0) goto out;
    Py_ssize_t npaths = PySequence_Fast_GET_SIZE(seq);
    int too_big = 0, unusable = 0;
    for (Py_ssize_t pi = 0; pi < npaths && !unusable; pi++) {
        /* 1. this path's command stream: per subpath M, its segments, Z when closed. */
        stream.len = 0;
        PyObject *subs = PyObject_GetAttrString(PySequence_Fast_GET_ITEM(seq, pi), "subpaths");
        if (!subs) goto out;
        PyObject *sseq = PySequence_Fast(subs, "pack: subpaths must be a sequence");
        Py_DECREF(subs);
        if (!sseq) goto out;
        Py_ssize_t nsub = PySequence_Fast_GET_SIZE(sseq);
        for (Py_ssize_t si = 0; si < nsub; si++) {
            Py_buffer kb, pb;
            int closed;
            int r = sub_buffers(PySequence_Fast_GET_ITEM(sseq, si), &kb, &pb, &closed);
            if (r < 0) { Py_DECREF(sseq); goto out; }
            if (r > 0) { unusable = 1; break; }
            r = svgk_stream_sub(&stream, kb.buf, pb.buf, kb.len, closed);
            PyBuffer_Release(&kb);
            PyBuffer_Release(&pb);
            if (r < 0) { Py_DECREF(sseq); goto out; }
            if (r > 0) { unusable = 1; break; }
        }
        Py_DECREF(sseq);
        if (unusable) break;
        Entry *st = (Entry *)stream.data;
        Py_ssize_t end = (Py_ssize_t)(stream.len / sizeof(Entry));
        if (check && svgk_stream_too_big(st, end)) { too_big = 1; break; } /* the caller raises */
        /* 2. rows, as svgkit.tensors._split_rows places them. */
        svgk_place(&rows, st, end, pi);
    }
    if (unusable) { Py_INCREF(Py_None); result = Py_None; }
    else result = Py_BuildValue("(nO)", rows.dropped, too_big ? Py_True : Py_False);
out:
    svgk_rows_release(views, have);
    buf_free(&stream);
    Py_DECREF(seq);
    return result;
}

static const char pack_flat_doc[] =
"pack_flat(kinds, points, spans, subs, order, P, S, commands, args, arg_mask, path_index, continues)\n"
"  -> (dropped, too_big)\n\n"
"pack of the paths order[0], order[1], ... of a flattened drawing (svgkit.ingest.flatten:\n"
"kinds uint8 [n], points float64 [n*8], spans int64 [paths*4], subs int64 [subpaths*2])\n"
"into float32 rows, as pack(paths, ...) places the same Paths; too_big: a value beyond\n"
"float32 (the caller raises as to_tensors does), the rows are then incomplete.";

static PyObject *py_pack_flat(PyObject *self, PyObject *args) {
    Py_buffer kb, pb, spb, sb;
    PyObject *order, *o_cmd, *o_args, *o_mask, *o_pidx, *o_cont;
    Py_ssize_t P, S;
    if (!PyArg_ParseTuple(args, "y*y*y*y*OnnOOOOO", &kb, &pb, &spb, &sb, &order, &P, &S, &o_cmd, &o_args, &o_mask,
                          &o_pidx, &o_cont))
        return NULL;
    PyObject *seq = NULL, *result = NULL;
    Py_buffer views[5];
    Rows rows;
    Buf stream = {0};
    int have = 0, too_big = 0;
    Py_ssize_t nseg = kb.len, npath = spb.len / (4 * (Py_ssize_t)sizeof(int64_t));
    Py_ssize_t nsubs = sb.len / (2 * (Py_ssize_t)sizeof(int64_t));
    const unsigned char *kinds = kb.buf;
    const double *pts = pb.buf;
    const int64_t *spans = spb.buf, *subs = sb.buf;
    if (pb.len != nseg * 64) {
        PyErr_SetString(PyExc_ValueError, "pack_flat: points must hold 8 float64 per kind");
        goto out;
    }
    seq = PySequence_Fast(order, "pack_flat: order must be a sequence");
    if (!seq) goto out;
    if (svgk_rows_acquire(&rows, views, P, S, o_cmd, o_args, o_mask, o_pidx, o_cont, &have) < 0) goto out;
    if (rows.f64) {
        PyErr_SetString(PyExc_ValueError, "pack_flat: args must be float32");
        goto out;
    }
    for (Py_ssize_t pi = 0; pi < PySequence_Fast_GET_SIZE(seq); pi++) {
        Py_ssize_t k = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, pi));
        if (k == -1 && PyErr_Occurred()) goto out;
        if (k < 0 || k >= npath) {
            PyErr_SetString(PyExc_IndexError, "pack_flat: path index out of range");
            goto out;
        }
        const int64_t *sp = spans + 4 * k;
        if (sp[0] < 0 || sp[1] < sp[0] || sp[1] > nseg || sp[2] < 0 || sp[3] < sp[2] || sp[3] > nsubs) {
            PyErr_SetString(PyExc_ValueError, "pack_flat: inconsistent spans");
            goto out;
        }
        stream.len = 0;
        for (int64_t j = sp[2]; j < sp[3]; j++) {
            int64_t a = subs[2 * j], b = j + 1 < sp[3] ? subs[2 * j + 2] : sp[1];
            if (a < sp[0] || b < a || b > sp[1]) {
                PyErr_SetString(PyExc_ValueError, "pack_flat: inconsistent subpaths");
                goto out;
            }
            int r = svgk_stream_sub(&stream, kinds + a, pts + 8 * a, (Py_ssize_t)(b - a), subs[2 * j + 1] != 0);
            if (r < 0) goto out;
            if (r > 0) {
                PyErr_SetString(PyExc_ValueError, "pack_flat: a segment kind that is neither LINE nor CUBIC");
                goto out;
            }
        }
        Entry *st = (Entry *)stream.data;
        Py_ssize_t end = (Py_ssize_t)(stream.len / sizeof(Entry));
        if (svgk_stream_too_big(st, end)) { too_big = 1; break; }
        svgk_place(&rows, st, end, pi);
    }
    result = Py_BuildValue("(nO)", rows.dropped, too_big ? Py_True : Py_False);
out:
    svgk_rows_release(views, have);
    buf_free(&stream);
    Py_XDECREF(seq);
    PyBuffer_Release(&kb);
    PyBuffer_Release(&pb);
    PyBuffer_Release(&spb);
    PyBuffer_Release(&sb);
    return result;
}

static const char nearest_flat_doc[] =
"nearest_flat(points, spans, candidates, radius, P) -> list\n\n"
"Of the paths candidates (indices into spans, int64 [paths*4] over points, float64\n"
"[n*8], as flatten gives them), those whose nearest point to the origin lies within\n"
"radius, nearest first (ties in candidates' order), at most P: what\n"
"sqrt(minimum.reduceat(einsum('ij,ij->i', p, p), starts)), a stable argsort and a cut\n"
"give, value for value (x*x + y*y, no fused multiply-add, sqrt correctly rounded).";

typedef struct { double near; Py_ssize_t pos; } Near;

static int near_before(const Near *a, const Near *b) { return a->near < b->near || (a->near == b->near && a->pos < b->pos); }

static void near_sort(Near *v, Near *tmp, Py_ssize_t n) { /* merge sort; ties by pos: stable */
    if (n < 2) return;
    Py_ssize_t h = n / 2;
    near_sort(v, tmp, h);
    near_sort(v + h, tmp, n - h);
    Py_ssize_t i = 0, j = h, k = 0;
    while (i < h && j < n) tmp[k++] = near_before(&v[j], &v[i]) ? v[j++] : v[i++];
    while (i < h) tmp[k++] = v[i++];
    while (j < n) tmp[k++] = v[j++];
    memcpy(v, tmp, (size_t)n * sizeof(Near));
}

static PyObject *py_nearest_flat(PyObject *self, PyObject *args) {
    Py_buffer pb, spb;
    PyObject *cand;
    double radius;
    Py_ssize_t P;
    if (!PyArg_ParseTuple(args, "y*y*Odn", &pb, &spb, &cand, &radius, &P)) return NULL;
    PyObject *seq = NULL, *result = NULL;
    Near *v = NULL;
    Py_ssize_t npts = pb.len / (2 * (Py_ssize_t)sizeof(double)), npath = spb.len / (4 * (Py_ssize_t)sizeof(int64_t));
    const double *pts = pb.buf;
    const int64_t *spans = spb.buf;
    seq = PySequence_Fast(cand, "nearest_flat: candidates must be a sequence");
    if (!seq) goto out;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq), kept = 0;
    v = PyMem_Malloc((size_t)(2 * n + 1) * sizeof(Near));
    if (!v) { PyErr_NoMemory(); goto out; }
    for (Py_ssize_t c = 0; c < n; c++) {
        Py_ssize_t k = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, c));
        if (k == -1 && PyErr_Occurred()) goto out;
        if (k < 0 || k >= npath) { PyErr_SetString(PyExc_IndexError, "nearest_flat: path index out of range"); goto out; }
        int64_t a = 4 * spans[4 * k], b = 4 * spans[4 * k + 1]; /* the path's points */
        if (a < 0 || b <= a || b > npts) { PyErr_SetString(PyExc_ValueError, "nearest_flat: inconsistent spans"); goto out; }
        double m = pts[2 * a] * pts[2 * a] + pts[2 * a + 1] * pts[2 * a + 1];
        for (int64_t q = a + 1; q < b; q++) {
            double d2 = pts[2 * q] * pts[2 * q] + pts[2 * q + 1] * pts[2 * q + 1];
            if (d2 < m) m = d2; /* finite points: no NaN (an overflow is inf) */
        }
        v[c].near = sqrt(m);
        v[c].pos = c;
    }
    near_sort(v, v + n, n);
    result = PyList_New(0);
    if (!result) goto out;
    for (Py_ssize_t c = 0; c < n && kept < P; c++) {
        if (!(v[c].near <= radius)) continue;
        PyObject *o = PySequence_Fast_GET_ITEM(seq, v[c].pos);
        if (PyList_Append(result, o) < 0) { Py_CLEAR(result); goto out; }
        kept++;
    }
out:
    PyMem_Free(v);
    Py_XDECREF(seq);
    PyBuffer_Release(&pb);
    PyBuffer_Release(&spb);
    return result;
}

/* ---------------------------------------------------------------- module */

/* ---------------------------------------------------------------- numbers -> text */

/* One finite double as C's "%.*f" (Python's '%.*f' % v): correctly rounded from the exact
 * binary value, ties to even. Integer and fraction parts are split exactly (a - floor(a) is
 * exact), so the one inexact step, f * 10^d, errs by at most 10^d * 2^-53 (~1e-10 for d = 6);
 * a fraction that lands that close to a rounding tie goes to snprintf, which is exact. */
static int fixed_one(char *out, double v, int d) {
    double a = fabs(v);
    if (a < 9007199254740992.0) {           /* 2^53: the integer part fits a uint64 exactly */
        double ip = floor(a), f = a - ip;
        double x = f * POW10[d];
        double r = floor(x), frac = x - r;
        if (fabs(frac - 0.5) > 1e-6) {
            uint64_t digits = (uint64_t)r + (frac > 0.5);
            uint64_t whole = (uint64_t)ip;
            uint64_t scale = (uint64_t)POW10[d];
            if (digits >= scale) { digits -= scale; whole += 1; }
            char tmp[48];
            int n = 0;
            for (int k = 0; k < d; k++) { tmp[n++] = (char)('0' + digits % 10); digits /= 10; }
            if (d > 0) tmp[n++] = '.';
            do { tmp[n++] = (char)('0' + whole % 10); whole /= 10; } while (whole);
            int m = 0;
            if (signbit(v)) out[m++] = '-';
            while (n) out[m++] = tmp[--n];
            return m;
        }
    }
    return snprintf(out, 400, "%.*f", d, v);
}

static PyObject *py_format_fixed(PyObject *self, PyObject *args) {
    Py_buffer vb;
    int d;
    const char *sep;
    Py_ssize_t seplen;
    if (!PyArg_ParseTuple(args, "y*is#", &vb, &d, &sep, &seplen)) return NULL;
    PyObject *result = NULL;
    char *buf = NULL;
    Py_ssize_t n = vb.len / (Py_ssize_t)sizeof(double);
    const double *v = vb.buf;
    if (d < 0 || d > 9) { PyErr_SetString(PyExc_ValueError, "format_fixed: decimals must be 0..9"); goto out; }
    for (Py_ssize_t i = 0; i < n; i++)
        if (!isfinite(v[i])) { result = Py_None; Py_INCREF(result); goto out; } /* Python formats nan/inf */
    /* a finite double is at most 309 integer digits: 320 + d + sep per number is enough */
    size_t cap = (size_t)n * (size_t)(330 + d + seplen) + 1;
    buf = PyMem_Malloc(cap);
    if (!buf) { PyErr_NoMemory(); goto out; }
    Py_ssize_t len = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (i) { memcpy(buf + len, sep, (size_t)seplen); len += seplen; }
        len += fixed_one(buf + len, v[i], d);
    }
    result = PyUnicode_DecodeASCII(buf, len, NULL);
out:
    PyMem_Free(buf);
    PyBuffer_Release(&vb);
    return result;
}

PyDoc_STRVAR(format_fixed_doc,
"format_fixed(values: float64 buffer, decimals: int, sep: str) -> str | None\n\n"
"sep.join('%.*f' % (decimals, v) for v in values), the same text; None if any value is not finite.");

static PyMethodDef methods[] = {
    {"parse_path", py_parse_path, METH_VARARGS, parse_path_doc},
    {"pack", py_pack, METH_VARARGS, pack_doc},
    {"tensorize", svgk_tensorize, METH_VARARGS, svgk_tensorize_doc},
    {"flatten", svgk_flatten, METH_VARARGS, svgk_flatten_doc},
    {"pack_flat", py_pack_flat, METH_VARARGS, pack_flat_doc},
    {"nearest_flat", py_nearest_flat, METH_VARARGS, nearest_flat_doc},
    {"format_fixed", py_format_fixed, METH_VARARGS, format_fixed_doc},
    {"csv_columns", svgk_csv_columns, METH_VARARGS, svgk_csv_columns_doc},
    {"polylines_near", svgk_polylines_near, METH_VARARGS, svgk_polylines_near_doc},
    {"track_windows", svgk_track_windows, METH_VARARGS, svgk_track_windows_doc},
    {"track_table_flat", svgk_track_table_flat, METH_VARARGS, svgk_track_table_flat_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "svgkit._core",
    "The compiled hot path of svgkit (see svgkit.accel): path data, tensor packing, whole documents.", -1, methods,
};

PyMODINIT_FUNC PyInit__core(void) { return PyModule_Create(&module); }
