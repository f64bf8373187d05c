/* The compact G-buffer's per-hit reading in one pass over a cast of Embree's output (optional:
   reference_shading/kernel.py loads it with ctypes; without it, gbuffer.py does the same in numpy).

   For every ray i of the cast that hit (prim[i] >= 0), in ray order, row r = at, at + 1, ...:
     hit[i] = 1 (0 on a miss); index[r] = ray0 + i; t[r] = tfar[i];
   and each op writes its attribute of face f = prim[i] at Embree's barycentrics (u, v), where
   interp_j = fma(e2_j, v, fma(e1_j, u, b_j)) with b_j, e1_j, e2_j at columns j, K + j, 2K + j:
     LABEL     dst0[r] = src[f fs]                                    (int32)
     PACKED    dst0[r] = src[f fs] >> bits, dst1[r] = src[f fs] & (2^bits - 1)
     NORMAL    interp (K = 3) / sqrt(fma(x2, x2, fma(x1, x1, x0 x0))); GUARD: the length at least
               1e-30, and on a risky face a result whose squared length is not within 1e-2 of 1
               is replaced by the facing normal of ng
     UV        interp (K = 2)
     FACING    g_j (K = 3), negated where g . dir > 0 (the face turned towards the ray)
     POSITION  interp (K = 3) in float64 (u, v widened)
     ZERO2     0, 0
   Element (f, j) of a source is src[f fs + j js]: fs = record stride, js = 1 for the per-face
   records; fs = 1, js = faces for a transposed table. The arithmetic is exactly numpy's path in
   gbuffer.py (fused multiply-adds where it uses OpenCV's accumulateProduct, plain products and
   sums where it uses numpy): both give the same bits, which tests/test_kernel.py checks. */
#include <math.h>
#include <stdint.h>

enum { OP_LABEL = 0, OP_PACKED = 1, OP_NORMAL = 2, OP_UV = 3, OP_FACING = 4, OP_POSITION = 5, OP_ZERO2 = 6 };
enum { F_GUARD = 1 };

typedef struct {                           /* kernel.Op */
    int64_t kind, flags, bits;
    const void *src;
    int64_t fs, js;
    void *dst[3];
    const uint8_t *risky;
    const float *ng;
    int64_t ng_fs, ng_js;
} rk_op;

/* kernel.py refuses a library whose ops it would misread (one built from an older source) */
#define RK_ABI_VERSION 1
int64_t rk_abi(void) { return RK_ABI_VERSION * 1000 + (int64_t)sizeof(rk_op); }

static inline float facing(const float *g, int64_t fs, int64_t js, int64_t f, const float *dir, float out[3]) {
    float s;
    for (int j = 0; j < 3; j++)
        out[j] = g[f * fs + j * js];
    s = out[0] * dir[0];
    s = s + out[1] * dir[1];
    s = s + out[2] * dir[2];
    return s > 0.0f ? -1.0f : 1.0f;
}

/* x_j = b_j + u e1_j + v e2_j, j < K (a constant where it is inlined: the loops unroll) */
static inline void interp(const float *s, int64_t js, int K, float u, float v, float *x) {
    for (int j = 0; j < K; j++)
        x[j] = fmaf(s[(2 * K + j) * js], v, fmaf(s[(K + j) * js], u, s[j * js]));
}

static inline void store(const rk_op *op, int K, int64_t r, const float *x) {
    for (int j = 0; j < K; j++)
        ((float *)op->dst[j])[r] = x[j];
}

static inline void normal(const rk_op *op, int64_t f, float u, float v, const float *dir, int64_t r) {
    float x[3], len;
    interp((const float *)op->src + f * op->fs, op->js, 3, u, v, x);
    len = sqrtf(fmaf(x[2], x[2], fmaf(x[1], x[1], x[0] * x[0])));
    if (op->flags & F_GUARD) {
        if (len < 1e-30f)
            len = 1e-30f;
        for (int j = 0; j < 3; j++)
            x[j] = x[j] / len;
        if (op->risky[f]) {
            const float ln2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
            if (!(fabsf(ln2 - 1.0f) < 1e-2f)) {
                const float flip = facing(op->ng, op->ng_fs, op->ng_js, f, dir, x);
                for (int j = 0; j < 3; j++)
                    x[j] = x[j] * flip;
            }
        }
    } else {
        for (int j = 0; j < 3; j++)
            x[j] = x[j] / len;
    }
    store(op, 3, r, x);
}

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
/* a clone with hardware FMA, chosen at load time where the CPU has it (fmaf is a libm call without) */
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
int64_t rk_read_cast(int64_t n, int64_t ray0, int64_t at, const int32_t *prim, const float *tfar,
                     const float *u, const float *v, const float *dirs, uint8_t *hit, int64_t *index,
                     float *t, const rk_op *ops, int64_t nops) {
    int64_t r = at;
    for (int64_t i = 0; i < n; i++) {
        const int64_t f = prim[i];
        hit[i] = f >= 0;
        if (f < 0)
            continue;
        const float ui = u[i], vi = v[i];
        const float *dir = dirs + 3 * (ray0 + i);
        index[r] = ray0 + i;
        if (t)
            t[r] = tfar[i];
        for (const rk_op *op = ops; op < ops + nops; op++) {
            switch (op->kind) {
            case OP_LABEL:
                ((int32_t *)op->dst[0])[r] = ((const int32_t *)op->src)[f * op->fs];
                break;
            case OP_PACKED: {
                const int32_t p = ((const int32_t *)op->src)[f * op->fs];
                ((int32_t *)op->dst[0])[r] = p >> op->bits;
                ((int32_t *)op->dst[1])[r] = p & (int32_t)((1u << op->bits) - 1u);
                break;
            }
            case OP_NORMAL:
                normal(op, f, ui, vi, dir, r);
                break;
            case OP_UV: {
                float x[2];
                interp((const float *)op->src + f * op->fs, op->js, 2, ui, vi, x);
                store(op, 2, r, x);
                break;
            }
            case OP_FACING: {
                float g[3];
                const float flip = facing((const float *)op->src, op->fs, op->js, f, dir, g);
                for (int j = 0; j < 3; j++)
                    g[j] = g[j] * flip;
                store(op, 3, r, g);
                break;
            }
            case OP_POSITION: {
                const double *s = (const double *)op->src + f * op->fs, uu = ui, vv = vi;
                const int64_t js = op->js;
                for (int j = 0; j < 3; j++)
                    ((double *)op->dst[j])[r] = fma(s[(6 + j) * js], vv, fma(s[(3 + j) * js], uu, s[j * js]));
                break;
            }
            case OP_ZERO2: {
                const float x[2] = {0.0f, 0.0f};
                store(op, 2, r, x);
                break;
            }
            }
        }
        r++;
    }
    return r - at;
}
