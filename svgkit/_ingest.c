/* svgkit._core.tensorize: SVG bytes -> command tensors in one pass, for the documents it
 * fully understands; None (the caller then runs svgkit.loads(...).to_tensors(...)) for
 * everything else. What it accepts is listed in svgkit/ingest.py.
 *
 * It is the exact counterpart of the reference for those documents: the XML is checked
 * as strictly as libxml2 checks it (anything doubtful is answered with None, so that
 * lxml's own error is raised by the fallback), and the walk mirrors svgkit.tree._Walker
 * step by step, with svgkit.transform, svgkit.units, svgkit.lexer and svgkit.shapes
 * ported expression by expression (compiled with -ffp-contract=off). Path data, arcs,
 * the command stream and the row placement are the functions of _core.c.
 */
#include "_core.h"

#include <float.h>
#include <math.h>
#include <string.h>

#define OK 0
#define BAIL 1
#define ERR (-1)
#define TRY(expr) do { int r_ = (expr); if (r_) return r_; } while (0)

static const char SVG_NS[] = "http://www.w3.org/2000/svg";
static const char XML_NS[] = "http://www.w3.org/XML/1998/namespace";
static const char XMLNS_NS[] = "http://www.w3.org/2000/xmlns/";

/* libxml2 itself stops at 256 levels; the fast path stays well inside. */
#define DEPTH_CAP 200
/* libxml2 (without huge_tree) refuses any text or attribute value over 10,000,000
 * characters; a document under this size cannot hold one. */
#define SIZE_CAP 9000000
/* libxml2's limit on names is 50,000 characters; far above any real one. */
#define NAME_CAP 1000

typedef struct { const char *p; Py_ssize_t n; } Span;

static inline int span_is(Span s, const char *lit) {
    size_t n = strlen(lit);
    return (size_t)s.n == n && memcmp(s.p, lit, n) == 0;
}

static inline int span_eq(Span a, Span b) { return a.n == b.n && memcmp(a.p, b.p, (size_t)a.n) == 0; }

enum { NS_SVG, NS_EMPTY, NS_OTHER };
typedef struct { Span prefix; int kind; } NsBind;

typedef struct {
    Span qname, prefix, local;
    const char *v;       /* the value after XML attribute-value normalization */
    Py_ssize_t vn, voff; /* voff >= 0: decoded into Doc.vals at that offset (v set after the tag) */
    int nonascii;
} Attr;

enum { MODE_WALK, MODE_SKIP };
typedef struct {
    Span qname;
    int mode, hidden;
    double ctm[6];
    Py_ssize_t ns_mark;
} Frame;

/* The attributes the walk reads (unprefixed). */
enum {
    K_TRANSFORM, K_STYLE, K_DISPLAY, K_VISIBILITY, K_REQEXT, K_SYSLANG, K_TORIGIN, K_D,
    K_X, K_Y, K_WIDTH, K_HEIGHT, K_RX, K_RY, K_CX, K_CY, K_R, K_X1, K_Y1, K_X2, K_Y2,
    K_POINTS, K_VIEWBOX, NKEYS
};
static const char *const KEY_NAMES[NKEYS] = {
    "transform", "style", "display", "visibility", "requiredExtensions", "systemLanguage",
    "transform-origin", "d", "x", "y", "width", "height", "rx", "ry", "cx", "cy", "r",
    "x1", "y1", "x2", "y2", "points", "viewBox",
};

static const Py_ssize_t KEY_LENS[NKEYS] = {9, 5, 7, 10, 18, 14, 16, 1, 1, 1, 5, 6, 2, 2, 2, 2, 1, 2, 2, 2, 2, 6, 7};

enum { E_OTHER, E_SVG, E_G, E_PATH, E_RECT, E_CIRCLE, E_ELLIPSE, E_LINE, E_POLYLINE, E_POLYGON, E_BAIL };

typedef struct {
    const char *s;
    Py_ssize_t n, i;
    Buf attrs, vals, ns, frames;
    Py_ssize_t nframes, elements, max_depth, max_elements;
    /* geometry and output */
    Segs g;
    Buf subs, stream;
    Rows rows;
    Py_ssize_t npaths;
    double vb[4], width, height;
    /* flatten mode: the geometry and identifying attributes of every path */
    int flat, kind;
    Buf fk, fc, fspan, fsub;       /* kinds, points, per path (seg0, seg1, sub0, sub1), per subpath (first, closed) */
    PyObject *tags, *ids, *classes, *datas, *styles, *rootdata, *numspans;
    Buf nums;                      /* float64: the number lists of the numeric data-* keys */
    int nnum;
    Span numkeys[8];
    int nskip;
    Span skipkeys[8];              /* classes whose paths keep no geometry (flatten's skip) */
    Buf fskip;                     /* int64: the indices of those paths */
} Doc;

/* ---------------------------------------------------------------- characters */

static inline int xml_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
static inline int is_alpha(unsigned char c) { return (c | 0x20) >= 'a' && (c | 0x20) <= 'z'; }
static inline int name_start(unsigned char c) { return is_alpha(c) || c == '_' || c == ':'; }
static inline int name_char(unsigned char c) {
    return name_start(c) || (c >= '0' && c <= '9') || c == '.' || c == '-';
}

/* Eight bytes at a time (SWAR): these are exact as booleans for every byte value. */
#define ONES 0x0101010101010101ULL
#define HIGHS 0x8080808080808080ULL
static inline uint64_t load8(const char *p) { uint64_t w; memcpy(&w, p, 8); return w; }
static inline uint64_t has_zero(uint64_t w) { return (w - ONES) & ~w & HIGHS; }
static inline uint64_t has_byte(uint64_t w, unsigned char c) { return has_zero(w ^ (ONES * c)); }
static inline uint64_t has_less(uint64_t w, unsigned char n) { return (w - ONES * n) & ~w & HIGHS; } /* n <= 128 */

/* Every byte is UTF-8 of an XML Char (tab, line feed, carriage return, U+0020 up, no
 * surrogates, no U+FFFE/U+FFFF). */
static int check_chars(const unsigned char *s, Py_ssize_t n) {
    Py_ssize_t i = 0;
    while (i < n) {
        if (i + 8 <= n) { /* printable ASCII, the common case */
            uint64_t w = load8((const char *)s + i);
            if (!((has_less(w, 0x20) | w) & HIGHS)) { i += 8; continue; }
        }
        unsigned char c = s[i];
        if (c < 0x80) {
            if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') return BAIL;
            i++;
            continue;
        }
        uint32_t cp;
        int len;
        if (c >= 0xC2 && c <= 0xDF) { len = 2; cp = c & 0x1F; }
        else if (c >= 0xE0 && c <= 0xEF) { len = 3; cp = c & 0x0F; }
        else if (c >= 0xF0 && c <= 0xF4) { len = 4; cp = c & 0x07; }
        else return BAIL;
        if (i + len > n) return BAIL;
        for (int k = 1; k < len; k++) {
            unsigned char d = s[i + k];
            if ((d & 0xC0) != 0x80) return BAIL;
            cp = (cp << 6) | (d & 0x3F);
        }
        if (len == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF) || cp >= 0xFFFE)) return BAIL;
        if (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) return BAIL;
        i += len;
    }
    return OK;
}

static inline int xml_char(uint32_t v) {
    return v == 9 || v == 10 || v == 13 || (v >= 0x20 && v <= 0xD7FF) || (v >= 0xE000 && v <= 0xFFFD)
           || (v >= 0x10000 && v <= 0x10FFFF);
}

/* A reference at s[i] == '&': its length (0: not one the fast path takes) and code point. */
static Py_ssize_t parse_ref(const char *s, Py_ssize_t i, Py_ssize_t n, uint32_t *cp) {
    Py_ssize_t j = i + 1;
    if (j < n && s[j] == '#') {
        j++;
        uint32_t v = 0;
        int digits = 0;
        if (j < n && s[j] == 'x') {
            j++;
            for (; j < n; j++) {
                unsigned char c = s[j];
                int h;
                if (c >= '0' && c <= '9') h = c - '0';
                else if ((c | 0x20) >= 'a' && (c | 0x20) <= 'f') h = (c | 0x20) - 'a' + 10;
                else break;
                v = v * 16 + (uint32_t)h;
                if (v > 0x10FFFF) return 0;
                digits++;
            }
        } else {
            for (; j < n && s[j] >= '0' && s[j] <= '9'; j++) {
                v = v * 10 + (uint32_t)(s[j] - '0');
                if (v > 0x10FFFF) return 0;
                digits++;
            }
        }
        if (!digits || j >= n || s[j] != ';' || !xml_char(v)) return 0;
        *cp = v;
        return j + 1 - i;
    }
    static const struct { const char *name; char c; } named[] = {
        {"lt;", '<'}, {"gt;", '>'}, {"amp;", '&'}, {"quot;", '"'}, {"apos;", '\''},
    };
    for (int k = 0; k < 5; k++) {
        size_t ln = strlen(named[k].name);
        if ((size_t)(n - j) >= ln && memcmp(s + j, named[k].name, ln) == 0) {
            *cp = (uint32_t)(unsigned char)named[k].c;
            return 1 + (Py_ssize_t)ln;
        }
    }
    return 0;
}

/* Character data s[a:b]: references well formed, no "]]>". */
static int check_text(const char *s, Py_ssize_t a, Py_ssize_t b) {
    for (Py_ssize_t j = a; j < b; j++) {
        char c = s[j];
        if (c == '&') {
            uint32_t cp;
            Py_ssize_t k = parse_ref(s, j, b, &cp);
            if (!k) return BAIL;
            j += k - 1;
        } else if (c == ']' && j + 2 < b && s[j + 1] == ']' && s[j + 2] == '>') {
            return BAIL;
        }
    }
    return OK;
}

/* A Name at s[i]: its length; 0 when none; -1 when it holds a non-ASCII character. */
static Py_ssize_t name_len(const char *s, Py_ssize_t i, Py_ssize_t n) {
    if (i >= n) return 0;
    if ((unsigned char)s[i] >= 0x80) return -1;
    if (!name_start((unsigned char)s[i])) return 0;
    Py_ssize_t j = i + 1;
    while (j < n && name_char((unsigned char)s[j])) j++;
    if (j < n && (unsigned char)s[j] >= 0x80) return -1;
    if (j - i > NAME_CAP) return -1;
    return j - i;
}

/* Split a QName; BAIL unless it is NCName or NCName:NCName. */
static int split_qname(Span q, Span *prefix, Span *local) {
    const char *colon = memchr(q.p, ':', (size_t)q.n);
    if (!colon) {
        prefix->p = q.p; prefix->n = 0;
        *local = q;
        return OK;
    }
    Py_ssize_t k = colon - q.p;
    if (k == 0 || k == q.n - 1 || memchr(colon + 1, ':', (size_t)(q.n - k - 1))) return BAIL;
    prefix->p = q.p; prefix->n = k;
    local->p = colon + 1; local->n = q.n - k - 1;
    return OK;
}

/* ---------------------------------------------------------------- markup */

static int skip_comment(Doc *d) { /* at "<!--" */
    Py_ssize_t j = d->i + 4;
    for (;;) {
        const char *dash = memchr(d->s + j, '-', (size_t)(d->n - j));
        if (!dash) return BAIL;
        j = dash - d->s;
        if (j + 1 < d->n && d->s[j + 1] == '-') {
            if (j + 2 < d->n && d->s[j + 2] == '>') { d->i = j + 3; return OK; }
            return BAIL; /* "--" inside a comment */
        }
        j++;
    }
}

static int skip_pi(Doc *d) { /* at "<?", not the XML declaration */
    Py_ssize_t j = d->i + 2;
    Py_ssize_t k = name_len(d->s, j, d->n);
    if (k <= 0) return BAIL;
    Span target = {d->s + j, k};
    if (memchr(target.p, ':', (size_t)k)) return BAIL;
    if (k == 3 && (target.p[0] | 0x20) == 'x' && (target.p[1] | 0x20) == 'm' && (target.p[2] | 0x20) == 'l')
        return BAIL;
    j += k;
    if (j + 1 < d->n && d->s[j] == '?' && d->s[j + 1] == '>') { d->i = j + 2; return OK; }
    if (j >= d->n || !xml_space((unsigned char)d->s[j])) return BAIL;
    for (; j + 1 < d->n; j++)
        if (d->s[j] == '?' && d->s[j + 1] == '>') { d->i = j + 2; return OK; }
    return BAIL;
}

static void skip_s(Doc *d) { while (d->i < d->n && xml_space((unsigned char)d->s[d->i])) d->i++; }

/* One pseudo-attribute of the XML declaration: S name Eq quoted; value span out. OK; BAIL
 * when the name is not there (nothing consumed: the pseudo-attribute is absent); MALFORMED
 * when it is there but not followed by Eq and a quoted value. */
#define MALFORMED 2
static int decl_attr(Doc *d, const char *name, Span *value) {
    Py_ssize_t save = d->i;
    skip_s(d);
    if (d->i == save) return BAIL;
    size_t ln = strlen(name);
    if ((size_t)(d->n - d->i) < ln || memcmp(d->s + d->i, name, ln) != 0) { d->i = save; return BAIL; }
    d->i += (Py_ssize_t)ln;
    skip_s(d);
    if (d->i >= d->n || d->s[d->i] != '=') return MALFORMED;
    d->i++;
    skip_s(d);
    if (d->i >= d->n || (d->s[d->i] != '"' && d->s[d->i] != '\'')) return MALFORMED;
    char q = d->s[d->i];
    const char *end = memchr(d->s + d->i + 1, q, (size_t)(d->n - d->i - 1));
    if (!end) return MALFORMED;
    value->p = d->s + d->i + 1;
    value->n = end - value->p;
    d->i = end - d->s + 1;
    return OK;
}

static int xml_decl(Doc *d) { /* at "<?xml" + S */
    d->i += 5;
    Span v;
    if (decl_attr(d, "version", &v) != OK || !span_is(v, "1.0")) return BAIL;
    int r = decl_attr(d, "encoding", &v);
    if (r == OK) {
        if (v.n != 5) return BAIL;
        char low[5];
        for (int k = 0; k < 5; k++) low[k] = (char)(v.p[k] | (is_alpha((unsigned char)v.p[k]) ? 0x20 : 0));
        if (memcmp(low, "utf-8", 5) != 0) return BAIL;
    } else if (r != BAIL) {
        return BAIL;
    }
    r = decl_attr(d, "standalone", &v);
    if (r == OK) {
        if (!span_is(v, "yes") && !span_is(v, "no")) return BAIL;
    } else if (r != BAIL) {
        return BAIL;
    }
    skip_s(d);
    if (d->i + 1 < d->n && d->s[d->i] == '?' && d->s[d->i + 1] == '>') { d->i += 2; return OK; }
    return BAIL;
}

/* ---------------------------------------------------------------- numbers (svgkit.lexer, units) */

/* numbers(): up to cap values; *count = how many; BAIL on a token that is not a number
 * (then *count is the valid prefix, for numbers_prefix); ERR on a Python error. */
static int numbers(const char *s, Py_ssize_t a, Py_ssize_t b, double *vals, int cap, int *count, int *over) {
    int k = 0;
    *over = 0;
    Py_ssize_t i = a;
    while (i < b) {
        unsigned char c = (unsigned char)s[i];
        if (svgk_is_space(c) || c == ',') { i++; continue; }
        double v;
        Py_ssize_t m = svgk_number_value(s, i, b, &v);
        if (m < 0) return ERR;
        if (!m) { *count = k; return BAIL; }
        if (k < cap) vals[k] = v;
        else *over = 1;
        k++;
        i += m;
    }
    *count = k;
    return OK;
}

static void strip(const char *s, Py_ssize_t *a, Py_ssize_t *b) {
    while (*a < *b && svgk_is_space((unsigned char)s[*a])) (*a)++;
    while (*b > *a && svgk_is_space((unsigned char)s[*b - 1])) (*b)--;
}

#define LEN_VALUE 0
#define LEN_BAIL 1
#define LEN_INVALID 2
#define LEN_ERR (-1)

/* units.to_user for what needs no context: plain numbers and absolute units. Relative
 * units (%, em, ex, rem), '_' and non-ASCII text, and non-finite results: LEN_BAIL. */
static int to_user(const Attr *at, double *out) {
    if (at->nonascii || memchr(at->v, '_', (size_t)at->vn)) return LEN_BAIL;
    const char *s = at->v;
    Py_ssize_t a = 0, b = at->vn;
    strip(s, &a, &b);
    double v;
    Py_ssize_t m = svgk_number_value(s, a, b, &v);
    if (m < 0) return LEN_ERR;
    if (m == 0) return LEN_INVALID; /* float() refuses it, and so does the length grammar */
    if (a + m == b) { /* float(text) */
        if (!(v - v == 0.0)) return LEN_INVALID;
        *out = v;
        return LEN_VALUE;
    }
    Py_ssize_t j = a + m;
    while (j < b && svgk_is_space((unsigned char)s[j])) j++;
    Py_ssize_t u0 = j;
    if (j < b && s[j] == '%') j++;
    else while (j < b && is_alpha((unsigned char)s[j])) j++;
    Py_ssize_t u1 = j;
    while (j < b && svgk_is_space((unsigned char)s[j])) j++;
    if (j != b) return LEN_INVALID;
    char unit[3] = {0, 0, 0};
    Py_ssize_t un = u1 - u0;
    if (un == 1 && s[u0] == '%') return LEN_BAIL;
    if (un > 3) return LEN_INVALID;
    for (Py_ssize_t k = 0; k < un; k++) unit[k] = (char)(s[u0 + k] | 0x20);
    double scale;
    if (un == 2 && !memcmp(unit, "px", 2)) scale = 1.0;
    else if (un == 2 && !memcmp(unit, "pt", 2)) scale = 96.0 / 72.0;
    else if (un == 2 && !memcmp(unit, "pc", 2)) scale = 16.0;
    else if (un == 2 && !memcmp(unit, "mm", 2)) scale = 96.0 / 25.4;
    else if (un == 2 && !memcmp(unit, "cm", 2)) scale = 96.0 / 2.54;
    else if (un == 2 && !memcmp(unit, "in", 2)) scale = 96.0;
    else if ((un == 2 && (!memcmp(unit, "em", 2) || !memcmp(unit, "ex", 2))) || (un == 3 && !memcmp(unit, "rem", 3)))
        return LEN_BAIL;
    else return LEN_INVALID;
    double r = v * scale;
    if (!isfinite(r)) return LEN_BAIL;
    *out = r;
    return LEN_VALUE;
}

/* tree._Walker.length: attribute absent or invalid -> the default (has = 0 for None). */
static int length(const Attr *at, double def, int def_has, double *out, int *has) {
    *out = def;
    *has = def_has;
    if (!at) return OK;
    double v;
    int r = to_user(at, &v);
    if (r == LEN_BAIL) return BAIL;
    if (r == LEN_ERR) return ERR;
    if (r == LEN_VALUE) { *out = v; *has = 1; }
    return OK;
}

/* ---------------------------------------------------------------- transforms (svgkit.transform) */

static void matmul(const double *p, const double *q, double *out) {
    double a1 = p[0], b1 = p[1], c1 = p[2], d1 = p[3], e1 = p[4], f1 = p[5];
    double a2 = q[0], b2 = q[1], c2 = q[2], d2 = q[3], e2 = q[4], f2 = q[5];
    out[0] = a1 * a2 + c1 * b2;
    out[1] = b1 * a2 + d1 * b2;
    out[2] = a1 * c2 + c1 * d2;
    out[3] = b1 * c2 + d1 * d2;
    out[4] = a1 * e2 + c1 * f2 + e1;
    out[5] = b1 * e2 + d1 * f2 + f1;
}

static inline double radians(double x) { return x * (Py_MATH_PI / 180.0); } /* math.radians */

/* parse_transform: 1 = valid (out set), 0 = invalid (the attribute is ignored), -1 = error. */
static int parse_transform(const char *t, Py_ssize_t n0, double out[6]) {
    Py_ssize_t a = 0, b = n0;
    strip(t, &a, &b);
    double r[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 0.0};
    Py_ssize_t pos = a;
    while (pos < b) {
        Py_ssize_t j = pos;
        while (j < b && svgk_is_space((unsigned char)t[j])) j++;
        if (j < b && t[j] == ',') j++;
        while (j < b && svgk_is_space((unsigned char)t[j])) j++;
        Py_ssize_t ns = j;
        while (j < b && is_alpha((unsigned char)t[j])) j++;
        Py_ssize_t nn = j - ns;
        if (nn == 0) return 0;
        while (j < b && svgk_is_space((unsigned char)t[j])) j++;
        if (j >= b || t[j] != '(') return 0;
        Py_ssize_t as = ++j;
        while (j < b && t[j] != ')') j++;
        if (j >= b) return 0;
        Py_ssize_t ae = j++;
        double v[7];
        int k, over;
        int got = numbers(t, as, ae, v, 7, &k, &over);
        if (got == ERR) return -1;
        if (got != OK || over) return 0;
        Span name = {t + ns, nn};
        double m[6];
        if (span_is(name, "matrix")) {
            if (k != 6) return 0;
            memcpy(m, v, sizeof m);
        } else if (span_is(name, "translate")) {
            if (k != 1 && k != 2) return 0;
            m[0] = 1.0; m[1] = 0.0; m[2] = 0.0; m[3] = 1.0; m[4] = v[0]; m[5] = k == 2 ? v[1] : 0.0;
        } else if (span_is(name, "scale")) {
            if (k != 1 && k != 2) return 0;
            m[0] = v[0]; m[1] = 0.0; m[2] = 0.0; m[3] = k == 2 ? v[1] : v[0]; m[4] = 0.0; m[5] = 0.0;
        } else if (span_is(name, "rotate")) {
            if (k != 1 && k != 3) return 0;
            double th = radians(v[0]);
            double c = cos(th), s = sin(th);
            double rot[6] = {c, s, -s, c, 0.0, 0.0};
            if (k == 3 && (v[1] != 0 || v[2] != 0)) {
                double t1[6] = {1.0, 0.0, 0.0, 1.0, v[1], v[2]};
                double t2[6] = {1.0, 0.0, 0.0, 1.0, -v[1], -v[2]};
                double tmp[6];
                matmul(t1, rot, tmp);
                matmul(tmp, t2, m);
            } else {
                memcpy(m, rot, sizeof m);
            }
        } else if (span_is(name, "skewX")) {
            if (k != 1) return 0;
            m[0] = 1.0; m[1] = 0.0; m[2] = tan(radians(v[0])); m[3] = 1.0; m[4] = 0.0; m[5] = 0.0;
        } else if (span_is(name, "skewY")) {
            if (k != 1) return 0;
            m[0] = 1.0; m[1] = tan(radians(v[0])); m[2] = 0.0; m[3] = 1.0; m[4] = 0.0; m[5] = 0.0;
        } else {
            return 0;
        }
        double nr[6];
        matmul(r, m, nr);
        memcpy(r, nr, sizeof r);
        pos = j;
        while (pos < b && (t[pos] == ' ' || t[pos] == '\t' || t[pos] == '\r' || t[pos] == '\n' || t[pos] == ','))
            pos++;
    }
    memcpy(out, r, sizeof r);
    return 1;
}

/* ---------------------------------------------------------------- shapes (svgkit.shapes) */

static const double K_ARC_HANDLE_UNSET = -1.0;
static double k_handle = -1.0; /* 4/3 tan(pi/8), shapes._K */

static int seg_line(Segs *g, double x0, double y0, double x1, double y1) {
    return svgk_push_seg(g, LINE, x0, y0, x0, y0, x1, y1, x1, y1);
}

static int seg_arc(Segs *g, double x0, double y0, double rx, double ry, double x1, double y1) {
    int r = svgk_push_arc(g, x0, y0, rx, ry, 0.0, 0, 1, x1, y1);
    return r < 0 ? -1 : 0; /* a line instead (None) adds nothing, as shapes._arc */
}

/* Python's min(a, b): a unless b < a. */
static inline double py_min(double a, double b) { return b < a ? b : a; }

static int shape_rect(Segs *g, double x, double y, double width, double height,
                      double rx, int has_rx, double ry, int has_ry, int *closed) {
    if (!(width > 0 && height > 0)) return 0;
    if (!has_rx || rx < 0) rx = (has_ry && ry >= 0) ? ry : 0.0;
    if (!has_ry || ry < 0) ry = rx;
    rx = py_min(rx, width / 2);
    ry = py_min(ry, height / 2);
    double x1 = x + width, y1 = y + height;
    if (rx <= 0 || ry <= 0) {
        if (seg_line(g, x, y, x1, y) || seg_line(g, x1, y, x1, y1) || seg_line(g, x1, y1, x, y1)) return -1;
    } else {
        if (x + rx < x1 - rx && seg_line(g, x + rx, y, x1 - rx, y)) return -1;
        if (seg_arc(g, x1 - rx, y, rx, ry, x1, y + ry)) return -1;
        if (y + ry < y1 - ry && seg_line(g, x1, y + ry, x1, y1 - ry)) return -1;
        if (seg_arc(g, x1, y1 - ry, rx, ry, x1 - rx, y1)) return -1;
        if (x + rx < x1 - rx && seg_line(g, x1 - rx, y1, x + rx, y1)) return -1;
        if (seg_arc(g, x + rx, y1, rx, ry, x, y1 - ry)) return -1;
        if (y + ry < y1 - ry && seg_line(g, x, y1 - ry, x, y + ry)) return -1;
        if (seg_arc(g, x, y + ry, rx, ry, x + rx, y)) return -1;
    }
    *closed = 1;
    return 0;
}

static int shape_ellipse(Segs *g, double cx, double cy, double rx, double ry, int *closed) {
    if (!(rx > 0 && ry > 0)) return 0;
    double kx = k_handle * rx, ky = k_handle * ry;
    double px[5] = {cx + rx, cx, cx - rx, cx, cx + rx};
    double py[5] = {cy, cy + ry, cy, cy - ry, cy};
    double tx[5] = {0.0, -kx, 0.0, kx, 0.0};
    double ty[5] = {ky, 0.0, -ky, 0.0, ky};
    for (int i = 0; i < 4; i++) {
        double x0 = px[i], y0 = py[i], x3 = px[i + 1], y3 = py[i + 1];
        if (svgk_push_seg(g, CUBIC, x0, y0, x0 + tx[i], y0 + ty[i], x3 - tx[i + 1], y3 - ty[i + 1], x3, y3))
            return -1;
    }
    *closed = 1;
    return 0;
}

/* ---------------------------------------------------------------- the walk (svgkit.tree) */

static int classify(Span local) {
    switch (local.n) {
    case 1:
        if (local.p[0] == 'g' || local.p[0] == 'a') return E_G;
        break;
    case 3:
        if (span_is(local, "svg")) return E_SVG;
        if (span_is(local, "use")) return E_BAIL;
        break;
    case 4:
        if (span_is(local, "path")) return E_PATH;
        if (span_is(local, "rect")) return E_RECT;
        if (span_is(local, "line")) return E_LINE;
        break;
    case 6:
        if (span_is(local, "circle")) return E_CIRCLE;
        if (span_is(local, "switch")) return E_BAIL;
        break;
    case 7:
        if (span_is(local, "ellipse")) return E_ELLIPSE;
        if (span_is(local, "polygon")) return E_POLYGON;
        break;
    case 8:
        if (span_is(local, "polyline")) return E_POLYLINE;
        break;
    }
    return E_OTHER;
}

static int stripped_is(const Attr *at, const char *lit) {
    Py_ssize_t a = 0, b = at->vn;
    strip(at->v, &a, &b);
    Span s = {at->v + a, b - a};
    return span_is(s, lit);
}

/* A style attribute the fast path can ignore: none of its declarations can touch geometry. */
static int style_ok(const Attr *at) {
    static const char *const words[] = {"display", "visibility", "transform"};
    const char *s = at->v;
    Py_ssize_t n = at->vn;
    if (memchr(s, '\\', (size_t)n)) return 0;
    for (int w = 0; w < 3; w++) {
        size_t ln = strlen(words[w]);
        for (Py_ssize_t i = 0; i + (Py_ssize_t)ln <= n; i++) {
            size_t k = 0;
            while (k < ln && (char)(s[i + (Py_ssize_t)k] | 0x20) == words[w][k]) k++;
            if (k == ln) return 0;
        }
    }
    return 1;
}

static int flat_emit(Doc *d);

/* Emit the path in d->g (subpaths d->subs): its command stream, placed into rows. */
static int emit(Doc *d) {
    Py_ssize_t nsubs = (Py_ssize_t)(d->subs.len / sizeof(Sub));
    if (nsubs == 0) return OK;
    if (d->flat) return flat_emit(d);
    const Sub *sp = (const Sub *)d->subs.data;
    Py_ssize_t nseg = (Py_ssize_t)d->g.kinds.len;
    const unsigned char *kinds = (const unsigned char *)d->g.kinds.data;
    const double *pts = (const double *)d->g.coords.data;
    d->stream.len = 0;
    for (Py_ssize_t j = 0; j < nsubs; j++) {
        Py_ssize_t a = sp[j].first, b = j + 1 < nsubs ? sp[j + 1].first : nseg;
        int r = svgk_stream_sub(&d->stream, kinds + a, pts + 8 * a, b - a, sp[j].closed);
        if (r < 0) return ERR;
        if (r > 0) return BAIL;
    }
    const Entry *st = (const Entry *)d->stream.data;
    Py_ssize_t end = (Py_ssize_t)(d->stream.len / sizeof(Entry));
    const double fmax = FLT_MAX;
    for (Py_ssize_t j = 0; j < end; j++)
        for (int q = 0; q < 8; q++)
            if (!(fabs(st[j].a[q]) <= fmax)) return BAIL; /* the reference raises (or keeps a NaN) */
    svgk_place(&d->rows, st, end, d->npaths++);
    return OK;
}

static int one_sub(Doc *d, int closed) {
    d->subs.len = 0;
    if (d->g.kinds.len == 0) return OK;
    if (svgk_buf_reserve(&d->subs, sizeof(Sub))) return ERR;
    Sub *s = (Sub *)d->subs.data;
    s->first = 0;
    s->closed = closed;
    d->subs.len = sizeof(Sub);
    return OK;
}

static const Attr *find_attr(const Attr *attrs, Py_ssize_t na, const char *name);

/* Does the element being walked have one of flatten's skip classes? (ASCII class lists
 * only, split as str.split() splits them.) */
static int skipped_class(Doc *d) {
    const Attr *cls = find_attr((const Attr *)d->attrs.data, (Py_ssize_t)(d->attrs.len / sizeof(Attr)), "class");
    if (!cls || cls->nonascii) return 0;
    const char *v = cls->v;
    Py_ssize_t n = cls->vn, i = 0;
    while (i < n) {
        while (i < n && svgk_is_space((unsigned char)v[i])) i++;
        Py_ssize_t a = i;
        while (i < n && !svgk_is_space((unsigned char)v[i])) i++;
        for (int k = 0; k < d->nskip && i > a; k++)
            if (d->skipkeys[k].n == i - a && memcmp(d->skipkeys[k].p, v + a, (size_t)(i - a)) == 0) return 1;
    }
    return 0;
}

/* The length of the path data's opening "M x y x y" (M or m, four numbers), 0 when it does
 * not open that way. */
static Py_ssize_t first_segment_prefix(const char *s, Py_ssize_t n) {
    Py_ssize_t i = 0;
    while (i < n && svgk_is_space((unsigned char)s[i])) i++;
    if (i >= n || (s[i] != 'M' && s[i] != 'm')) return 0;
    i++;
    for (int k = 0; k < 4; k++) {
        while (i < n && svgk_is_space((unsigned char)s[i])) i++;
        if (k > 0 && i < n && s[i] == ',') {
            i++;
            while (i < n && svgk_is_space((unsigned char)s[i])) i++;
        }
        Py_ssize_t len = svgk_number_len(s, i, n);
        if (len <= 0) return 0;
        i += len;
    }
    return i;
}

/* tree._Walker.shape for one shape element, with its ctm. */
static int shape(Doc *d, int kind, const Attr *const *kv, const double *ctm) {
    Segs *g = &d->g;
    g->kinds.len = g->coords.len = 0;
    d->subs.len = 0;
    int closed = 0;
    double v[8];
    int h[8];
    if (kind == E_PATH) {
        const Attr *at = kv[K_D];
        if (!at || at->vn == 0) return OK;
        if (at->nonascii) return BAIL;
        const char *err;
        char errbuf[64];
        Py_ssize_t off;
        const double *m = svgk_not_identity(ctm) ? ctm : NULL;
        Py_ssize_t head = d->flat && d->nskip && skipped_class(d) ? first_segment_prefix(at->v, at->vn) : 0;
        if (head > 0) {
            /* A path of a skipped class: whether load keeps it depends only on its having a
             * segment, and the first "M x y x y" gives it one whatever follows. */
            if (svgk_path_parse(at->v, head, m, g, &d->subs, &err, errbuf, &off)) return ERR;
            if (g->kinds.len > 0) {
                g->kinds.len = g->coords.len = 0;
                d->subs.len = 0;
                if (svgk_buf_reserve(&d->fskip, sizeof(int64_t))) return ERR;
                int64_t at_index = (int64_t)PyList_GET_SIZE(d->tags);
                memcpy(d->fskip.data + d->fskip.len, &at_index, sizeof at_index);
                d->fskip.len += sizeof at_index;
                return flat_emit(d);
            }
            g->kinds.len = g->coords.len = 0;
            d->subs.len = 0;
        }
        if (svgk_path_parse(at->v, at->vn, m, g, &d->subs, &err, errbuf, &off))
            return ERR;
        return emit(d);
    }
    int r = 0;
    if (kind == E_RECT) {
        TRY(length(kv[K_X], 0.0, 1, &v[0], &h[0]));
        TRY(length(kv[K_Y], 0.0, 1, &v[1], &h[1]));
        TRY(length(kv[K_WIDTH], 0.0, 1, &v[2], &h[2]));
        TRY(length(kv[K_HEIGHT], 0.0, 1, &v[3], &h[3]));
        TRY(length(kv[K_RX], 0.0, 0, &v[4], &h[4]));
        TRY(length(kv[K_RY], 0.0, 0, &v[5], &h[5]));
        if (kv[K_RX] && stripped_is(kv[K_RX], "auto")) h[4] = 0;
        r = shape_rect(g, v[0], v[1], v[2], v[3], v[4], h[4], v[5], h[5], &closed);
    } else if (kind == E_CIRCLE) {
        TRY(length(kv[K_R], 0.0, 1, &v[0], &h[0]));
        TRY(length(kv[K_CX], 0.0, 1, &v[1], &h[1]));
        TRY(length(kv[K_CY], 0.0, 1, &v[2], &h[2]));
        r = shape_ellipse(g, v[1], v[2], v[0], v[0], &closed);
    } else if (kind == E_ELLIPSE) {
        TRY(length(kv[K_RX], 0.0, 0, &v[0], &h[0]));
        TRY(length(kv[K_RY], 0.0, 0, &v[1], &h[1]));
        if (h[0] && v[0] < 0) h[0] = 0;
        if (h[1] && v[1] < 0) h[1] = 0;
        if (!h[0]) { v[0] = v[1]; h[0] = h[1]; }
        if (!h[1]) { v[1] = v[0]; h[1] = h[0]; }
        double rx = (h[0] && v[0] != 0.0) ? v[0] : 0.0; /* rx or 0.0 */
        double ry = (h[1] && v[1] != 0.0) ? v[1] : 0.0;
        TRY(length(kv[K_CX], 0.0, 1, &v[2], &h[2]));
        TRY(length(kv[K_CY], 0.0, 1, &v[3], &h[3]));
        r = shape_ellipse(g, v[2], v[3], rx, ry, &closed);
    } else if (kind == E_LINE) {
        TRY(length(kv[K_X1], 0.0, 1, &v[0], &h[0]));
        TRY(length(kv[K_Y1], 0.0, 1, &v[1], &h[1]));
        TRY(length(kv[K_X2], 0.0, 1, &v[2], &h[2]));
        TRY(length(kv[K_Y2], 0.0, 1, &v[3], &h[3]));
        r = seg_line(g, v[0], v[1], v[2], v[3]);
        closed = 0;
    } else { /* polyline, polygon */
        const Attr *at = kv[K_POINTS];
        Py_ssize_t n = at ? at->vn : 0;
        if (at && at->nonascii) return BAIL;
        const char *s = at ? at->v : "";
        /* numbers_prefix: the valid prefix, an odd count loses its last number. */
        Py_ssize_t i = 0;
        double prev = 0.0;
        Py_ssize_t count = 0;
        double cur[2] = {0, 0};
        while (i < n) {
            unsigned char c = (unsigned char)s[i];
            if (svgk_is_space(c) || c == ',') { i++; continue; }
            double val;
            Py_ssize_t m = svgk_number_value(s, i, n, &val);
            if (m < 0) return ERR;
            if (!m) break;
            i += m;
            if (count % 2 == 0) { prev = val; count++; continue; }
            count++;
            if (count == 2) { cur[0] = prev; cur[1] = val; continue; }
            if (seg_line(g, cur[0], cur[1], prev, val)) return ERR;
            cur[0] = prev; cur[1] = val;
        }
        closed = kind == E_POLYGON;
    }
    if (r < 0) return ERR;
    /* A rounded rect too small for any piece: the reference keeps a Path whose one
     * subpath has no segments (its tensors hold an M Z row for it). */
    if (g->kinds.len == 0 && kind == E_RECT && closed) return BAIL;
    if (g->kinds.len == 0) return OK;
    if (svgk_not_identity(ctm)) svgk_transform(g, ctm);
    TRY(one_sub(d, closed));
    return emit(d);
}

/* Root size, as tree._root_size and parse_tree compute it; BAIL where they raise or where
 * the size comes from the content. */
static int root_size(Doc *d, const Attr *const *kv) {
    double vb[4];
    int has_vb = 0;
    if (kv[K_VIEWBOX]) {
        const Attr *at = kv[K_VIEWBOX];
        if (at->nonascii) return BAIL;
        int k, over;
        int nr = numbers(at->v, 0, at->vn, vb, 4, &k, &over);
        if (nr == ERR) return ERR;
        if (nr == OK && !over && k == 4 && vb[2] > 0 && vb[3] > 0) {
            has_vb = 1;
            for (int q = 0; q < 4; q++) if (!isfinite(vb[q])) return BAIL;
        }
    }
    double w = 0, hgt = 0;
    int hw = 0, hh = 0;
    for (int axis = 0; axis < 2; axis++) {
        const Attr *at = kv[axis ? K_HEIGHT : K_WIDTH];
        if (!at) continue;
        Py_ssize_t a = 0, b = at->vn;
        strip(at->v, &a, &b);
        if (b > a && at->v[b - 1] == '%') return BAIL;
        double v;
        int r = to_user(at, &v);
        if (r == LEN_BAIL) return BAIL;
        if (r == LEN_ERR) return ERR;
        if (r == LEN_VALUE) {
            if (axis) { hgt = v; hh = 1; } else { w = v; hw = 1; }
        }
    }
    if (has_vb) {
        if (!hw && !hh) { w = vb[2]; hgt = vb[3]; hw = hh = 1; }
        else if (!hw) { w = hgt * vb[2] / vb[3]; hw = 1; }
        else if (!hh) { hgt = w * vb[3] / vb[2]; hh = 1; }
    }
    if ((hw && w <= 0) || (hh && hgt <= 0)) return BAIL;
    if (!hw || !hh) return BAIL;
    if (!isfinite(w) || !isfinite(hgt)) return BAIL;
    if (has_vb) memcpy(d->vb, vb, sizeof vb);
    else { d->vb[0] = 0.0; d->vb[1] = 0.0; d->vb[2] = w; d->vb[3] = hgt; }
    d->width = w;
    d->height = hgt;
    return OK;
}

/* RFC 3986 pchar without pct-encoded: unreserved, sub-delims, ':' and '@'. */
static inline int pchar(unsigned char c) {
    return (c | 0x20) >= 'a' && (c | 0x20) <= 'z' ? 1
           : (c >= '0' && c <= '9') || c == '-' || c == '.' || c == '_' || c == '~' || c == '!' || c == '$'
             || c == '&' || c == '\'' || c == '(' || c == ')' || c == '*' || c == '+' || c == ',' || c == ';'
             || c == '=' || c == ':' || c == '@';
}

static inline int hexdig(unsigned char c) {
    return (c >= '0' && c <= '9') || ((c | 0x20) >= 'a' && (c | 0x20) <= 'f');
}

/* A namespace name libxml2 certainly takes as a URI (it refuses a declaration whose value
 * does not parse): http(s)://host[:port][/path][?query][#fragment] or urn:..., with
 * RFC 3986 characters only. Anything else falls back. */
static int uri_ok(Span v) {
    const char *s = v.p;
    Py_ssize_t n = v.n, i;
    if (n >= 4 && memcmp(s, "urn:", 4) == 0) i = 4;
    else {
        if (n >= 7 && memcmp(s, "http://", 7) == 0) i = 7;
        else if (n >= 8 && memcmp(s, "https://", 8) == 0) i = 8;
        else return 0;
        Py_ssize_t h = i;
        while (i < n && (is_alpha((unsigned char)s[i]) || (s[i] >= '0' && s[i] <= '9') || s[i] == '-' || s[i] == '.'
                         || s[i] == '_' || s[i] == '~')) i++;
        if (i == h) return 0;
        if (i < n && s[i] == ':') { /* a port: libxml2 wants digits */
            Py_ssize_t p0 = ++i;
            while (i < n && s[i] >= '0' && s[i] <= '9') i++;
            if (i == p0) return 0;
        }
        if (i < n && s[i] != '/' && s[i] != '?' && s[i] != '#') return 0;
    }
    int part = 0; /* 0 path, 1 query, 2 fragment */
    for (; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        if (pchar(c) || c == '/') continue;
        if (c == '%' && i + 2 < n && hexdig((unsigned char)s[i + 1]) && hexdig((unsigned char)s[i + 2])) { i += 2; continue; }
        if (c == '?' && part >= 1) continue;
        if (c == '?' && part == 0) { part = 1; continue; }
        if (c == '#' && part < 2) { part = 2; continue; }
        return 0;
    }
    return 1;
}

static int lookup_ns(const Doc *d, Span prefix, int *kind) {
    const NsBind *b = (const NsBind *)d->ns.data;
    for (Py_ssize_t k = (Py_ssize_t)(d->ns.len / sizeof(NsBind)) - 1; k >= 0; k--)
        if (span_eq(b[k].prefix, prefix)) { *kind = b[k].kind; return 1; }
    return 0;
}

/* Attribute value s[a:b] -> Attr (normalized; decoded into d->vals when it must change). */
static int attr_value(Doc *d, Attr *at, Py_ssize_t a, Py_ssize_t b) {
    const char *s = d->s;
    int special = 0, nonascii = 0;
    Py_ssize_t j = a;
    for (; j + 8 <= b; j += 8) {
        uint64_t w = load8(s + j);
        if (has_byte(w, '<')) return BAIL;
        /* after check_chars the only bytes below 0x20 are tab, line feed and carriage return */
        if (has_byte(w, '&') | has_less(w, 0x20)) special = 1;
        if (w & HIGHS) nonascii = 1;
    }
    for (; j < b; j++) {
        unsigned char c = (unsigned char)s[j];
        if (c == '<') return BAIL;
        if (c == '&' || c == '\t' || c == '\n' || c == '\r') special = 1;
        else if (c >= 0x80) nonascii = 1;
    }
    at->nonascii = nonascii;
    if (!special) { at->v = s + a; at->vn = b - a; at->voff = -1; return OK; }
    if (svgk_buf_reserve(&d->vals, (size_t)(b - a) + 1)) return ERR; /* a reference never grows */
    at->voff = (Py_ssize_t)d->vals.len;
    char *o = d->vals.data + d->vals.len;
    Py_ssize_t k = 0;
    for (Py_ssize_t j = a; j < b; j++) {
        unsigned char c = (unsigned char)s[j];
        if (c == '&') {
            uint32_t cp;
            Py_ssize_t len = parse_ref(s, j, b, &cp);
            if (!len) return BAIL;
            j += len - 1;
            if (cp < 0x80) o[k++] = (char)cp;
            else {
                at->nonascii = 1;
                if (cp < 0x800) { o[k++] = (char)(0xC0 | (cp >> 6)); o[k++] = (char)(0x80 | (cp & 0x3F)); }
                else if (cp < 0x10000) {
                    o[k++] = (char)(0xE0 | (cp >> 12)); o[k++] = (char)(0x80 | ((cp >> 6) & 0x3F));
                    o[k++] = (char)(0x80 | (cp & 0x3F));
                } else {
                    o[k++] = (char)(0xF0 | (cp >> 18)); o[k++] = (char)(0x80 | ((cp >> 12) & 0x3F));
                    o[k++] = (char)(0x80 | ((cp >> 6) & 0x3F)); o[k++] = (char)(0x80 | (cp & 0x3F));
                }
            }
        } else if (c == '\r') {
            if (!(j + 1 < b && s[j + 1] == '\n')) o[k++] = ' '; /* \r\n is one line end */
        } else if (c == '\t' || c == '\n') {
            o[k++] = ' ';
        } else {
            o[k++] = (char)c;
        }
    }
    at->vn = k;
    d->vals.len += (size_t)k;
    return OK;
}

/* ---------------------------------------------------------------- flatten (svgkit.ingest.flatten) */

/* Short ASCII values, kept from call to call: scene paths repeat a few ("centerline",
 * "true", "NONE"); a str is immutable, so equal values may share one object. */
#define VAL_CACHE 1024
#define VAL_MAX 16
static struct { char text[VAL_MAX]; Py_ssize_t n; PyObject *str; } val_cache[VAL_CACHE];

/* The text of a decoded attribute value, as lxml gives it (UTF-8 checked before). */
static PyObject *value_str(const Attr *at) {
    if (at->nonascii) return PyUnicode_DecodeUTF8(at->v, at->vn, NULL);
    if (at->vn > VAL_MAX) return PyUnicode_DecodeASCII(at->v, at->vn, NULL);
    uint32_t h = 2166136261u; /* FNV-1a */
    for (Py_ssize_t k = 0; k < at->vn; k++) h = (h ^ (unsigned char)at->v[k]) * 16777619u;
    h = (h ^ (uint32_t)at->vn) & (VAL_CACHE - 1);
    if (val_cache[h].str && val_cache[h].n == at->vn && memcmp(val_cache[h].text, at->v, (size_t)at->vn) == 0) {
        Py_INCREF(val_cache[h].str);
        return val_cache[h].str;
    }
    PyObject *o = PyUnicode_DecodeASCII(at->v, at->vn, NULL);
    if (!o) return NULL;
    Py_XDECREF(val_cache[h].str);
    memcpy(val_cache[h].text, at->v, (size_t)at->vn);
    val_cache[h].n = at->vn;
    val_cache[h].str = o;
    Py_INCREF(o);
    return o;
}

/* Class tuples (tuple(cls.split())), the last few kept: an immutable tuple of str may be
 * shared by the paths whose class attributes are equal. */
#define CLS_CACHE 8
#define CLS_MAX 64
static struct { char text[CLS_MAX]; Py_ssize_t n; PyObject *tuple; } cls_cache[CLS_CACHE];
static int cls_next;

static PyObject *class_tuple(const Attr *cls) {
    int cacheable = !cls->nonascii && cls->vn <= CLS_MAX;
    if (cacheable)
        for (int k = 0; k < CLS_CACHE; k++)
            if (cls_cache[k].tuple && cls_cache[k].n == cls->vn && memcmp(cls_cache[k].text, cls->v, (size_t)cls->vn) == 0) {
                Py_INCREF(cls_cache[k].tuple);
                return cls_cache[k].tuple;
            }
    PyObject *cs = cls->nonascii ? PyUnicode_DecodeUTF8(cls->v, cls->vn, NULL) : PyUnicode_DecodeASCII(cls->v, cls->vn, NULL);
    if (!cs) return NULL;
    PyObject *words = PyUnicode_Split(cs, NULL, -1);
    Py_DECREF(cs);
    if (!words) return NULL;
    PyObject *t = PyList_AsTuple(words);
    Py_DECREF(words);
    if (t && cacheable) {
        int k = cls_next;
        cls_next = (cls_next + 1) % CLS_CACHE;
        Py_XDECREF(cls_cache[k].tuple);
        memcpy(cls_cache[k].text, cls->v, (size_t)cls->vn);
        cls_cache[k].n = cls->vn;
        cls_cache[k].tuple = t;
        Py_INCREF(t);
    }
    return t;
}

/* data-* key strings (ASCII names), kept from call to call: scene paths repeat a handful. */
#define KEY_CACHE 128
static struct { char name[48]; Py_ssize_t n; PyObject *str; } key_cache[KEY_CACHE];
static int key_count;

static PyObject *key_str(const char *p, Py_ssize_t n) {
    for (int k = 0; k < key_count; k++)
        if (key_cache[k].n == n && memcmp(key_cache[k].name, p, (size_t)n) == 0) {
            Py_INCREF(key_cache[k].str);
            return key_cache[k].str;
        }
    PyObject *o = PyUnicode_DecodeASCII(p, n, NULL);
    if (!o) return NULL;
    if (key_count < KEY_CACHE && n <= 48) {
        PyUnicode_InternInPlace(&o);
        memcpy(key_cache[key_count].name, p, (size_t)n);
        key_cache[key_count].n = n;
        key_cache[key_count].str = o;
        Py_INCREF(o);
        key_count++;
    }
    return o;
}

/* The element's unprefixed data-* attributes, in document order, into dict out (tree.emit:
 * {k[5:]: v for k, v in attrib.items() if k.startswith("data-")}). */
static int data_attrs(Doc *d, const Attr *attrs, Py_ssize_t na, PyObject *out) {
    for (Py_ssize_t a = 0; a < na; a++) {
        const Attr *at = &attrs[a];
        if (at->prefix.n || at->local.n < 5 || memcmp(at->local.p, "data-", 5) != 0) continue;
        PyObject *k = key_str(at->local.p + 5, at->local.n - 5);
        if (!k) return ERR;
        PyObject *v = value_str(at);
        if (!v) { Py_DECREF(k); return ERR; }
        int r = PyDict_SetItem(out, k, v);
        Py_DECREF(k);
        Py_DECREF(v);
        if (r < 0) return ERR;
    }
    return OK;
}

static const Attr *find_attr(const Attr *attrs, Py_ssize_t na, const char *name) {
    for (Py_ssize_t a = 0; a < na; a++)
        if (!attrs[a].prefix.n && span_is(attrs[a].local, name)) return &attrs[a];
    return NULL;
}

/* A <style> element (SVG namespace or none): the text tree._Walker reads from it, appended
 * to d->styles when its type makes it a CSS sheet. BAIL unless the text is plain ASCII
 * characters up to the end tag (no reference, no child, no carriage return). */
static int style_sheet(Doc *d, const Attr *attrs, Py_ssize_t na, int self_closing) {
    const Attr *type = find_attr(attrs, na, "type");
    if (type) { /* (el.get("type") or "text/css").strip().lower() in ("text/css", "") */
        if (type->nonascii) return BAIL;
        Py_ssize_t a = 0, b = type->vn;
        strip(type->v, &a, &b);
        if (b - a != 0) {
            if (b - a != 8) return OK;
            for (Py_ssize_t k = 0; k < 8; k++) {
                char c = type->v[a + k];
                if (c >= 'A' && c <= 'Z') c = (char)(c | 0x20);
                if (c != "text/css"[k]) return OK;
            }
        }
    }
    Py_ssize_t a = d->i, b = a;
    if (!self_closing) {
        const char *lt = memchr(d->s + a, '<', (size_t)(d->n - a));
        if (!lt || lt + 1 >= d->s + d->n || lt[1] != '/') return BAIL;
        b = lt - d->s;
    }
    for (Py_ssize_t j = a; j < b; j++) {
        unsigned char c = (unsigned char)d->s[j];
        if (c == '&' || c == '\r' || c >= 0x80) return BAIL;
    }
    PyObject *t = PyUnicode_DecodeASCII(d->s + a, b - a, NULL);
    if (!t) return ERR;
    int r = PyList_Append(d->styles, t);
    Py_DECREF(t);
    return r < 0 ? ERR : OK;
}

static const char *const TAG_NAMES[] = {
    [E_PATH] = "path", [E_RECT] = "rect", [E_CIRCLE] = "circle", [E_ELLIPSE] = "ellipse",
    [E_LINE] = "line", [E_POLYLINE] = "polyline", [E_POLYGON] = "polygon",
};
static PyObject *tag_strs[E_BAIL];

static int append_new(PyObject *list, PyObject *o) {
    if (!o) return ERR;
    int r = PyList_Append(list, o);
    Py_DECREF(o);
    return r < 0 ? ERR : OK;
}

/* A data-* value that is a list of SVG numbers separated by ASCII white space, every one
 * finite: appended to d->nums (their float() values, which np.array(value.split(),
 * np.float64) gives); 0 when it is not one (the caller then parses the text), -1 error. */
static int number_list(Doc *d, const Attr *at) {
    if (at->nonascii) return 0;
    const char *s = at->v;
    Py_ssize_t n = at->vn, i = 0;
    size_t mark = d->nums.len;
    while (i < n) {
        if (svgk_is_space((unsigned char)s[i])) { i++; continue; }
        double v;
        Py_ssize_t m = svgk_number_value(s, i, n, &v);
        if (m < 0) return -1;
        if (m == 0 || (i + m < n && !svgk_is_space((unsigned char)s[i + m])) || !isfinite(v)) {
            d->nums.len = mark;
            return 0;
        }
        if (svgk_buf_reserve(&d->nums, sizeof(double))) return -1;
        memcpy(d->nums.data + d->nums.len, &v, sizeof v);
        d->nums.len += sizeof v;
        i += m;
    }
    return 1;
}

/* The number lists of the element's numeric data-* keys: (start, end) per key into nums
 * (float64 index; -1, -1 where absent or not a plain list), appended to d->numspans;
 * None when the element has none of the keys. */
static int number_lists(Doc *d, const Attr *attrs, Py_ssize_t na) {
    Py_ssize_t se[16];
    int any = 0;
    for (int k = 0; k < d->nnum; k++) {
        se[2 * k] = se[2 * k + 1] = -1;
        for (Py_ssize_t a = 0; a < na; a++) {
            const Attr *at = &attrs[a];
            if (at->prefix.n || at->local.n != d->numkeys[k].n + 5 || memcmp(at->local.p, "data-", 5) != 0
                || memcmp(at->local.p + 5, d->numkeys[k].p, (size_t)d->numkeys[k].n) != 0)
                continue;
            Py_ssize_t start = (Py_ssize_t)(d->nums.len / sizeof(double));
            int r = number_list(d, at);
            if (r < 0) return ERR;
            if (r) {
                se[2 * k] = start;
                se[2 * k + 1] = (Py_ssize_t)(d->nums.len / sizeof(double));
                any = 1;
            }
            break;
        }
    }
    if (!any) {
        Py_INCREF(Py_None);
        return append_new(d->numspans, Py_None);
    }
    PyObject *t = PyTuple_New(2 * d->nnum);
    if (!t) return ERR;
    for (int k = 0; k < 2 * d->nnum; k++) {
        PyObject *v = PyLong_FromSsize_t(se[k]);
        if (!v) { Py_DECREF(t); return ERR; }
        PyTuple_SET_ITEM(t, k, v);
    }
    return append_new(d->numspans, t);
}

/* One path of the flat drawing: its segments and subpaths appended, its tag, id, classes
 * and data-* attributes (those of the element being walked). */
static int flat_emit(Doc *d) {
    Py_ssize_t nsubs = (Py_ssize_t)(d->subs.len / sizeof(Sub));
    Py_ssize_t nseg = (Py_ssize_t)d->g.kinds.len;
    const double *pts = (const double *)d->g.coords.data;
    uint64_t nonfinite = 0; /* an exponent of all ones: inf or NaN (an OR over all: vectorizes) */
    for (Py_ssize_t j = 0; j < 8 * nseg; j++) {
        uint64_t b;
        memcpy(&b, &pts[j], sizeof b);
        nonfinite |= (uint64_t)((b & 0x7FF0000000000000ULL) == 0x7FF0000000000000ULL);
    }
    if (nonfinite) return BAIL;
    Py_ssize_t seg0 = (Py_ssize_t)d->fk.len, sub0 = (Py_ssize_t)(d->fsub.len / (2 * sizeof(int64_t)));
    if (svgk_buf_reserve(&d->fk, (size_t)nseg) || svgk_buf_reserve(&d->fc, (size_t)nseg * 64)
        || svgk_buf_reserve(&d->fsub, (size_t)nsubs * 2 * sizeof(int64_t)) || svgk_buf_reserve(&d->fspan, 4 * sizeof(int64_t)))
        return ERR;
    memcpy(d->fk.data + d->fk.len, d->g.kinds.data, (size_t)nseg);
    d->fk.len += (size_t)nseg;
    memcpy(d->fc.data + d->fc.len, pts, (size_t)nseg * 64);
    d->fc.len += (size_t)nseg * 64;
    const Sub *sp = (const Sub *)d->subs.data;
    int64_t *so = (int64_t *)(d->fsub.data + d->fsub.len);
    for (Py_ssize_t j = 0; j < nsubs; j++) {
        so[2 * j] = (int64_t)(seg0 + sp[j].first);
        so[2 * j + 1] = sp[j].closed ? 1 : 0;
    }
    d->fsub.len += (size_t)nsubs * 2 * sizeof(int64_t);
    int64_t span[4] = {(int64_t)seg0, (int64_t)(seg0 + nseg), (int64_t)sub0, (int64_t)(sub0 + nsubs)};
    memcpy(d->fspan.data + d->fspan.len, span, sizeof span);
    d->fspan.len += sizeof span;

    const Attr *attrs = (const Attr *)d->attrs.data;
    Py_ssize_t na = (Py_ssize_t)(d->attrs.len / sizeof(Attr));
    if (!tag_strs[d->kind]) {
        tag_strs[d->kind] = PyUnicode_InternFromString(TAG_NAMES[d->kind]);
        if (!tag_strs[d->kind]) return ERR;
    }
    Py_INCREF(tag_strs[d->kind]);
    TRY(append_new(d->tags, tag_strs[d->kind]));
    const Attr *id = find_attr(attrs, na, "id");
    if (id) TRY(append_new(d->ids, value_str(id)));
    else { Py_INCREF(Py_None); TRY(append_new(d->ids, Py_None)); }
    const Attr *cls = find_attr(attrs, na, "class");
    PyObject *ct;
    if (cls && cls->vn) { /* tuple(cls.split()) */
        ct = class_tuple(cls);
    } else {
        ct = PyTuple_New(0);
    }
    TRY(append_new(d->classes, ct));
    PyObject *data = PyDict_New();
    if (!data) return ERR;
    if (data_attrs(d, attrs, na, data)) { Py_DECREF(data); return ERR; }
    TRY(append_new(d->datas, data));
    return number_lists(d, attrs, na);
}

/* A start tag at d->i ('<' then a name): scan it, resolve it, walk it. */
static int start_tag(Doc *d) {
    const char *s = d->s;
    Py_ssize_t n = d->n;
    Py_ssize_t j = d->i + 1;
    Py_ssize_t k = name_len(s, j, n);
    if (k <= 0) return BAIL;
    Span qname = {s + j, k};
    j += k;
    d->attrs.len = 0;
    d->vals.len = 0;
    int self_closing = 0;
    for (;;) {
        Py_ssize_t ws = j;
        while (j < n && xml_space((unsigned char)s[j])) j++;
        if (j >= n) return BAIL;
        if (s[j] == '>') { j++; break; }
        if (s[j] == '/') {
            if (j + 1 < n && s[j + 1] == '>') { j += 2; self_closing = 1; break; }
            return BAIL;
        }
        if (j == ws) return BAIL; /* attributes need white space between them */
        k = name_len(s, j, n);
        if (k <= 0) return BAIL;
        if (svgk_buf_reserve(&d->attrs, sizeof(Attr))) return ERR;
        Attr *at = (Attr *)(d->attrs.data + d->attrs.len);
        at->qname.p = s + j;
        at->qname.n = k;
        j += k;
        while (j < n && xml_space((unsigned char)s[j])) j++;
        if (j >= n || s[j] != '=') return BAIL;
        j++;
        while (j < n && xml_space((unsigned char)s[j])) j++;
        if (j >= n || (s[j] != '"' && s[j] != '\'')) return BAIL;
        const char *close = memchr(s + j + 1, s[j], (size_t)(n - j - 1));
        if (!close) return BAIL;
        Py_ssize_t va = j + 1, vb = close - s;
        TRY(split_qname(at->qname, &at->prefix, &at->local));
        TRY(attr_value(d, at, va, vb));
        d->attrs.len += sizeof(Attr);
        j = vb + 1;
    }
    d->i = j;
    Attr *attrs = (Attr *)d->attrs.data;
    Py_ssize_t na = (Py_ssize_t)(d->attrs.len / sizeof(Attr));
    for (Py_ssize_t a = 0; a < na; a++)
        if (attrs[a].voff >= 0) attrs[a].v = d->vals.data + attrs[a].voff;

    /* Limits: the reference raises past them (or libxml2 refuses the depth). */
    d->elements++;
    Py_ssize_t depth = d->nframes;
    if (d->elements > d->max_elements || depth > d->max_depth || depth >= DEPTH_CAP) return BAIL;

    /* Namespaces: this element's declarations, then its name and its attributes' prefixes. */
    Py_ssize_t ns_mark = (Py_ssize_t)d->ns.len;
    for (Py_ssize_t a = 0; a < na; a++) {
        Attr *at = &attrs[a];
        for (Py_ssize_t b = 0; b < a; b++)
            if (span_eq(attrs[b].qname, at->qname)) return BAIL; /* duplicate attribute */
        int is_default = at->prefix.n == 0 && span_is(at->local, "xmlns");
        if (!is_default && !span_is(at->prefix, "xmlns")) continue;
        NsBind nb;
        if (is_default) { nb.prefix.p = at->local.p; nb.prefix.n = 0; }
        else {
            nb.prefix = at->local;
            if (span_is(at->local, "xml") || span_is(at->local, "xmlns") || at->vn == 0) return BAIL;
        }
        Span val = {at->v, at->vn};
        if (span_is(val, XML_NS) || span_is(val, XMLNS_NS)) return BAIL;
        if (at->vn && !uri_ok(val)) return BAIL; /* libxml2 refuses what is not a URI */
        nb.kind = span_is(val, SVG_NS) ? NS_SVG : at->vn == 0 ? NS_EMPTY : NS_OTHER;
        if (svgk_buf_reserve(&d->ns, sizeof(NsBind))) return ERR;
        memcpy(d->ns.data + d->ns.len, &nb, sizeof nb);
        d->ns.len += sizeof(NsBind);
    }
    Span eprefix, elocal;
    TRY(split_qname(qname, &eprefix, &elocal));
    int ekind = NS_EMPTY;
    if (eprefix.n) {
        if (span_is(eprefix, "xml") || span_is(eprefix, "xmlns")) return BAIL;
        if (!lookup_ns(d, eprefix, &ekind) || ekind == NS_EMPTY) return BAIL;
    } else if (!lookup_ns(d, eprefix, &ekind)) {
        ekind = NS_EMPTY;
    }
    const Attr *kv[NKEYS];
    memset(kv, 0, sizeof kv);
    for (Py_ssize_t a = 0; a < na; a++) {
        Attr *at = &attrs[a];
        if (at->prefix.n) {
            if (span_is(at->prefix, "xmlns")) continue;
            int kind;
            if (!span_is(at->prefix, "xml") && (!lookup_ns(d, at->prefix, &kind) || kind == NS_EMPTY)) return BAIL;
            for (Py_ssize_t b = 0; b < a; b++)
                if (attrs[b].prefix.n && !span_is(attrs[b].prefix, "xmlns") && span_eq(attrs[b].local, at->local))
                    return BAIL; /* possibly the same namespaced attribute twice */
            continue;
        }
        for (int key = 0; key < NKEYS; key++) {
            const char *kn = KEY_NAMES[key];
            if (at->local.n == KEY_LENS[key] && at->local.p[0] == kn[0]
                && memcmp(at->local.p, kn, (size_t)at->local.n) == 0) {
                kv[key] = at;
                break;
            }
        }
    }
    int svg_name = ekind != NS_OTHER; /* tree._local: the SVG namespace or none */
    if (svg_name && span_is(elocal, "style")) { /* a style sheet applies everywhere */
        if (!d->flat) return BAIL;
        TRY(style_sheet(d, attrs, na, self_closing));
    }

    /* The walk. */
    Frame fr;
    fr.qname = qname;
    fr.ns_mark = ns_mark;
    fr.mode = MODE_SKIP;
    const Frame *parent = d->nframes ? &((const Frame *)d->frames.data)[d->nframes - 1] : NULL;
    if (!parent) {
        if (!svg_name || !span_is(elocal, "svg")) return BAIL; /* the reference raises */
        if (kv[K_TRANSFORM] || kv[K_REQEXT] || kv[K_SYSLANG]) return BAIL;
        if (kv[K_STYLE] && !style_ok(kv[K_STYLE])) return BAIL;
        TRY(root_size(d, kv));
        if (d->flat) TRY(data_attrs(d, attrs, na, d->rootdata));
        fr.ctm[0] = 1.0; fr.ctm[1] = 0.0; fr.ctm[2] = 0.0; fr.ctm[3] = 1.0; fr.ctm[4] = 0.0; fr.ctm[5] = 0.0;
        fr.hidden = 0;
        if (kv[K_VISIBILITY]) {
            if (kv[K_VISIBILITY]->nonascii) return BAIL;
            fr.hidden = stripped_is(kv[K_VISIBILITY], "hidden") || stripped_is(kv[K_VISIBILITY], "collapse");
        }
        if (kv[K_DISPLAY] && kv[K_DISPLAY]->nonascii) return BAIL; /* str.strip() knows Unicode spaces */
        fr.mode = kv[K_DISPLAY] && stripped_is(kv[K_DISPLAY], "none") ? MODE_SKIP : MODE_WALK;
    } else if (parent->mode == MODE_WALK && svg_name) {
        int kind = classify(elocal);
        if (kind == E_SVG || kind == E_BAIL) return BAIL;
        if (kind != E_OTHER) {
            if (kv[K_REQEXT] || kv[K_SYSLANG] || kv[K_TORIGIN]) return BAIL;
            if (kv[K_STYLE] && !style_ok(kv[K_STYLE])) return BAIL;
            if (kv[K_DISPLAY] && kv[K_DISPLAY]->nonascii) return BAIL; /* str.strip() knows Unicode spaces */
            int display_none = kv[K_DISPLAY] && stripped_is(kv[K_DISPLAY], "none");
            if (!display_none) {
                fr.hidden = parent->hidden;
                if (kv[K_VISIBILITY]) {
                    const Attr *vis = kv[K_VISIBILITY];
                    if (vis->nonascii) return BAIL;
                    if (!stripped_is(vis, "inherit"))
                        fr.hidden = stripped_is(vis, "hidden") || stripped_is(vis, "collapse");
                }
                memcpy(fr.ctm, parent->ctm, sizeof fr.ctm);
                if (kv[K_TRANSFORM]) {
                    if (kv[K_TRANSFORM]->nonascii) return BAIL;
                    double t[6];
                    int tr = parse_transform(kv[K_TRANSFORM]->v, kv[K_TRANSFORM]->vn, t);
                    if (tr < 0) return ERR;
                    if (tr) matmul(parent->ctm, t, fr.ctm);
                }
                if (kind == E_G) fr.mode = MODE_WALK;
                else if (!fr.hidden) { d->kind = kind; TRY(shape(d, kind, kv, fr.ctm)); }
            }
        }
    }
    if (self_closing) {
        d->ns.len = (size_t)ns_mark;
        return OK;
    }
    if (svgk_buf_reserve(&d->frames, sizeof(Frame))) return ERR;
    memcpy(d->frames.data + (size_t)d->nframes * sizeof(Frame), &fr, sizeof fr);
    d->nframes++;
    d->frames.len = (size_t)d->nframes * sizeof(Frame);
    return OK;
}

static int end_tag(Doc *d) { /* at "</" */
    Py_ssize_t j = d->i + 2;
    Py_ssize_t k = name_len(d->s, j, d->n);
    if (k <= 0 || d->nframes == 0) return BAIL;
    Span name = {d->s + j, k};
    j += k;
    while (j < d->n && xml_space((unsigned char)d->s[j])) j++;
    if (j >= d->n || d->s[j] != '>') return BAIL;
    Frame *top = &((Frame *)d->frames.data)[d->nframes - 1];
    if (!span_eq(top->qname, name)) return BAIL;
    d->ns.len = (size_t)top->ns_mark;
    d->nframes--;
    d->i = j + 1;
    return OK;
}

/* Misc before or after the root: white space, comments, PIs. 1 in *elem at a '<' + name. */
static int misc(Doc *d, int *elem) {
    *elem = 0;
    while (d->i < d->n) {
        char c = d->s[d->i];
        if (xml_space((unsigned char)c)) { d->i++; continue; }
        if (c != '<' || d->i + 1 >= d->n) return BAIL;
        char c1 = d->s[d->i + 1];
        if (c1 == '!') {
            if (d->i + 3 < d->n && d->s[d->i + 2] == '-' && d->s[d->i + 3] == '-') { TRY(skip_comment(d)); continue; }
            return BAIL; /* DOCTYPE, CDATA */
        }
        if (c1 == '?') { TRY(skip_pi(d)); continue; }
        *elem = 1;
        return OK;
    }
    return OK;
}

static int document(Doc *d) {
    const char *s = d->s;
    if (d->n > SIZE_CAP) return BAIL;
    TRY(check_chars((const unsigned char *)s, d->n));
    if (d->n >= 3 && (unsigned char)s[0] == 0xEF && (unsigned char)s[1] == 0xBB && (unsigned char)s[2] == 0xBF)
        d->i = 3;
    if (d->n - d->i >= 6 && memcmp(s + d->i, "<?xml", 5) == 0 && xml_space((unsigned char)s[d->i + 5]))
        TRY(xml_decl(d));
    int elem;
    TRY(misc(d, &elem));
    if (!elem) return BAIL; /* no root */
    TRY(start_tag(d));
    while (d->nframes > 0) {
        const char *lt = memchr(s + d->i, '<', (size_t)(d->n - d->i));
        if (!lt) return BAIL;
        Py_ssize_t at = lt - s;
        TRY(check_text(s, d->i, at));
        d->i = at;
        if (at + 1 >= d->n) return BAIL;
        char c1 = s[at + 1];
        if (c1 == '/') TRY(end_tag(d));
        else if (c1 == '!') {
            if (at + 3 < d->n && s[at + 2] == '-' && s[at + 3] == '-') TRY(skip_comment(d));
            else return BAIL; /* CDATA or a stray declaration */
        } else if (c1 == '?') TRY(skip_pi(d));
        else TRY(start_tag(d));
    }
    TRY(misc(d, &elem));
    if (elem) return BAIL; /* a second root */
    return OK;
}

const char svgk_tensorize_doc[] =
"tensorize(data, P, S, commands, args, arg_mask, command_mask, path_index, path_mask, continues,\n"
"          to_source, viewbox, size, max_depth, max_elements) -> dropped or None\n\n"
"svgkit.loads(data).to_tensors(P, S) in one pass over the bytes. The buffers (C-contiguous,\n"
"writable, uninitialized): commands [P*S] uint8, args [P*S*8] float32 (or float64, for\n"
"tests: the coordinates before rounding), arg_mask [P*S*4]\n"
"bool, command_mask [P*S] bool, path_index [P] int32, path_mask [P] bool, continues [P]\n"
"bool, to_source [6], viewbox [4] and size [2] float64; every byte of them is written.\n"
"Returns the dropped path count, or None for any document outside the subset that\n"
"svgkit.ingest lists (the caller then runs the reference, which gives the same result or\n"
"raises); the buffers hold nothing meaningful then.";

/* Scratch reused from call to call (every caller holds the GIL); trimmed when left large. */
static Doc scratch;
/* flatten makes Python objects during the walk, and an allocation may run a collection
 * whose finalizers could call tensorize or flatten again: the inner call answers None
 * (the caller's reference then runs) rather than reuse the scratch. */
static int scratch_busy;

static void trim(Buf *b) {
    if (b->cap > (1u << 20)) svgk_buf_free(b);
}

static int f64_buffer(PyObject *o, Py_buffer *v, Py_ssize_t count) {
    if (PyObject_GetBuffer(o, v, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) return -1;
    if (v->len != count * 8) {
        PyErr_SetString(PyExc_ValueError, "tensorize: to_source, viewbox and size hold 6, 4 and 2 float64");
        PyBuffer_Release(v);
        return -1;
    }
    return 0;
}

PyObject *svgk_tensorize(PyObject *self, PyObject *args) {
    const char *data;
    Py_ssize_t n, P, S, max_depth, max_elements;
    PyObject *o_cmd, *o_args, *o_mask, *o_cmask, *o_pidx, *o_pmask, *o_cont, *o_src, *o_vb, *o_size;
    if (!PyArg_ParseTuple(args, "y#nnOOOOOOOOOOnn", &data, &n, &P, &S, &o_cmd, &o_args, &o_mask, &o_cmask,
                          &o_pidx, &o_pmask, &o_cont, &o_src, &o_vb, &o_size, &max_depth, &max_elements))
        return NULL;
    if (k_handle == K_ARC_HANDLE_UNSET) {
        volatile double eighth = Py_MATH_PI / 8.0; /* libm's tan at run time, as math.tan: not folded */
        k_handle = 4.0 / 3.0 * tan(eighth);
    }
    Doc *d = &scratch;
    Py_buffer views[5], extra[5];
    int have = 0, nextra = 0;
    PyObject *result = NULL;
    Rows rows;
    if (svgk_rows_acquire(&rows, views, P, S, o_cmd, o_args, o_mask, o_pidx, o_cont, &have) < 0) goto out;
    if (PyObject_GetBuffer(o_cmask, &extra[0], PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) goto out;
    nextra = 1;
    if (PyObject_GetBuffer(o_pmask, &extra[1], PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) goto out;
    nextra = 2;
    if (extra[0].len != P * S || extra[1].len != P) {
        PyErr_SetString(PyExc_ValueError, "tensorize: command_mask must hold P*S and path_mask P bytes");
        goto out;
    }
    if (f64_buffer(o_src, &extra[2], 6) < 0) goto out;
    nextra = 3;
    if (f64_buffer(o_vb, &extra[3], 4) < 0) goto out;
    nextra = 4;
    if (f64_buffer(o_size, &extra[4], 2) < 0) goto out;
    nextra = 5;
    /* The scratch is set up only now: taking the buffers may have run Python code (a
     * __buffer__ method) that called tensorize itself. */
    if (scratch_busy) {
        Py_INCREF(Py_None);
        result = Py_None;
        goto out;
    }
    d->s = data;
    d->n = n;
    d->i = 0;
    d->attrs.len = d->vals.len = d->ns.len = d->frames.len = 0;
    d->subs.len = d->stream.len = 0;
    d->g.kinds.len = d->g.coords.len = 0;
    d->nframes = d->elements = d->npaths = 0;
    d->max_depth = max_depth;
    d->max_elements = max_elements;
    d->flat = 0;
    d->rows = rows;
    memset(d->rows.cmds, CMD_END, (size_t)(P * S));
    memset(d->rows.a32, 0, (size_t)(P * S * 8) * (d->rows.f64 ? sizeof(double) : sizeof(float)));
    memset(d->rows.mask, 0, (size_t)(P * S * 4));
    memset(d->rows.cont, 0, (size_t)P);
    for (Py_ssize_t r = 0; r < P; r++) d->rows.pidx[r] = -1;
    int rc = document(d);
    if (rc == OK) {
        unsigned char *cm = extra[0].buf, *pm = extra[1].buf;
        const unsigned char *cmds = d->rows.cmds;
        Py_ssize_t used = d->rows.row; /* rows past it are all END */
        for (Py_ssize_t k = 0; k < used * S; k++) cm[k] = cmds[k] != CMD_END;
        memset(cm + used * S, 0, (size_t)((P - used) * S));
        for (Py_ssize_t r = 0; r < P; r++) pm[r] = d->rows.pidx[r] >= 0;
        double *src = extra[2].buf, *vb = extra[3].buf, *size = extra[4].buf;
        src[0] = 1.0; src[1] = 0.0; src[2] = 0.0; src[3] = 1.0; src[4] = 0.0; src[5] = 0.0;
        memcpy(vb, d->vb, 4 * sizeof(double));
        size[0] = d->width;
        size[1] = d->height;
        result = PyLong_FromSsize_t(d->rows.dropped);
    } else if (rc == BAIL) {
        Py_INCREF(Py_None);
        result = Py_None;
    }
out:
    svgk_rows_release(views, have);
    for (int k = 0; k < nextra; k++) PyBuffer_Release(&extra[k]);
    if (scratch_busy) return result; /* the scratch is another call's */
    trim(&d->attrs);
    trim(&d->vals);
    trim(&d->ns);
    trim(&d->frames);
    trim(&d->g.kinds);
    trim(&d->g.coords);
    trim(&d->subs);
    trim(&d->stream);
    return result;
}

const char svgk_flatten_doc[] =
"flatten(data, max_depth, max_elements, numeric=()) -> tuple or None\n\n"
"The geometry and identifying attributes of svgkit.loads(data)'s paths in one pass over\n"
"the bytes, for the documents of svgkit.ingest's subset (plus <style> sheets, whose texts\n"
"are returned for the caller to check): (viewbox, width, height, root data, style texts,\n"
"tags, ids, classes, datas, kinds, points, spans, subs) with kinds uint8 [n], points\n"
"float64 [n*8], spans int64 [paths*4] (seg0, seg1, sub0, sub1) and subs int64 [subpaths*2]\n"
"(first segment, closed) as bytes, then numbers (float64 bytes) and numspans: per path None\n"
"or, for each data-* key named in numeric (at most 8, ASCII), (start, end) of its value's\n"
"numbers in numbers when it is a list of finite SVG numbers, else (-1, -1); then skipped:\n"
"int64 bytes, the paths of a class in skip (at most 8) whose path data opens with\n"
"\"M x y x y\": kept without geometry (no segments, no subpaths). None outside the subset.";

/* flatten's tuples of names (numeric keys, skip classes; NULL: none) as spans into their
 * str objects (the tuple holds them for the call): their count, or -1 with TypeError for
 * a name that is not ASCII str (or empty, with nonempty), ValueError for more than 8. */
static int names(PyObject *tuple, Span out[8], const char *what, int nonempty) {
    if (!tuple) return 0;
    Py_ssize_t m = PyTuple_GET_SIZE(tuple);
    if (m > 8) {
        PyErr_Format(PyExc_ValueError, "flatten: at most 8 %s", what);
        return -1;
    }
    for (Py_ssize_t k = 0; k < m; k++) {
        PyObject *name = PyTuple_GET_ITEM(tuple, k);
        if (!PyUnicode_Check(name) || !PyUnicode_IS_ASCII(name) || (nonempty && PyUnicode_GET_LENGTH(name) == 0)) {
            PyErr_Format(PyExc_TypeError, "flatten: %s are %sASCII str", what, nonempty ? "non-empty " : "");
            return -1;
        }
        out[k].p = (const char *)PyUnicode_DATA(name);
        out[k].n = PyUnicode_GET_LENGTH(name);
    }
    return (int)m;
}

PyObject *svgk_flatten(PyObject *self, PyObject *args) {
    const char *data;
    Py_ssize_t n, max_depth, max_elements;
    PyObject *numeric = NULL, *skip = NULL;
    if (!PyArg_ParseTuple(args, "y#nn|O!O!", &data, &n, &max_depth, &max_elements, &PyTuple_Type, &numeric,
                          &PyTuple_Type, &skip))
        return NULL;
    Span keys[8] = {{NULL, 0}}, skips[8] = {{NULL, 0}};
    int nnum = names(numeric, keys, "numeric keys", 0);
    int nskip = nnum < 0 ? -1 : names(skip, skips, "skip classes", 1);
    if (nskip < 0) return NULL;
    if (k_handle == K_ARC_HANDLE_UNSET) {
        volatile double eighth = Py_MATH_PI / 8.0;
        k_handle = 4.0 / 3.0 * tan(eighth);
    }
    if (scratch_busy) Py_RETURN_NONE;
    Doc *d = &scratch;
    PyObject *result = NULL;
    scratch_busy = 1;
    d->s = data;
    d->n = n;
    d->i = 0;
    d->attrs.len = d->vals.len = d->ns.len = d->frames.len = 0;
    d->subs.len = d->stream.len = 0;
    d->g.kinds.len = d->g.coords.len = 0;
    d->fk.len = d->fc.len = d->fspan.len = d->fsub.len = d->nums.len = 0;
    d->nnum = nnum;
    memcpy(d->numkeys, keys, sizeof keys);
    d->nskip = nskip;
    memcpy(d->skipkeys, skips, sizeof skips);
    d->fskip.len = 0;
    d->nframes = d->elements = d->npaths = 0;
    d->max_depth = max_depth;
    d->max_elements = max_elements;
    d->flat = 1;
    d->tags = PyList_New(0);
    d->ids = PyList_New(0);
    d->classes = PyList_New(0);
    d->datas = PyList_New(0);
    d->styles = PyList_New(0);
    d->rootdata = PyDict_New();
    d->numspans = PyList_New(0);
    if (d->tags && d->ids && d->classes && d->datas && d->styles && d->rootdata && d->numspans) {
        int rc = document(d);
        if (rc == OK) {
            result = Py_BuildValue(
                "((dddd)ddOOOOOOy#y#y#y#y#Oy#)", d->vb[0], d->vb[1], d->vb[2], d->vb[3], d->width, d->height,
                d->rootdata, d->styles, d->tags, d->ids, d->classes, d->datas,
                d->fk.data ? d->fk.data : "", (Py_ssize_t)d->fk.len, d->fc.data ? d->fc.data : "", (Py_ssize_t)d->fc.len,
                d->fspan.data ? d->fspan.data : "", (Py_ssize_t)d->fspan.len,
                d->fsub.data ? d->fsub.data : "", (Py_ssize_t)d->fsub.len,
                d->nums.data ? d->nums.data : "", (Py_ssize_t)d->nums.len, d->numspans,
                d->fskip.data ? d->fskip.data : "", (Py_ssize_t)d->fskip.len);
        } else if (rc == BAIL) {
            Py_INCREF(Py_None);
            result = Py_None;
        }
    }
    d->flat = 0;
    d->nskip = 0;
    Py_CLEAR(d->tags);
    Py_CLEAR(d->ids);
    Py_CLEAR(d->classes);
    Py_CLEAR(d->datas);
    Py_CLEAR(d->styles);
    Py_CLEAR(d->rootdata);
    Py_CLEAR(d->numspans);
    trim(&d->nums);
    trim(&d->fskip);
    trim(&d->attrs);
    trim(&d->vals);
    trim(&d->ns);
    trim(&d->frames);
    trim(&d->g.kinds);
    trim(&d->g.coords);
    trim(&d->subs);
    trim(&d->stream);
    if (d->fc.cap > (16u << 20)) { svgk_buf_free(&d->fk); svgk_buf_free(&d->fc); svgk_buf_free(&d->fspan); svgk_buf_free(&d->fsub); }
    scratch_busy = 0;
    return result;
}
