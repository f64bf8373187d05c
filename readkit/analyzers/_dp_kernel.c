/* The order-preserving contour match of Ling & Jacobs (IDSC+DP, TPAMI 29(2) 2007) on cached point
   contexts (optional: readkit/analyzers/dp_kernel.py loads it with ctypes; without it,
   shape_distance.py runs the same recursion in numpy).

   For each pair p, sim[off[p] + i * rs + j * cs + o * moff] is the similarity (the Bhattacharyya
   coefficient of the two points' histograms, <= 1) of point i of a (i < na[p]) and point j of b
   (orientation o = 0) or of b's mirror image (o = 1, same point order); the cost of matching them
   is cost(i, j) = max(1 - sim, 0), formed here (the caller passes its matrix product as it is).
   For each orientation and each of `starts` circular starting points s_k = round(k nb / starts) of b,
   b's sequence is b[(s + j) mod nb] (o = 0) or b[(s - j) mod nb] (o = 1: the mirror runs the contour
   the other way), and
     C[0][j] = j tau, C[i][0] = i tau,
     C[i][j] = min(C[i-1][j-1] + cost(i-1, j-1), C[i-1][j] + tau, C[i][j-1] + tau);
   out[2 p + o] = min over starts of C[na][nb]. Float arithmetic, in that order. */
#include <math.h>
#include <stdint.h>

#define RK_DP_ABI 3
#define RK_DP_MAXN 512
int64_t rk_dp_abi(void) { return RK_DP_ABI; }

/* all (orientation, start) recursions of a pair at once, one lane each (independent recursions:
   the compiler vectorises the lanes, and two or more vectors hide the latency of the serial chain
   through C[i][j-1] that one recursion alone is); best[o] = min over starts of C[na][nb].
   Per row i of a, the costs of b's points are formed once per orientation into a doubled buffer
   (orientation 0: cost(i, u mod nb); orientation 1 reversed: cost(i, (nb - 1 - u) mod nb)), so that
   lane l reads nb consecutive values from its own offset: (s + j) mod nb = u at u = s + j, and
   (s - j) mod nb = nb - 1 - u' at u' = nb - 1 - s + j. */
#define RK_DP_LANES 16
static _Thread_local float prev[RK_DP_MAXN + 1][RK_DP_LANES], cur[RK_DP_MAXN + 1][RK_DP_LANES];
static _Thread_local float row[RK_DP_MAXN][RK_DP_LANES];
static _Thread_local float dbl[2][2 * RK_DP_MAXN];

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__) && defined(__GLIBC__)   /* target_clones needs glibc's ifunc */
__attribute__((target_clones("avx2", "default")))   /* 16 lanes: two AVX vectors where the CPU has them */
#endif
static void match(const float *sim, int64_t rs, int64_t cs, int64_t moff, int64_t na, int64_t nb, int64_t starts,
                  float tau, float best[2]) {
    int64_t total = 2 * starts;                       /* lane q: orientation q / starts, start q % starts */
    best[0] = best[1] = INFINITY;
    for (int64_t q0 = 0; q0 < total; q0 += RK_DP_LANES) {
        int64_t lanes = total - q0 < RK_DP_LANES ? total - q0 : RK_DP_LANES;
        const float *src[RK_DP_LANES];
        for (int64_t l = 0; l < RK_DP_LANES; l++) {
            int64_t q = q0 + (l < lanes ? l : 0), o = q / starts, k = q % starts;
            int64_t s = (int64_t)llround((double)k * (double)nb / (double)starts) % nb;
            src[l] = o ? dbl[1] + (nb - 1 - s) : dbl[0] + s;
        }
        for (int64_t j = 0; j <= nb; j++)
            for (int l = 0; l < RK_DP_LANES; l++)
                prev[j][l] = (float)j * tau;
        for (int64_t i = 1; i <= na; i++) {
            const float *si = sim + (i - 1) * rs;
            for (int64_t u = 0; u < nb; u++) {
                float c0 = 1.0f - si[u * cs], c1 = 1.0f - si[moff + (nb - 1 - u) * cs];
                dbl[0][u] = dbl[0][u + nb] = c0 > 0.0f ? c0 : 0.0f;
                dbl[1][u] = dbl[1][u + nb] = c1 > 0.0f ? c1 : 0.0f;
            }
            for (int l = 0; l < RK_DP_LANES; l++)
                cur[0][l] = (float)i * tau;
            for (int64_t j = 0; j < nb; j++)          /* the lanes' costs gathered first: the DP below vectorises */
                for (int l = 0; l < RK_DP_LANES; l++)
                    row[j][l] = src[l][j];
            for (int64_t j = 1; j <= nb; j++) {
                for (int l = 0; l < RK_DP_LANES; l++) {
                    float diag = prev[j - 1][l] + row[j - 1][l];
                    float up = prev[j][l] + tau, left = cur[j - 1][l] + tau;
                    float v = diag < up ? diag : up;
                    cur[j][l] = v < left ? v : left;
                }
            }
            for (int64_t j = 0; j <= nb; j++)     /* copied, not swapped: fixed arrays let the compiler vectorise */
                for (int l = 0; l < RK_DP_LANES; l++)
                    prev[j][l] = cur[j][l];
        }
        for (int64_t l = 0; l < lanes; l++) {
            int64_t o = (q0 + l) / starts;
            best[o] = prev[nb][l] < best[o] ? prev[nb][l] : best[o];
        }
    }
}

/* returns 0, or -1 when a sequence is longer than RK_DP_MAXN (nothing written) */
int64_t rk_dp_match(const float *sim, int64_t pairs, const int64_t *off, int64_t rs, int64_t cs, int64_t moff,
                    const int64_t *na, const int64_t *nb, int64_t starts, float tau, float *out) {
    for (int64_t p = 0; p < pairs; p++)
        if (na[p] > RK_DP_MAXN || nb[p] > RK_DP_MAXN || na[p] < 1 || nb[p] < 1)
            return -1;
    for (int64_t p = 0; p < pairs; p++) {
        match(sim + off[p], rs, cs, moff, na[p], nb[p], starts, tau, out + 2 * p);
    }
    return 0;
}
