/*
 * fast_render: a single-threaded software rasteriser that reproduces, operation for operation, what pybullet's
 * TinyRenderer (bullet3 examples/TinyRenderer, pybullet 3.2.7) computes for getCameraImage(ER_TINY_RENDERER) without
 * its shadow-map pass: RGB, the OpenGL-style depth buffer and the segmentation mask.
 *
 * Identity with TinyRenderer depends on doing every float / double operation in the same type and the same order:
 * - dot products of its vec/mat templates run from the LAST component to the first, starting from 0;
 * - matrices are float, barycentric coordinates and the interpolated depth are double, the z-buffer is float and
 *   compared against the double depth;
 * - pixel (x, y) is sampled at the viewport coordinate (x, y) itself (no +0.5), rows are flipped at the end.
 * Build without contraction or fast-math (see docs/fast_renderer.md): an FMA or a reassociated sum changes bits.
 *
 * C ABI (ctypes): fr_render(); the scene is an array of fr_object, static per world, plus per-frame model matrices.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct {
    const float *verts;   /* nverts * 3, body frame (already float, as TinyRenderer stores them) */
    float *norms;         /* nverts * 3; normalised IN PLACE at every use, as Model::normal does (it drifts) */
    const float *uvs;     /* nverts * 2 */
    const int32_t *indices; /* nindices, triangles */
    int32_t nverts;
    int32_t nindices;
    /* texture or NULL: texel (x, y), y = 0 being the image's LAST row (TinyRenderer flips it), is the RGB of bytes
     * tex[4 * ((((y >> 2) * tex_tiles_x + (x >> 2)) << 4) + ((y & 3) << 2) + (x & 3))]: 4 x 4 tiles of RGBX,
     * one cache line each, so that neighbouring pixels mostly read one line */
    const uint8_t *tex;
    int32_t tex_w;
    int32_t tex_h;
    int32_t seg;          /* segmentation value written for this object */
    int32_t tex_tiles_x;  /* tiles per texture row: ceil(tex_w / 4) */
    /* work space owned by the caller, zeroed once: per-vertex results of the vertex shader, reused by the faces
     * sharing a vertex within one frame; valid while the vertex's normal no longer changes when normalised */
    float *vcache;        /* nverts * 10: clip xyzw, world xyz, transformed normal xyz */
    int32_t *vstamp;      /* nverts: frame number vcache was computed in */
    uint8_t *vstable;     /* nverts: 1 once normalising the stored normal leaves it unchanged */
    float bbox[6];        /* min xyz, max xyz of verts */
    int32_t *settled;     /* written here: 1 once a whole pass left every used normal unchanged */
} fr_object;

typedef float m4[4][4];

/* ---- the arithmetic of TinyRenderer's geometry.h, same order ---------------------------------------------- */

static float dotf(const float *a, const float *b, int n)
{
    float r = 0.0f;
    for (int i = n; i--;) r += a[i] * b[i];
    return r;
}

static double dotd(const double *a, const double *b, int n)
{
    double r = 0.0;
    for (int i = n; i--;) r += a[i] * b[i];
    return r;
}

static void mat_mul(const m4 a, const m4 b, m4 out)
{
    for (int i = 4; i--;)
        for (int j = 4; j--;) {
            float col[4] = {b[0][j], b[1][j], b[2][j], b[3][j]};
            out[i][j] = dotf(a[i], col, 4);
        }
}

static void mat_vec(const m4 a, const float v[4], float out[4])
{
    for (int i = 4; i--;) out[i] = dotf(a[i], v, 4);
}

/* determinant by cofactor expansion along row 0, i from the last column down, as dt<DIM>::det */
static float det_n(const float *m, int n, int stride);

static float cofactor_n(const float *m, int n, int stride, int row, int col)
{
    float minor[16];
    for (int i = n - 1; i--;)
        for (int j = n - 1; j--;)
            minor[i * 4 + j] = m[(i < row ? i : i + 1) * stride + (j < col ? j : j + 1)];
    return det_n(minor, n - 1, 4) * (float)((row + col) % 2 ? -1 : 1);
}

static float det_n(const float *m, int n, int stride)
{
    if (n == 1) return m[0];
    float r = 0.0f;
    for (int i = n; i--;) r += m[i] * cofactor_n(m, n, stride, 0, i);
    return r;
}

static void invert_transpose(const m4 m, m4 out)
{
    m4 adj;
    for (int i = 4; i--;)
        for (int j = 4; j--;) adj[i][j] = cofactor_n(&m[0][0], 4, 4, i, j);
    float tmp = dotf(adj[0], m[0], 4);
    for (int i = 4; i--;)
        for (int j = 4; j--;) out[i][j] = adj[i][j] / tmp;
}

static void normalize3(float v[3])
{
    float norm = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    float k = 1.0f / norm;
    for (int i = 3; i--;) v[i] *= k;
}

/* ---- per-frame state --------------------------------------------------------------------------------------- */

typedef struct {
    int w, h;
    float near_plane, far_plane;   /* the shader's, from the projection matrix */
    m4 viewport;
    float light[3], light_color[3];
    float ambient, diffuse, specular;
    uint8_t *rgb;                  /* w * h * 3, TinyRenderer's unflipped frame */
    float *zbuf;
    int32_t *seg;
    /* work space for one triangle, w * h entries each (see fr_work_bytes) */
    int32_t *cand_i;               /* pixel index of the candidate pixels */
    double *cand_d;                /* 10 * w * h: their barycentrics and depths */
    int32_t *frag_i;               /* pixel index of the fragments that passed the depth test */
    float *frag_f;                 /* 9 * w * h: their shading inputs and results */
    int64_t *frag_t;               /* their texel offsets */
} frame_t;

typedef struct {
    const fr_object *obj;
    int changed;        /* a stored normal changed when normalised during this pass */
    float rgba[4];
    float uv[2][3];     /* varying_uv: row = u / v, column = vertex */
    float nrm[3][3];    /* varying_nrm: row = component, column = vertex */
} shade_t;

/* Model::diffuse's texel for uv: its byte offset in the tiled texture (see fr_object.tex), -1 for no texture */
static int64_t texel_offset(const fr_object *o, const float uv_in[2])
{
    if (!(o->tex && o->tex_w && o->tex_h)) return -1;
    float uv[2];
    for (int k = 0; k < 2; k++) {
        double v = uv_in[k], frac;
        if (fabs(v) < 4194304.0) {
            frac = v - (double)(long long)v; /* = modf's fraction here (exact; a zero's sign cannot matter) */
        } else {
            double ipart;
            frac = modf(v, &ipart);
        }
        uv[k] = (float)frac;
        if (uv[k] < 0) uv[k] = uv[k] + 1;
    }
    int x = (int)(uv[0] * (float)o->tex_w), y = (int)(uv[1] * (float)o->tex_h);
    if (x < 0) x = 0;
    if (y < 0) y = 0;
    if (x >= o->tex_w) x = o->tex_w - 1;
    if (y >= o->tex_h) y = o->tex_h - 1;
    size_t tile = (size_t)(y >> 2) * (size_t)o->tex_tiles_x + (size_t)(x >> 2);
    return (int64_t)(4 * ((tile << 4) + (size_t)((y & 3) << 2) + (size_t)(x & 3)));
}

/* the fragments of one column that passed the depth test, as structure of arrays for the batched shading */
typedef struct {
    int n;
    int32_t *idx;
    float *bar[3], *bn[3], *uv[2], *diffuse;
    double *depth;
    int64_t *texel;
} frags_t;

/* Shader::fragment's interpolation and lighting for a batch (no shadow lookup: the shadow buffer holds -1e30 when
 * the pass is off, so shadow = 1); per lane the same float operations in the same order, so the loop vectorises
 * without changing a bit */
__attribute__((noinline)) static void shade_kernel(
    int count, const float *restrict b0, const float *restrict b1, const float *restrict b2, float *restrict n0,
    float *restrict n1, float *restrict n2, float *restrict u, float *restrict v, float *restrict d,
    const float m[3][3], const float t[2][3], float l0, float l1, float l2)
{
    const float m00 = m[0][0], m01 = m[0][1], m02 = m[0][2], m10 = m[1][0], m11 = m[1][1], m12 = m[1][2];
    const float m20 = m[2][0], m21 = m[2][1], m22 = m[2][2];
    const float t00 = t[0][0], t01 = t[0][1], t02 = t[0][2], t10 = t[1][0], t11 = t[1][1], t12 = t[1][2];
    for (int i = 0; i < count; i++) {
        float x = ((0.0f + m02 * b2[i]) + m01 * b1[i]) + m00 * b0[i];
        float y = ((0.0f + m12 * b2[i]) + m11 * b1[i]) + m10 * b0[i];
        float z = ((0.0f + m22 * b2[i]) + m21 * b1[i]) + m20 * b0[i];
        float k = 1.0f / sqrtf(x * x + y * y + z * z);
        x = x * k;
        y = y * k;
        z = z * k;
        u[i] = ((0.0f + t02 * b2[i]) + t01 * b1[i]) + t00 * b0[i];
        v[i] = ((0.0f + t12 * b2[i]) + t11 * b1[i]) + t10 * b0[i];
        float nl = ((0.0f + z * l2) + y * l1) + x * l0;
        d[i] = 0.f > nl ? 0.f : nl;
        n0[i] = x;
        n1[i] = y;
        n2[i] = z;
    }
}

static void shade_batch(const frame_t *f, const shade_t *s, frags_t *q)
{
    shade_kernel(q->n, q->bar[0], q->bar[1], q->bar[2], q->bn[0], q->bn[1], q->bn[2], q->uv[0], q->uv[1],
                 q->diffuse, s->nrm, s->uv, f->light[0], f->light[1], f->light[2]);
}

/* the rest of Shader::fragment for fragment i of the batch: specular, texture, colour arithmetic */
static void colour(const frame_t *f, const shade_t *s, const frags_t *q, int i, uint8_t out[3])
{
    float specular = 0.0f;
    if (f->specular != 0.0f) {
        float bn[3] = {q->bn[0][i], q->bn[1][i], q->bn[2][i]}, r[3];
        float d2 = dotf(bn, f->light, 3) * 2.f;
        for (int k = 3; k--;) r[k] = bn[k] * d2;
        for (int k = 3; k--;) r[k] -= f->light[k];
        normalize3(r);
        specular = powf(r[2] > 0.f ? r[2] : 0.f, 2.0f);
    }
    float diffuse = q->diffuse[i];
    uint8_t c[3] = {255, 255, 255};
    if (q->texel[i] >= 0) memcpy(c, s->obj->tex + q->texel[i], 3);
    for (int k = 0; k < 3; k++) {
        c[k] = (uint8_t)((float)c[k] * s->rgba[k]);
        float fc = f->ambient * (float)c[k] +
                   1.0f * (f->diffuse * diffuse + f->specular * specular) * (float)c[k] * f->light_color[k];
        int v = (int)(fc == fc ? fc : 0.f); /* NaN -> 0 as TinyRenderer's orgColor */
        out[k] = (uint8_t)(v < 255 ? v : 255);
    }
}

/*
 * our_gl.cpp's barycentric() split in two: the parts that do not depend on the pixel once per triangle, then per
 * pixel the same expressions on the same doubles, so every value is bit-for-bit what TinyRenderer computes.
 */
typedef struct {
    double ax, ay, s00, s01, s10, s11, uz;
} bary_t;

static int bary_setup(const float a[2], const float b[2], const float c[2], bary_t *t)
{
    t->ax = a[0];
    t->ay = a[1];
    t->s00 = (double)c[0] - t->ax;
    t->s01 = (double)b[0] - t->ax;
    t->s10 = (double)c[1] - t->ay;
    t->s11 = (double)b[1] - t->ay;
    t->uz = t->s00 * t->s11 - t->s01 * t->s10;
    return fabs(t->uz) > 1e-2; /* else TinyRenderer returns (-1, 1, 1) for every pixel: nothing is drawn */
}

/* the barycentric coordinates without the early rejection (the shading of a clipped triangle needs them all) */
static void bary_full(const bary_t *t, int px, int py, double out[3])
{
    double s02 = t->ax - (double)(float)px, s12 = t->ay - (double)(float)py;
    double ux = t->s01 * s12 - s02 * t->s11;
    double uy = s02 * t->s10 - t->s00 * s12;
    out[0] = 1. - (ux + uy) / t->uz;
    out[1] = uy / t->uz;
    out[2] = ux / t->uz;
}

/* screen points of a clip-space triangle (clip[row][vertex]): x/w, y/w after the viewport, and w */
static void screen(const frame_t *f, const float clip[4][3], float pts2[3][2], float w[3])
{
    for (int j = 0; j < 3; j++) {
        float v[4] = {clip[0][j], clip[1][j], clip[2][j], clip[3][j]}, s[4];
        mat_vec(f->viewport, v, s);
        w[j] = s[3];
        pts2[j][0] = s[0] / s[3];
        pts2[j][1] = s[1] / s[3];
    }
}

static double perspective_bc(const double bc_screen[3], const float w[3], const float clip[4][3], double bc[3])
{
    for (int k = 0; k < 3; k++) bc[k] = bc_screen[k] / (double)w[k];
    double sum = bc[0] + bc[1] + bc[2];
    for (int k = 3; k--;) bc[k] = bc[k] / sum;
    double cz[3] = {clip[2][0], clip[2][1], clip[2][2]};
    return -1. * dotd(cz, bc, 3);
}

/* the pixels of one triangle that pass the cheap tests, with their barycentrics and depths */
typedef struct {
    int n;
    int32_t *idx;
    double *ux, *uy, *b[3], *bc[3], *depth;
} cands_t;

/* Narrow [*lo, *hi] (pixel rows) to where A + B * y >= 0 may hold, allowing an error of e in the function and one
 * pixel more: a conservative bound, never a test (the exact tests run on every row left); NaNs narrow nothing */
static void narrow(double a, double b, double e, double *lo, double *hi)
{
    if (b > e) {
        double r = (-a - e) / b - 1.0;
        if (r > *lo) *lo = r;
    } else if (b < -e) {
        double r = (a + e) / -b + 1.0;
        if (r < *hi) *hi = r;
    } else if (a + fabs(b) * (fabs(*lo) + fabs(*hi)) < -2.0 * e) {
        *hi = *lo - 1.0; /* (nearly) constant in y and negative with margin: no row */
    }
}

/* rows of column x worth testing: the three conditions of barycentric() solved for y with margins */
static void column_rows(const bary_t *t, double s02, double lim, int sign, double *lo, double *hi)
{
    double a1 = t->s01 * t->ay - s02 * t->s11, b1 = -t->s01;      /* ux(y) = a1 + b1 * y */
    double a2 = s02 * t->s10 - t->s00 * t->ay, b2 = t->s00;       /* uy(y) = a2 + b2 * y */
    double ymax = fabs(*lo) + fabs(*hi) + fabs(t->ay);
    double e = 1e-9 * (fabs(t->s01) * ymax + fabs(s02 * t->s11) + fabs(s02 * t->s10) + fabs(t->s00) * ymax +
                       fabs(lim)) + 1e-200;
    narrow(sign * a1, sign * b1, e, lo, hi);
    narrow(sign * a2, sign * b2, e, lo, hi);
    narrow(sign * (lim - (a1 + a2)), -sign * (b1 + b2), e, lo, hi); /* a(y) <= lim (uz > 0), >= lim (uz < 0) */
}

/* Phase 1 of a triangle: the sign tests of barycentric() that need no division, over its bounding box, columns
 * outer as TinyRenderer loops (the order does not matter: a triangle covers a pixel once) */
static void triangle_candidates(const bary_t *t, const float bmin[2], const float bmax[2], int w, cands_t *c)
{
    int n = 0, pos = t->uz > 0, neg = t->uz < 0;
    double lim = t->uz * 1.000001;
    /* TinyRenderer's rows: y from (int)bmin while (float)y <= bmax; bmin >= 0 and bmax <= h - 1 < 2^24, so the
     * last one is floor(bmax) (none if bmax < (int)bmin, or NaN) */
    int ybeg = (int)bmin[1], yend = (float)ybeg <= bmax[1] ? (int)floorf(bmax[1]) : ybeg - 1;
    for (int x = (int)bmin[0]; (float)x <= bmax[0]; x++) {
        double s02 = t->ax - (double)(float)x;
        int y0 = ybeg, y1 = yend;
        if (y1 < y0) break;
        double lo = y0, hi = y1;
        column_rows(t, s02, lim, pos ? 1 : -1, &lo, &hi);
        if (lo > (double)y0) y0 = lo < (double)y1 ? (int)ceil(lo) : y1 + 1;
        if (hi < (double)y1) y1 = hi >= (double)y0 ? (int)floor(hi) : y0 - 1;
        for (int y = y0; y <= y1; y++) {
            double s12 = t->ay - (double)(float)y;
            double ux = t->s01 * s12 - s02 * t->s11;
            double uy = s02 * t->s10 - t->s00 * s12;
            /* b0 = 1 - (ux + uy) / uz < 0 exactly when the quotient exceeds 1: reject only where it surely does;
             * bitwise, not short-circuit, operators: no branch to mispredict along the triangle's edges */
            double a = ux + uy;
            int out = (pos & ((ux < 0) | (uy < 0) | (a > lim))) | (neg & ((ux > 0) | (uy > 0) | (a < lim)));
            c->idx[n] = x + y * w;
            c->ux[n] = ux;
            c->uy[n] = uy;
            n += !out;
        }
    }
    c->n = n;
}

/* Phase 2: barycentric() and the perspective correction of triangle(), branch-free over the candidates so that
 * the divisions pipeline (and vectorise: each lane does the same IEEE operations in the same order as
 * perspective_bc; separate restrict arguments, as gcc vectorises this only so) */
__attribute__((noinline)) static void depths_kernel(
    int n, const double *restrict ux, const double *restrict uy, double *restrict ob0, double *restrict ob1,
    double *restrict ob2, double *restrict op0, double *restrict op1, double *restrict op2, double *restrict od,
    double uz, double w0, double w1, double w2, double cz0, double cz1, double cz2)
{
    for (int i = 0; i < n; i++) {
        double b0 = 1. - (ux[i] + uy[i]) / uz, b1 = uy[i] / uz, b2 = ux[i] / uz;
        double q0 = b0 / w0, q1 = b1 / w1, q2 = b2 / w2;
        double sum = q0 + q1 + q2;
        double p2 = q2 / sum, p1 = q1 / sum, p0 = q0 / sum;
        ob0[i] = b0;
        ob1[i] = b1;
        ob2[i] = b2;
        op0[i] = p0;
        op1[i] = p1;
        op2[i] = p2;
        od[i] = -1. * (((0. + cz2 * p2) + cz1 * p1) + cz0 * p0);
    }
}

static void candidate_depths(const bary_t *t, const float w[3], const float clip[4][3], cands_t *c)
{
    depths_kernel(c->n, c->ux, c->uy, c->b[0], c->b[1], c->b[2], c->bc[0], c->bc[1], c->bc[2], c->depth, t->uz,
                  w[0], w[1], w[2], clip[2][0], clip[2][1], clip[2][2]);
}

/* triangle() (org == NULL) and triangleClipped() (shading from the unclipped triangle org) of our_gl.cpp */
static void raster(frame_t *f, const shade_t *s, const float clip[4][3], const float org[4][3])
{
    float pts2[3][2], w[3];
    screen(f, clip, pts2, w);
    float bmin[2] = {FLT_MAX, FLT_MAX}, bmax[2] = {-FLT_MAX, -FLT_MAX};
    float clampv[2] = {(float)(f->w - 1), (float)(f->h - 1)};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 2; j++) {
            float mn = bmin[j] < pts2[i][j] ? bmin[j] : pts2[i][j];
            bmin[j] = 0.f > mn ? 0.f : mn;
            float mx = bmax[j] > pts2[i][j] ? bmax[j] : pts2[i][j];
            bmax[j] = clampv[j] < mx ? clampv[j] : mx;
        }
    bary_t tb, ob = {0, 0, 0, 0, 0, 0, 0};
    float opts2[3][2], ow[3];
    if (!bary_setup(pts2[0], pts2[1], pts2[2], &tb)) return;
    int org_ok = 0;
    if (org) {
        screen(f, org, opts2, ow);
        org_ok = bary_setup(opts2[0], opts2[1], opts2[2], &ob);
    }
    cands_t c;
    size_t cap = (size_t)f->w * (size_t)f->h;
    c.idx = f->cand_i;
    c.ux = f->cand_d;
    c.uy = f->cand_d + cap;
    for (int k = 0; k < 3; k++) {
        c.b[k] = f->cand_d + (size_t)(2 + k) * cap;
        c.bc[k] = f->cand_d + (size_t)(5 + k) * cap;
    }
    c.depth = f->cand_d + (size_t)8 * cap;
    frags_t q;
    q.idx = f->frag_i;
    for (int k = 0; k < 3; k++) {
        q.bar[k] = f->frag_f + (size_t)k * cap;
        q.bn[k] = f->frag_f + (size_t)(3 + k) * cap;
    }
    q.uv[0] = f->frag_f + (size_t)6 * cap;
    q.uv[1] = f->frag_f + (size_t)7 * cap;
    q.diffuse = f->frag_f + (size_t)8 * cap;
    q.depth = f->cand_d + (size_t)9 * cap;
    q.texel = f->frag_t;
    triangle_candidates(&tb, bmin, bmax, f->w, &c);
    candidate_depths(&tb, w, clip, &c);
    q.n = 0;
    for (int i = 0; i < c.n; i++) {
        int32_t idx = c.idx[i];
        double depth = c.depth[i], bc[3] = {c.bc[0][i], c.bc[1][i], c.bc[2][i]};
        if (c.b[0][i] < 0 || c.b[1][i] < 0 || c.b[2][i] < 0 || (double)f->zbuf[idx] > depth) continue;
        if (org) {
            double bcs2[3] = {-1., 1., 1.};
            if (org_ok) bary_full(&ob, idx % f->w, idx / f->w, bcs2);
            perspective_bc(bcs2, ow, org, bc);
        } else if (depth < (double)-f->far_plane || depth > (double)f->near_plane) {
            continue;
        }
        for (int k = 0; k < 3; k++) q.bar[k][q.n] = (float)bc[k];
        q.idx[q.n] = idx;
        q.depth[q.n] = depth;
        q.n++;
    }
    shade_batch(f, s, &q);
    for (int i = 0; i < q.n; i++) { /* the texel loads miss the cache: start them all before using one */
        float uv[2] = {q.uv[0][i], q.uv[1][i]};
        q.texel[i] = texel_offset(s->obj, uv);
        if (q.texel[i] >= 0) __builtin_prefetch(s->obj->tex + q.texel[i]);
    }
    for (int i = 0; i < q.n; i++) {
        uint8_t px[3];
        colour(f, s, &q, i, px);
        f->zbuf[q.idx[i]] = (float)q.depth[i];
        f->seg[q.idx[i]] = s->obj->seg;
        memcpy(f->rgb + (size_t)q.idx[i] * 3, px, 3);
    }
}

/* ---- near-plane clipping (clipTriangleAgainstNearplane of TinyRenderer.cpp) ---------------------------------- */

static int clip_edge(const float tri[4][3], int a, int b, float verts[][4], int n)
{
    float v0[4], v1[4];
    for (int k = 0; k < 4; k++) {
        v0[k] = tri[k][a];
        v1[k] = tri[k][b];
    }
    int in0 = v0[3] > 0.f && v0[2] > -v0[3], in1 = v1[3] > 0.f && v1[2] > -v1[3];
    if (!in0 && !in1) return n;
    if (in0 != in1) {
        float d0 = v0[2] + v0[3], d1 = v1[2] + v1[3];
        float factor = (float)(1.0 / (double)(d1 - d0)), nv[4];
        for (int k = 4; k--;) nv[k] = (v0[k] * d1 - v1[k] * d0) * factor;
        memcpy(in0 ? v1 : v0, nv, sizeof nv);
    }
    memcpy(verts[n++], v0, sizeof v0);
    memcpy(verts[n++], v1, sizeof v1);
    return n;
}

/* 0: draw unclipped; -1: discard; k > 0: k fan triangles in out */
static int clip_near(const float tri[4][3], float out[4][4][3])
{
    if (tri[3][0] < 0 && tri[3][1] < 0 && tri[3][2] < 0) return -1;
    if (tri[3][0] >= 0 && tri[3][1] >= 0 && tri[3][2] >= 0) return 0;
    float v[6][4];
    int n = clip_edge(tri, 0, 1, v, 0);
    n = clip_edge(tri, 1, 2, v, n);
    n = clip_edge(tri, 2, 0, v, n);
    if (n < 3) return -1;
    int k = 0;
    for (int i = 1; i < n - 1; i++, k++)
        for (int r = 0; r < 4; r++) {
            out[k][r][0] = v[0][r];
            out[k][r][1] = v[i][r];
            out[k][r][2] = v[i + 1][r];
        }
    return k;
}

/* ---- one object (TinyRenderer::renderObject) ------------------------------------------------------------- */

typedef struct {
    m4 model, pmv, inv_model;
    double eye[3];
} object_mats;

/* Shader::vertex for vertex vi of a face; the stored normal is normalised in place at every use, as
 * Model::normal does, until that leaves it unchanged (it then stays unchanged, so the call is skipped) */
static void vertex(const fr_object *o, const object_mats *m, shade_t *s, int j, int vi, int frame, float clip[4][3],
                   double world[3])
{
    s->uv[0][j] = o->uvs[vi * 2];
    s->uv[1][j] = o->uvs[vi * 2 + 1];
    float *n = o->norms + vi * 3, *c = o->vcache + (size_t)vi * 10;
    int changed = 0;
    if (!o->vstable[vi]) {
        float before[3] = {n[0], n[1], n[2]};
        normalize3(n);
        changed = memcmp(before, n, sizeof before) != 0;
        o->vstable[vi] = (uint8_t)!changed;
        s->changed |= changed;
    }
    if (changed || o->vstamp[vi] != frame) {
        float n4[4] = {n[0], n[1], n[2], 0.f}, tn[4];
        mat_vec(m->inv_model, n4, tn);
        const float *p = o->verts + vi * 3;
        float p4[4] = {p[0] * 1.f, p[1] * 1.f, p[2] * 1.f, 1.f}, wv[4];
        mat_vec(m->pmv, p4, c);
        mat_vec(m->model, p4, wv);
        memcpy(c + 4, wv, 3 * sizeof(float));
        memcpy(c + 7, tn, 3 * sizeof(float));
        o->vstamp[vi] = frame;
    }
    for (int k = 0; k < 4; k++) clip[k][j] = c[k];
    for (int k = 0; k < 3; k++) world[k] = c[4 + k];
    for (int k = 0; k < 3; k++) s->nrm[k][j] = c[7 + k];
}

static int back_facing(const double w[3][3], const double eye[3])
{
    double e1[3], e2[3], n[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = w[1][k] - w[0][k];
        e2[k] = w[2][k] - w[0][k];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    return (w[0][0] - eye[0]) * n[0] + (w[0][1] - eye[1]) * n[1] + (w[0][2] - eye[2]) * n[2] >= 0;
}

/* the normalisations an object's vertex shader calls would do, without the rest of it */
static void normalise_only(const fr_object *o)
{
    int changed = 0;
    for (int i = 0; i + 2 < o->nindices; i += 3)
        for (int j = 0; j < 3; j++) {
            int vi = o->indices[i + j];
            if (o->vstable[vi]) continue;
            float *n = o->norms + vi * 3, before[3] = {n[0], n[1], n[2]};
            normalize3(n);
            int c = memcmp(before, n, sizeof before) != 0;
            o->vstable[vi] = (uint8_t)!c;
            changed |= c;
        }
    *o->settled = !changed;
}

/* 1 if an unclipped triangle (all w >= 0) lies beyond one side plane of the frustum with a margin: every screen
 * coordinate is then past the image edge by far more than rounding, so its clamped box is empty */
static int beside_frustum(const float c[4][3])
{
    int out[4] = {1, 1, 1, 1};
    for (int j = 0; j < 3; j++) {
        double x = c[0][j], y = c[1][j], w = c[3][j], e = 1e-4 * (fabs(x) + fabs(y) + fabs(w)) + 1e-6;
        out[0] &= x - w > e;
        out[1] &= x + w < -e;
        out[2] &= y - w > e;
        out[3] &= y + w < -e;
    }
    return out[0] | out[1] | out[2] | out[3];
}

/* 1 if no triangle of the object can reach a pixel: every corner of its box is behind the camera, or beyond one
 * side plane of the frustum (x > w, x < -w, y > w, y < -w in clip space), with a wide margin for rounding; the
 * vertices are convex combinations of the corners, so each triangle would be discarded or have an empty box */
static int off_screen(const fr_object *o, const m4 pmv)
{
    int all[5] = {1, 1, 1, 1, 1};
    for (int c = 0; c < 8; c++) {
        float p[4] = {o->bbox[c & 1 ? 3 : 0], o->bbox[c & 2 ? 4 : 1], o->bbox[c & 4 ? 5 : 2], 1.f}, q[4];
        mat_vec(pmv, p, q);
        double x = q[0], y = q[1], w = q[3], e = 1e-3 * (fabs(x) + fabs(y) + fabs(w)) + 1e-6;
        all[0] &= w < -e;
        all[1] &= x - w > e;
        all[2] &= x + w < -e;
        all[3] &= y - w > e;
        all[4] &= y + w < -e;
    }
    return all[0] | all[1] | all[2] | all[3] | all[4];
}

static void render_object(frame_t *f, const fr_object *o, const float rgba[4], const object_mats *m, int frame)
{
    if (off_screen(o, m->pmv)) {
        /* nothing to draw, but TinyRenderer's vertex shader still normalises the stored normals, in face order */
        if (!*o->settled) normalise_only(o);
        return;
    }
    shade_t s;
    s.obj = o;
    s.changed = 0;
    memcpy(s.rgba, rgba, sizeof s.rgba);
    for (int i = 0; i + 2 < o->nindices; i += 3) {
        float clip[4][3];
        double world[3][3];
        for (int j = 0; j < 3; j++) vertex(o, m, &s, j, o->indices[i + j], frame, clip, world[j]);
        if (back_facing(world, m->eye)) continue;
        float parts[4][4][3];
        int k = clip_near(clip, parts);
        if (k == 0 && beside_frustum(clip)) continue;
        if (k == 0) raster(f, &s, clip, NULL);
        for (int t = 0; t < k; t++) raster(f, &s, parts[t], clip);
    }
    *o->settled = !s.changed;
}

static void load_m4(const float *src, m4 dst)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) dst[i][j] = src[i * 4 + j];
}

/* the end of render() and copyCameraImageData: rows flipped, RGBA, the [0, 1] depth of the z-buffer */
static void write_output(int w, int h, float near_plane, float far_plane, const uint8_t *rgb_work,
                         const float *zbuf_work, uint8_t *rgba, float *depth, int32_t *seg)
{
    for (int y = 0; y < h; y++) {
        int sy = h - 1 - y;
        for (int x = 0; x < w; x++) {
            size_t src = (size_t)x + (size_t)sy * (size_t)w, dst = (size_t)x + (size_t)y * (size_t)w;
            memcpy(rgba + dst * 4, rgb_work + src * 3, 3);
            rgba[dst * 4 + 3] = 255;
            float zc = -zbuf_work[src];
            depth[dst] = (float)((double)(far_plane * (near_plane + zc)) /
                                 (2. * far_plane * near_plane + (double)(far_plane * zc) - (double)(near_plane * zc)));
        }
    }
    /* the segmentation buffer was written unflipped in place: flip it now */
    for (int y = 0; y < h / 2; y++) {
        int32_t *top = seg + (size_t)y * (size_t)w, *bottom = seg + (size_t)(h - 1 - y) * (size_t)w;
        for (int x = 0; x < w; x++) {
            int32_t t = top[x];
            top[x] = bottom[x];
            bottom[x] = t;
        }
    }
}

/* bytes of the work space fr_render needs for a w x h frame */
size_t fr_work_bytes(int w, int h)
{
    size_t cap = (size_t)(w > 0 ? w : 0) * (size_t)(h > 0 ? h : 0);
    return cap * (10 * sizeof(double) + sizeof(int64_t) + 9 * sizeof(float) + 2 * sizeof(int32_t));
}

/*
 * Render one frame.
 * view, proj: OpenGL column-major 4x4 (as given to getCameraImage, cast to float).
 * light: the normalised light direction, cast to float; light_color: RGB; ambient/diffuse/specular: coefficients.
 * models: nobj row-major 4x4 model matrices (float of Bullet's world transform); rgbas: nobj * 4 colours.
 * frame: a number different from every earlier call's (and from 0) for the same objects: it dates the vertex cache.
 * work: fr_work_bytes(w, h) bytes, 8-byte aligned; rgb_work: w * h * 3 bytes; zbuf_work: w * h floats.
 * Out: rgba (h * w * 4, row 0 = top), depth (h * w, the [0, 1] buffer getCameraImage returns), seg (h * w).
 * Returns 0, or -1 on a bad argument.
 */
int fr_render(int w, int h, const float *view, const float *proj, const float *light, const float *light_color,
              float ambient, float diffuse, float specular, int nobj, const fr_object *objs, const float *models,
              const float *rgbas, int frame, void *work, size_t work_bytes, uint8_t *rgb_work, float *zbuf_work,
              uint8_t *rgba, float *depth, int32_t *seg)
{
    if (w < 1 || h < 1 || w > 16384 || h > 16384 || nobj < 0 || frame == 0 || !work ||
        work_bytes < fr_work_bytes(w, h) || !view || !proj || !rgb_work || !zbuf_work || !rgba || !depth || !seg)
        return -1;
    frame_t f;
    f.w = w;
    f.h = h;
    float near_plane = proj[14] / (proj[10] - 1), far_plane = proj[14] / (proj[10] + 1);
    f.near_plane = near_plane;
    f.far_plane = far_plane;
    memset(f.viewport, 0, sizeof f.viewport);
    f.viewport[0][0] = (float)w / 2.f;
    f.viewport[1][1] = (float)h / 2.f;
    f.viewport[2][2] = .5f;
    f.viewport[3][3] = 1.f;
    f.viewport[0][3] = 0 + (float)w / 2.f;
    f.viewport[1][3] = 0 + (float)h / 2.f;
    f.viewport[2][3] = .5f;
    memcpy(f.light, light, sizeof f.light);
    memcpy(f.light_color, light_color, sizeof f.light_color);
    f.ambient = ambient;
    f.diffuse = diffuse;
    f.specular = specular;
    f.rgb = rgb_work;
    f.zbuf = zbuf_work;
    f.seg = seg;
    size_t cap = (size_t)w * (size_t)h;
    uint8_t *ws = (uint8_t *)work;
    f.cand_d = (double *)ws;
    f.frag_t = (int64_t *)(ws + 10 * cap * sizeof(double));
    f.frag_f = (float *)(ws + 10 * cap * sizeof(double) + cap * sizeof(int64_t));
    f.cand_i = (int32_t *)((uint8_t *)f.frag_f + 9 * cap * sizeof(float));
    f.frag_i = f.cand_i + cap;
    size_t npx = (size_t)w * (size_t)h;
    memset(rgb_work, 255, npx * 3);
    for (size_t i = 0; i < npx; i++) {
        zbuf_work[i] = -far_plane;
        seg[i] = -1;
    }
    m4 v, p, vinv_t, mv;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            v[i][j] = view[i + 4 * j];
            p[i][j] = proj[i + 4 * j];
        }
    invert_transpose(v, vinv_t);
    object_mats m;
    for (int k = 0; k < 3; k++) m.eye[k] = vinv_t[3][k];
    for (int o = 0; o < nobj; o++) {
        load_m4(models + 16 * o, m.model);
        mat_mul(v, m.model, mv);
        mat_mul(p, mv, m.pmv);
        invert_transpose(m.model, m.inv_model);
        render_object(&f, objs + o, rgbas + 4 * o, &m, frame);
    }
    write_output(w, h, near_plane, far_plane, rgb_work, zbuf_work, rgba, depth, seg);
    return 0;
}
