/* Shared helpers of the tick kernels: numpy's tie and NaN rules, so that every kernel gives the bits
 * the numpy expression it replaced gave (see build.py). */
#ifndef PINSWARM_KERNELS_COMMON_H
#define PINSWARM_KERNELS_COMMON_H
#include <math.h>
#include <stdint.h>

/* np.maximum / np.minimum: NaN propagates; on a tie (0.0 vs -0.0) the second operand is returned. */
static inline double np_max(double a, double b) { return (a > b || isnan(a)) ? a : b; }
static inline double np_min(double a, double b) { return (a < b || isnan(a)) ? a : b; }
/* np.clip(x, lo, hi): x itself unless it lies strictly outside [lo, hi] (NaN stays NaN). */
static inline double np_clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }
/* einsum("...d,...d") over two components: an accumulator from +0.0, then x0*y0, then x1*y1 (the +0.0
 * only shows in the sign of a zero result: einsum gives +0.0 where x0*y0 + x1*y1 gives -0.0). */
static inline double dot2(double x0, double x1, double y0, double y1) { return (0.0 + x0 * y0) + x1 * y1; }

#endif
