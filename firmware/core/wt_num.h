/*
 * wt_num.h - the numeric layer: one model source, two builds.
 *
 * The model in firmware/core is written once, against the quantity types and
 * operations below, in the manner of libopus's fixed-point macros.
 *
 *   WT_REFERENCE_DOUBLE defined  every quantity is a double in SI units; the
 *                                operations are plain arithmetic.  This is the
 *                                reference build the host reaches via ctypes.
 *   otherwise                    every quantity is a fixed-width integer in the
 *                                Q format its type names; every operation
 *                                rounds to nearest; it saturates unless it is
 *                                one of the *_fit operations below, whose
 *                                ranges are proven.  No float or double
 *                                appears in this build.
 *
 * Quantity types and their fixed-point representation:
 *
 *   type        holds                                   fixed format
 *   ----------  --------------------------------------  -------------------
 *   wt_x_t      general scalar: K, m/s, rad/s, N, m/s^2, Q16.16 in int32
 *               bar, kPa, fractions, W/K, N*m/bar       (|x| < 32768)
 *   wt_w_t      power, W                                Q23.8  in int32
 *   wt_gain_t   integration gain dt/C of a node, K/W    in int32
 *                                                       (< 1.95e-3 K/W)
 *   wt_tk_t     temperature state of a node, K          Q15.48 in int64
 *   wt_ratio_t  fine ratio (p_ref/T_ref kPa/K, small    Q31.32 in int64
 *               coefficients such as SEL / (Fz v))
 *   wt_cond_t   conductance prepared for wt_flux, W/K   Q12.19 in int32
 *                                                       (|g| < WT_G_MAX_W_K)
 *
 * Rounding: every right shift of a result adds half an LSB first (round half
 * up); the two exceptions are named where they are (wt_tk_to_x_floor, the low
 * partial product of wt_ratio_mul), each below 2^-16 of its unit.
 * Saturation: every narrowing to int32 clamps to [INT32_MIN, INT32_MAX],
 * except in the *_fit operations, wt_flux, wt_radiation_fit and
 * wt_integrate (wt_integrate_n saturates its step): those carry no check, because tests/c/test_range_proof.c derives
 * the worst case of every operand they are given (from the DBC clamps,
 * WT_G_MAX_W_K, the parameter table and the state bounds WT_T_STATE_MAX_K)
 * and proves that the result fits.  Outside that range they would wrap
 * (the int32 add and sub overflow, which the UBSan test builds report).
 * Products: every multiply and its rounded shift goes through wt_mul_round
 * or wt_mul_round_sat, which on a Cortex-M4 (ARMv7E-M, WT_NUM_ARM_DSP) are
 * one SMLAL into the rounding constant (SMMULR for a shift of 32; SMULL
 * and the carry of the rounding bit for an unsaturated product by a constant
 * shift, wt_smull_round_const), written as inline assembly, and everywhere
 * else the same arithmetic in C; the two
 * builds are compared bit for bit (tests/py/test_arm_qemu.py).
 */
#ifndef WT_NUM_H
#define WT_NUM_H

#include <stdint.h>

/* A raw value r held within [lo, hi], *held set when it had to be (both
 * builds' wt_x_to_raw_held). */
static inline int32_t wt_raw_held(int32_t r, int32_t lo, int32_t hi, uint8_t *held)
{
    if (r < lo) { *held = 1u; return lo; }
    if (r > hi) { *held = 1u; return hi; }
    return r;
}

#ifdef WT_REFERENCE_DOUBLE

typedef double wt_x_t;
typedef double wt_w_t;
typedef double wt_gain_t;
typedef double wt_tk_t;
typedef double wt_ratio_t;
typedef double wt_share_t;
typedef double wt_cond_t;

#define WT_X_INT(n)           ((double)(n))
#define WT_X_RATIO(num, den)  ((double)(num) / (double)(den))

static inline wt_x_t wt_add(wt_x_t a, wt_x_t b) { return a + b; }
static inline wt_x_t wt_sub(wt_x_t a, wt_x_t b) { return a - b; }
static inline wt_x_t wt_mul(wt_x_t a, wt_x_t b) { return a * b; }
static inline wt_w_t wt_power(wt_x_t a, wt_x_t b) { return a * b; }
static inline wt_w_t wt_w_add(wt_w_t a, wt_w_t b) { return a + b; }
static inline wt_w_t wt_w_scale(wt_w_t p, wt_x_t k) { return p * k; }
static inline wt_tk_t wt_tk_from_x(wt_x_t t_k) { return t_k; }
static inline wt_x_t wt_tk_to_x(wt_tk_t t) { return t; }
static inline wt_x_t wt_tk_to_x_floor(wt_tk_t t) { return t; }
static inline wt_x_t wt_tk_to_x_fit(wt_tk_t t) { return t; }
static inline int wt_tk_inside(wt_tk_t t, wt_x_t lo, wt_x_t hi) { return (t >= lo) && (t < hi); }
static inline uint32_t wt_tk_span(wt_tk_t t, wt_x_t lo, wt_x_t hi) { return wt_tk_inside(t, lo, hi) ? 0u : UINT32_MAX; }
static inline uint32_t wt_tk_span_limit(wt_x_t lo, wt_x_t hi) { (void)lo; (void)hi; return 1u; }
static inline void wt_integrate(wt_tk_t *t, wt_w_t p, wt_gain_t gain) { *t += p * gain; }
static inline void wt_integrate_n(wt_tk_t *t, wt_w_t p, wt_gain_t gain, int32_t n) { *t += p * gain * n; }
static inline wt_x_t wt_ratio_mul(wt_x_t a, wt_ratio_t r) { return a * r; }
static inline wt_w_t wt_w_ratio(wt_w_t p, wt_ratio_t r) { return p * r; }
static inline wt_x_t wt_x_ratio(wt_x_t a, wt_ratio_t r) { return a * r; }
static inline wt_share_t wt_share(wt_x_t k) { return k; }
static inline wt_cond_t wt_cond(wt_x_t g) { return g; }
static inline wt_x_t wt_mul_share_fit(wt_x_t a, wt_share_t k) { return a * k; }
static inline wt_x_t wt_add_fit(wt_x_t a, wt_x_t b) { return a + b; }
static inline wt_x_t wt_sub_fit(wt_x_t a, wt_x_t b) { return a - b; }
static inline wt_x_t wt_mul_fit(wt_x_t a, wt_x_t b) { return a * b; }
static inline wt_w_t wt_power_fit(wt_x_t a, wt_x_t b) { return a * b; }
static inline wt_w_t wt_w_add_fit(wt_w_t a, wt_w_t b) { return a + b; }
static inline wt_w_t wt_w_scale_fit(wt_w_t p, wt_x_t k) { return p * k; }
/* Raw CAN value to quantity: raw * num / den + offset_num / den. */
static inline wt_x_t wt_x_from_raw(int32_t raw, int32_t num, int32_t den, int32_t offset_num)
{
    return ((double)raw * (double)num + (double)offset_num) / (double)den;
}
/* Quantity to raw CAN value, rounded to nearest: (x * den - offset_num) / num. */
static inline int32_t wt_x_to_raw(wt_x_t x, int32_t num, int32_t den, int32_t offset_num)
{
    double r = (x * (double)den - (double)offset_num) / (double)num;
    if (r > 2147483647.0) { return INT32_MAX; }
    if (r < -2147483648.0) { return INT32_MIN; }
    return (int32_t)(r >= 0.0 ? r + 0.5 : r - 0.5);
}
/* wt_x_to_raw held within [lo, hi], *held set when it had to be. */
static inline int32_t wt_x_to_raw_held(wt_x_t x, int32_t num, int32_t den, int32_t offset_num, int32_t lo,
                                       int32_t hi, uint8_t *held)
{
    return wt_raw_held(wt_x_to_raw(x, num, den, offset_num), lo, hi, held);
}

#else /* fixed point */

typedef int32_t wt_x_t;
typedef int32_t wt_w_t;
typedef int32_t wt_gain_t;
typedef int64_t wt_tk_t;
typedef int64_t wt_ratio_t;
typedef int32_t wt_share_t;     /* a share k in [-2, 2) as k 2^30 (wt_share) */
typedef int32_t wt_cond_t;      /* a conductance g, |g| < WT_G_MAX_W_K, as g 2^19 (wt_cond) */

#define WT_Q_X      16
#define WT_Q_W      8
#define WT_Q_GAIN   40
#define WT_Q_TK     48
#define WT_Q_RATIO  32

#define WT_X_INT(n)           ((wt_x_t)((n) * 65536))
#define WT_X_RATIO(num, den)  ((wt_x_t)(((int64_t)(num) * 65536 + (den) / 2) / (den)))

/* A build may count saturations (the host library, property tests) by
 * defining WT_NUM_SATURATE_HOOK as the name of a void (void) function. */
#ifdef WT_NUM_SATURATE_HOOK
void WT_NUM_SATURATE_HOOK(void);
#define WT_NUM_SATURATED() WT_NUM_SATURATE_HOOK()
#else
#define WT_NUM_SATURATED() ((void)0)
#endif

/* Narrow to int32, saturating: the common, in-range case is one unsigned
 * compare and a predictable branch (no cast of an out-of-range value to
 * int32, which is implementation-defined and invisible to UBSan). */
static inline int32_t wt_sat32(int64_t v)
{
    if (__builtin_expect(((uint64_t)v + 0x80000000u) > 0xFFFFFFFFu, 0)) {
        WT_NUM_SATURATED();
        return (v > 0) ? INT32_MAX : INT32_MIN;
    }
    return (int32_t)v;
}

/* Arithmetic right shift of a signed value, rounding half up:
 * floor((v + 2^(s-1)) / 2^s).  The add overflows only for v within half an
 * LSB of INT64_MAX (a saturated Q48 node temperature reached wt_tk_to_x with
 * it: signed overflow), where the exact result is 2^(63-s). */
static inline int64_t wt_rshift_round(int64_t v, unsigned s)
{
    int64_t sum;
    if (__builtin_expect(__builtin_add_overflow(v, (int64_t)1 << (s - 1u), &sum), 0)) {
        return (int64_t)1 << (63u - s);
    }
    return sum >> s;
}

/* The same for |v| <= 2^62 (a product of two int32 values, or of an int32
 * and a ratio below 0.5 in Q32): the add cannot overflow, so no check. */
static inline int64_t wt_rshift_round_prod(int64_t v, unsigned s)
{
    return (v + ((int64_t)1 << (s - 1u))) >> s;
}

/* The low word of wt_rshift_round_prod(v, s), 0 < s <= 32: the same bits as
 * its (int32_t) cast, assembled from the rounded sum's two words. */
static inline int32_t wt_round_low32(int64_t v, unsigned s)
{
    const uint64_t sum = (uint64_t)v + ((uint64_t)1 << (s - 1u));
    const uint32_t lo = (uint32_t)sum, hi = (uint32_t)(sum >> 32);
    return (int32_t)((s >= 32u) ? hi : ((lo >> (s & 31u)) | (hi << ((32u - s) & 31u))));
}

/* Whether the rounded sum whose high word is hi, shifted right by s (0 < s
 * <= 32), fits in int32: its bits above 31 + s are all sign. */
static inline int wt_round_fits32(int32_t hi, unsigned s)
{
    return ((uint32_t)(hi >> ((s - 1u) & 31u)) + 1u) <= 1u;
}

/*
 * a * b rounded to nearest (half up) and shifted right by s, 0 < s <= 32:
 * the product of every multiply of the model.
 *
 * On a Cortex-M4 (ARMv7E-M) it is one SMLAL into the rounding constant and
 * two shifts (one SMMULR for s = 32), written out: GCC 12 turns many of the
 * model's int32 x int32 products into 64 x 64 ones (MUL, MLA, UMULL, then
 * ADDS/ADC for the rounding) wherever it lost track of an operand being a
 * sign-extended int32 (after a clamp, a min, a saturation check), about 45
 * of them in a tick.  Everywhere else the portable C, bit-identical
 * (tests/py/test_arm_qemu.py compares the two builds' outputs word for word).
 * WT_NUM_NO_ASM forces the portable form.
 */
#if defined(__ARM_FEATURE_DSP) && defined(__thumb2__) && !defined(WT_NUM_NO_ASM)
#define WT_NUM_ARM_DSP 1
#endif

#ifdef WT_NUM_ARM_DSP
static inline void wt_smlal_round(int32_t a, int32_t b, unsigned s, uint32_t *lo, int32_t *hi)
{
    uint32_t l = (uint32_t)1 << ((s - 1u) & 31u);
    int32_t h = 0;
    __asm__("smlal %0, %1, %2, %3" : "+r"(l), "+r"(h) : "r"(a), "r"(b));
    *lo = l;
    *hi = h;
}
#endif

#if defined(WT_NUM_ARM_DSP) && defined(__OPTIMIZE__)
/* wt_mul_round for a shift known at compile time, 0 < s < 32, in four
 * instructions instead of five: SMULL; LSRS of the low word, whose carry out
 * is bit s - 1 of the product (the rounding bit); ORR of the high word's
 * part; ADC of the carry -- the low word of (a b + 2^(s-1)) >> s, as
 * wt_round_low32 (tests/arm/wt_num_dsp_check.c checks it on the M4). */
#define WT_NUM_ARM_CONST_SHIFT 1
static inline __attribute__((always_inline)) int32_t wt_smull_round_const(int32_t a, int32_t b, unsigned s)
{
    uint32_t lo, hi, r;
    __asm__("smull %0, %1, %3, %4\n\t"
            "lsrs %2, %0, %5\n\t"
            "orr %2, %2, %1, lsl %6\n\t"
            "adc %2, %2, #0"
            : "=r"(lo), "=r"(hi), "=r"(r)
            : "r"(a), "r"(b), "n"(s), "n"(32u - s)
            : "cc");
    return (int32_t)r;
}

/* The portable wt_mul_round_sat, out of line: the rare path of the one
 * below (inlined, it cost some 30 bytes of flash a product). */
static __attribute__((noinline, cold, unused)) int32_t wt_mul_round_sat_outside(int32_t a, int32_t b, unsigned s)
{
    return wt_sat32(wt_rshift_round_prod((int64_t)a * b, s));
}

/* wt_mul_round_sat for a constant shift, 0 < s < 32: SMULL; the product
 * shifted right fits in int32 when its high word fits in s bits (SSAT leaves
 * it unchanged), and the rounding carry (LSRS, ORR, ADCS as above) does not
 * overflow it.  Otherwise the portable form, which saturates and counts. */
static inline __attribute__((always_inline)) int32_t wt_smull_round_sat_const(int32_t a, int32_t b, unsigned s)
{
    uint32_t lo, hi, fit, r;
    __asm__ goto("smull %0, %1, %4, %5\n\t"
                 "ssat %2, %6, %1\n\t"
                 "cmp %2, %1\n\t"
                 "bne %l[outside]\n\t"
                 "lsrs %3, %0, %6\n\t"
                 "orr %3, %3, %1, lsl %7\n\t"
                 "adcs %3, %3, #0\n\t"
                 "bvs %l[outside]"
                 : "=&r"(lo), "=&r"(hi), "=&r"(fit), "=&r"(r)
                 : "r"(a), "r"(b), "n"(s), "n"(32u - s)
                 : "cc"
                 : outside);
    return (int32_t)r;
outside:
    return wt_mul_round_sat_outside(a, b, s);
}
#endif

static inline int32_t wt_mul_round(int32_t a, int32_t b, unsigned s)
{
#ifdef WT_NUM_ARM_DSP
    if (s == 32u) {
        int32_t r;
        __asm__("smmulr %0, %1, %2" : "=r"(r) : "r"(a), "r"(b));
        return r;
    }
#ifdef WT_NUM_ARM_CONST_SHIFT
    if (__builtin_constant_p(s)) { return wt_smull_round_const(a, b, s); }
#endif
    uint32_t lo;
    int32_t hi;
    wt_smlal_round(a, b, s, &lo, &hi);
    return (int32_t)((lo >> (s & 31u)) | ((uint32_t)hi << ((32u - s) & 31u)));
#else
    return wt_round_low32((int64_t)a * b, s);
#endif
}

/* wt_mul_round, saturated to int32. */
static inline int32_t wt_mul_round_sat(int32_t a, int32_t b, unsigned s)
{
#ifdef WT_NUM_ARM_CONST_SHIFT
    if (__builtin_constant_p(s) && (s < 32u)) { return wt_smull_round_sat_const(a, b, s); }
#endif
#ifdef WT_NUM_ARM_DSP
    uint32_t lo;
    int32_t hi;
    wt_smlal_round(a, b, s, &lo, &hi);
    if (__builtin_expect(!wt_round_fits32(hi, s), 0)) {
        WT_NUM_SATURATED();
        return (hi < 0) ? INT32_MIN : INT32_MAX;
    }
    return (s >= 32u) ? hi : (int32_t)((lo >> (s & 31u)) | ((uint32_t)hi << ((32u - s) & 31u)));
#else
    return wt_sat32(wt_rshift_round_prod((int64_t)a * b, s));
#endif
}

#ifdef WT_NUM_ARM_DSP
/* QADD and QSUB: the saturating add and subtract in one instruction, the
 * same results as the portable form below (INT32_MAX or INT32_MIN on
 * overflow; tests/arm/wt_num_dsp_check.c).  The sticky Q flag they set is
 * read by nothing. */
static inline int32_t wt_qadd32(int32_t a, int32_t b)
{
    int32_t r;
    __asm__("qadd %0, %1, %2" : "=r"(r) : "r"(a), "r"(b));
    return r;
}
static inline int32_t wt_qsub32(int32_t a, int32_t b)
{
    int32_t r;
    __asm__("qsub %0, %1, %2" : "=r"(r) : "r"(a), "r"(b));
    return r;
}
/* On the M4 without a saturation count (which needs the branch), and with
 * neither operand a constant (ADDS/SUBS take it as an immediate, and the
 * compiler folds what it can). */
#if !defined(WT_NUM_SATURATE_HOOK)
#define WT_NUM_ARM_QADD(a, b) (!__builtin_constant_p(a) && !__builtin_constant_p(b))
#endif
#endif
#ifndef WT_NUM_ARM_QADD
#define WT_NUM_ARM_QADD(a, b) 0
#endif

#ifdef WT_NUM_ARM_DSP
/* A compiler barrier (no instruction): memory is read again after it.  The
 * model puts one before a step's integration, so that each state is one
 * LDRD there instead of its low word being kept from the flows' reads of
 * the upper word (wt_tk_to_x_floor) across the whole corner, where GCC
 * spills it (a load, a store and a load again a node): on the M4 -117
 * instructions a tick (tools/arm/arm_bench.py --quick). */
#define WT_NUM_RELOAD() __asm__ volatile("" ::: "memory")
#endif

/* Saturating int32 add and subtract: the overflow flag of one ADDS/SUBS, no
 * 64-bit intermediate (QADD, QSUB on the M4). */
static inline int32_t wt_add32_sat(int32_t a, int32_t b)
{
    int32_t r;
#ifdef WT_NUM_ARM_DSP
    if (WT_NUM_ARM_QADD(a, b)) { return wt_qadd32(a, b); }
#endif
    if (__builtin_expect(__builtin_add_overflow(a, b, &r), 0)) {
        WT_NUM_SATURATED();
        return (b > 0) ? INT32_MAX : INT32_MIN;
    }
    return r;
}

static inline int32_t wt_sub32_sat(int32_t a, int32_t b)
{
    int32_t r;
#ifdef WT_NUM_ARM_DSP
    if (WT_NUM_ARM_QADD(a, b)) { return wt_qsub32(a, b); }
#endif
    if (__builtin_expect(__builtin_sub_overflow(a, b, &r), 0)) {
        WT_NUM_SATURATED();
        return (b < 0) ? INT32_MAX : INT32_MIN;
    }
    return r;
}

static inline wt_x_t wt_add(wt_x_t a, wt_x_t b) { return wt_add32_sat(a, b); }
static inline wt_x_t wt_sub(wt_x_t a, wt_x_t b) { return wt_sub32_sat(a, b); }

/* Q16.16 * Q16.16 -> Q16.16 */
static inline wt_x_t wt_mul(wt_x_t a, wt_x_t b)
{
    return wt_mul_round_sat(a, b, WT_Q_X);
}

/* Q16.16 * Q16.16 -> power Q23.8 (e.g. N*m x rad/s, W/K x K, N x m/s) */
static inline wt_w_t wt_power(wt_x_t a, wt_x_t b)
{
    return wt_mul_round_sat(a, b, 2 * WT_Q_X - WT_Q_W);
}

static inline wt_w_t wt_w_add(wt_w_t a, wt_w_t b) { return wt_add32_sat(a, b); }

/* Q23.8 * Q16.16 -> Q23.8 */
static inline wt_w_t wt_w_scale(wt_w_t p, wt_x_t k)
{
    return wt_mul_round_sat(p, k, WT_Q_X);
}

/* a product, not a left shift: shifting a negative value is undefined */
static inline wt_tk_t wt_tk_from_x(wt_x_t t_k) { return (int64_t)t_k * ((int64_t)1 << (WT_Q_TK - WT_Q_X)); }

static inline wt_x_t wt_tk_to_x(wt_tk_t t)
{
    return wt_sat32(wt_rshift_round(t, WT_Q_TK - WT_Q_X));
}

/* Q48 -> Q16 rounded, for a state inside the model's contract (|T| <
 * WT_T_STATE_MAX_K, 2^59 in Q48): neither the add nor the narrowing can
 * overflow, so no check. */
static inline wt_x_t wt_tk_to_x_fit(wt_tk_t t)
{
    return wt_round_low32(t, WT_Q_TK - WT_Q_X);
}

/* The state's upper word: Q48 -> Q16 by truncation, always in range (the
 * state spans +-2^15 K).  For the fluxes of a tick, where a bias below
 * 2^-16 K is immaterial and this conversion runs nine times a corner. */
static inline wt_x_t wt_tk_to_x_floor(wt_tk_t t) { return (wt_x_t)(t >> (WT_Q_TK - WT_Q_X)); }

/* Whether t lies in [lo, hi): for a state, the upper word (its floor in
 * Q16.16) decides alone, one unsigned compare. */
static inline int wt_tk_inside(wt_tk_t t, wt_x_t lo, wt_x_t hi)
{
    return ((uint32_t)wt_tk_to_x_floor(t) - (uint32_t)lo) < ((uint32_t)hi - (uint32_t)lo);
}

/* Several states against one range [lo, hi) at once: the OR of their
 * wt_tk_span is below wt_tk_span_limit only when every one lies inside (an
 * OR is at least each of its operands), one OR a state instead of a compare.
 * It can fail with all inside (the OR above the limit, its parts below): a
 * caller then tests each with wt_tk_inside.  The double build: 0 inside,
 * all ones outside, against 1 -- exact. */
static inline uint32_t wt_tk_span(wt_tk_t t, wt_x_t lo, wt_x_t hi)
{
    (void)hi;
    return (uint32_t)wt_tk_to_x_floor(t) - (uint32_t)lo;
}
static inline uint32_t wt_tk_span_limit(wt_x_t lo, wt_x_t hi) { return (uint32_t)hi - (uint32_t)lo; }

/* T += P * dt/C: Q23.8 times Q-9.40 = Q48 exactly, then an add without a
 * check: |P * gain| < 2^62 for any int32 operands, and with the state inside
 * the model's contract (|T| < WT_T_STATE_MAX_K = 2^11 K, 2^59 in Q48) the sum
 * stays below 2^63. */
static inline void wt_integrate(wt_tk_t *t, wt_w_t p, wt_gain_t gain)
{
    *t += (int64_t)p * gain;
}

/* T += n P dt/C, a slow node's step of n ticks (n a constant): P * gain
 * as in wt_integrate, its n-fold held within +-2^62 (saturating), so that
 * the sum stays below 2^63 for a state inside the contract.  Inside the
 * parameters' stability check (n dt G / C <= 1/4) it is below 2^11 K. */
static inline void wt_integrate_n(wt_tk_t *t, wt_w_t p, wt_gain_t gain, int32_t n)
{
    const int64_t lim = ((int64_t)1 << 62) / n;
    int64_t d = (int64_t)p * gain;
    /* the common case from the upper word alone, one unsigned compare: with
     * it in [-h, h), h = floor(lim / 2^32), |d| < h 2^32 <= lim */
    const uint32_t h = (uint32_t)(lim >> 32);
    if (__builtin_expect((uint32_t)((uint32_t)(d >> 32) + h) >= 2u * h, 0)) {
        if ((d > lim) || (d < -lim)) {
            WT_NUM_SATURATED();
            d = (d > 0) ? lim : -lim;
        }
    }
    *t += d * n;
}

/* Q16.16 * Q31.32 -> Q16.16, for |r| < 2^15 (the model's ratios: the gas
 * law's kPa/K, 1/Fz; tests/c/test_range_proof.c): r split at bit 16 into two
 * int32 halves, so each partial product is one SMULL. */
static inline wt_x_t wt_ratio_mul(wt_x_t a, wt_ratio_t r)
{
    int64_t hi = (int64_t)a * (int32_t)(r >> 16);
    int64_t lo = (int64_t)a * (int32_t)(r & 0xFFFF);
    return wt_sat32(wt_rshift_round_prod(hi + (lo >> 16), 16));
}

/* Q23.8 * Q31.32 -> Q23.8, for ratios below 0.5 (checked at compile time). */
static inline wt_w_t wt_w_ratio(wt_w_t p, wt_ratio_t r)
{
    /* r < 2^31: one SMULL, and the rounded upper word */
    return wt_mul_round_sat(p, (int32_t)r, WT_Q_RATIO);
}

/* Q16.16 * Q31.32 -> Q16.16, for ratios below 0.5 (checked at compile
 * time): as wt_w_ratio, one SMULL and the rounded upper word. */
static inline wt_x_t wt_x_ratio(wt_x_t a, wt_ratio_t r)
{
    return wt_mul_round_sat(a, (int32_t)r, WT_Q_RATIO);
}

/* A share k, |k| <= 1 (a fraction of the table's interpolation, a part of
 * an area), prepared once for many products: k 2^30, Q2.30.  Then
 * wt_mul_share_fit(a, k) is wt_mul_fit(a, k) -- (a k + 2^15) >> 16 -- in
 * one SMMULR on the M4, of 4 a and k 2^30, instead of SMULL and three
 * instructions for the rounding: the same bits, as 4 a k 2^14 = a k 2^32 /
 * 2^16 exactly.  For |a| < WT_SHARE_A_MAX units (4 a inside int32; every
 * conductance, below WT_G_MAX_W_K, and temperature difference, below
 * WT_T_STATE_MAX_K: tests/c/test_range_proof.c; tests/c/test_num.c
 * compares the two forms). */
static inline wt_share_t wt_share(wt_x_t k) { return k * (1 << (30 - WT_Q_X)); }
static inline wt_x_t wt_mul_share_fit(wt_x_t a, wt_share_t k) { return wt_mul_round(a * 4, k, 32); }

/* Without saturation: for operands proven in range (tests/c/test_range_proof.c). */
static inline wt_x_t wt_add_fit(wt_x_t a, wt_x_t b) { return a + b; }
static inline wt_x_t wt_sub_fit(wt_x_t a, wt_x_t b) { return a - b; }
static inline wt_x_t wt_mul_fit(wt_x_t a, wt_x_t b) { return wt_mul_round(a, b, WT_Q_X); }
static inline wt_w_t wt_power_fit(wt_x_t a, wt_x_t b)
{
    return wt_mul_round(a, b, 2 * WT_Q_X - WT_Q_W);
}
static inline wt_w_t wt_w_add_fit(wt_w_t a, wt_w_t b) { return a + b; }
/* |k| <= 1 (a share): |p k| <= |p|, so the product always fits. */
static inline wt_w_t wt_w_scale_fit(wt_w_t p, wt_x_t k) { return wt_mul_round(p, k, WT_Q_X); }

/* Raw CAN value to Q16.16: (raw * num + offset_num) / den, rounded. */
static inline wt_x_t wt_x_from_raw(int32_t raw, int32_t num, int32_t den, int32_t offset_num)
{
    int64_t n = ((int64_t)raw * num + offset_num) * 65536;
    int64_t half = (n >= 0) ? (den / 2) : -(den / 2);
    return wt_sat32((n + half) / den);
}

/* Q16.16 to raw CAN value, rounded to nearest (half away from zero):
 * (x * den - offset_num) / num.  With num a power of two (every output
 * signal of the DBC) the division by num * 2^16 is a shift: once inlined with
 * the signal's constants, no __aeabi_ldivmod. */
static inline int32_t wt_x_to_raw_exact(wt_x_t x, int32_t num, int32_t den, int32_t offset_num)
{
    int64_t n = (int64_t)x * den - (int64_t)offset_num * 65536;
    if ((num > 0) && ((num & (num - 1)) == 0)) {
        const unsigned s = 16u + (unsigned)__builtin_ctz((unsigned)num);
        const int64_t half_d = (int64_t)1 << (s - 1u);
        return wt_sat32((n >= 0) ? ((n + half_d) >> s) : -((half_d - n) >> s));
    }
    int64_t d = (int64_t)num * 65536;
    int64_t half = (n >= 0) ? (d / 2) : -(d / 2);
    return wt_sat32((n + half) / d);
}

/* wt_x_to_raw_exact, quicker for the signals of the DBC's outputs (num a
 * power of two below 2^15, 0 < den < 2^15, 0 <= offset_num < 2^24; all
 * constants once inlined): with offset_num = q num + m, 0 <= m < num, the
 * result is (x den - m 2^16) / (num 2^16) - q, and rounded half up -- one
 * product and its shift (wt_mul_round when m = 0) -- it is the same as half
 * away from zero wherever it is 1 or more (the numerator is then positive).
 * Below, the exact form.  |x den| < 2^46, so nothing here overflows
 * (tests/c/test_outputs_convert.c compares the two over every output
 * signal's range; tests/c/test_num.c on other scales around 0). */
static inline int32_t wt_x_to_raw(wt_x_t x, int32_t num, int32_t den, int32_t offset_num)
{
    if ((num > 0) && (num < 32768) && ((num & (num - 1)) == 0) && (den > 0) && (den < 32768)
        && (offset_num >= 0) && (offset_num < (1 << 24))) {
        const unsigned s = 16u + (unsigned)__builtin_ctz((unsigned)num);
        const int32_t q = offset_num / num;
        const int64_t m_q16 = (int64_t)(offset_num - q * num) * 65536;
        const int32_t r = ((m_q16 == 0) ? wt_mul_round(x, den, s) : wt_round_low32((int64_t)x * den - m_q16, s)) - q;
        if (__builtin_expect(r > 0, 1)) { return r; }
    }
    return wt_x_to_raw_exact(x, num, den, offset_num);
}

/* wt_x_to_raw held within a signal's raw range [lo, hi]; *held set when it
 * had to be.  The common case is one product and one unsigned compare: the
 * quick form's value, when it lies in [max(lo, 1), hi], is the exact one and
 * needs no hold (two checks of wt_x_to_raw and the two of the range in one).
 * Otherwise the exact form and the hold (tests/c/test_outputs_convert.c). */
static inline int32_t wt_x_to_raw_held(wt_x_t x, int32_t num, int32_t den, int32_t offset_num, int32_t lo,
                                       int32_t hi, uint8_t *held)
{
    if ((num > 0) && (num < 32768) && ((num & (num - 1)) == 0) && (den > 0) && (den < 32768)
        && (offset_num >= 0) && (offset_num < (1 << 24)) && (hi >= 1)) {
        const unsigned s = 16u + (unsigned)__builtin_ctz((unsigned)num);
        const int32_t q = offset_num / num;
        const int64_t m_q16 = (int64_t)(offset_num - q * num) * 65536;
        const int32_t r = ((m_q16 == 0) ? wt_mul_round(x, den, s) : wt_round_low32((int64_t)x * den - m_q16, s)) - q;
        const int32_t first = (lo > 1) ? lo : 1;
        if (__builtin_expect((uint32_t)(r - first) <= (uint32_t)(hi - first), 1)) { return r; }
    }
    return wt_raw_held(wt_x_to_raw_exact(x, num, den, offset_num), lo, hi, held);
}

#endif /* WT_REFERENCE_DOUBLE */

#ifndef WT_NUM_RELOAD
#define WT_NUM_RELOAD() ((void)0)
#endif

/* out shifted up by one with bit 0 set when v > limit (a mask built one
 * compare at a time: the app's input timeouts).  On the M4 one CMP against
 * limit + 1, whose carry is v >= limit + 1, and one ADC of out to itself --
 * two instructions where the compiler takes a compare, an IT and an ORR and
 * reloads the constant; elsewhere the same value in C.  limit < UINT32_MAX. */
static inline uint32_t wt_shift_in_above(uint32_t out, uint32_t v, uint32_t limit)
{
#ifdef WT_NUM_ARM_DSP
    __asm__("cmp %1, %2\n\tadc %0, %0, %0" : "+r"(out) : "r"(v), "rI"(limit + 1u) : "cc");
    return out;
#else
    return (out * 2u) + ((v > limit) ? 1u : 0u);
#endif
}

static inline wt_x_t wt_abs(wt_x_t a) { return (a < WT_X_INT(0)) ? wt_sub(WT_X_INT(0), a) : a; }
static inline wt_x_t wt_min(wt_x_t a, wt_x_t b) { return (a < b) ? a : b; }
static inline wt_x_t wt_max(wt_x_t a, wt_x_t b) { return (a > b) ? a : b; }
static inline wt_x_t wt_clamp(wt_x_t a, wt_x_t lo, wt_x_t hi) { return wt_min(wt_max(a, lo), hi); }

/* Radiative exchange (paper 000 eq 5): P = c * (T_a^4 - T_b^4) / 2^40, W, with
 * c = sigma / k_geom * 2^40 (so c fits Q16.16 with 5 significant digits).
 * Evaluated as (T_a^2 + T_b^2)(T_a + T_b)(T_a - T_b): keeps the sign and
 * avoids the cancellation and the 32-bit overflow of T^4 (7.4e9 at 20 degC). */
#define WT_RAD_T_MAX_K 2048  /* radiating temperatures are clamped to [0, 2048] K */

#ifndef WT_REFERENCE_DOUBLE
/* (T_a^4 - T_b^4) / 2^16, K^4, for a, b in [0, WT_RAD_T_MAX_K] (Q16.16, at
 * most 2^27), each step a 32 x 32-bit product and a rounded shift back to
 * 32 bits (UMULL, SMLAL on a Cortex-M4):
 *   s2 = a^2 / 2^24 + b^2 / 2^24     K^2 in Q8,    <= 2^31 (unsigned; each
 *                                    square rounded on its own, so that the
 *                                    _fit form takes each in one SMMULR: at
 *                                    most 1/256 K^2 from the sum rounded once)
 *   k3 = s2 (a + b) / 2^29           K^3 / 32,     <= 2^30
 *   k4 = k3 (a - b) / 2^27           K^4 / 2^16,   |k4| <= 2^28
 * (tests/c/test_range_proof.c).  K^3 / 32 keeps 21 significant bits at
 * ambient temperatures, the power's own resolution is coarser. */
static inline int32_t wt_radiation_k4(wt_x_t t_a_k, wt_x_t t_b_k)
{
    const uint32_t a = (uint32_t)t_a_k, b = (uint32_t)t_b_k;
    const uint32_t s2_q8 = (uint32_t)(((uint64_t)a * a + ((uint64_t)1 << 23)) >> 24)
                           + (uint32_t)(((uint64_t)b * b + ((uint64_t)1 << 23)) >> 24);
    const int32_t k3 = (int32_t)(((uint64_t)s2_q8 * (a + b) + ((uint64_t)1 << 28)) >> 29);
    return wt_mul_round(k3, wt_sub_fit(t_a_k, t_b_k), 27);
}

/* wt_radiation_k4 for a, b below WT_RAD_T_MAX_K (Q16.16 below 2^27, not at
 * the clamp): then 16 a < 2^31, s2 < 2^31, (a + b) 8 < 2^31, 2 k3 < 2^31
 * and 16 |a - b| < 2^31, so each square's rounded shift by 24 and the two
 * rounded shifts by 29 and by 27 are each one SMMULR of operands scaled up
 * by the shift's complement -- (x y 2^(32-s) + 2^31) >> 32 = (x y +
 * 2^(s-1)) >> s, the same bits (tests/c/test_num.c compares the two;
 * tests/c/test_range_proof.c the ranges) -- where the squares' sum was a
 * UMULL, a UMLAL and four instructions of rounding, the first shift a UMULL
 * and four, the second SMULL and three. */
static inline int32_t wt_radiation_k4_fit(wt_x_t t_a_k, wt_x_t t_b_k)
{
    const uint32_t a = (uint32_t)t_a_k, b = (uint32_t)t_b_k;
    const int32_t a16 = (int32_t)(a * 16u), b16 = (int32_t)(b * 16u);
    const int32_t s2_q8 = (int32_t)((uint32_t)wt_mul_round(a16, a16, 32) + (uint32_t)wt_mul_round(b16, b16, 32));
    const int32_t k3 = wt_mul_round(s2_q8, (int32_t)((a + b) * 8u), 32);
    /* the scalings unsigned: outside the range (a state beyond the contract
     * that the app holds only after the step, tests/c/test_app_task.c) they
     * wrap, as the 64-bit forms truncate, with no undefined behaviour */
    return wt_mul_round((int32_t)((uint32_t)k3 * 2u), (int32_t)((a - b) * 16u), 32);
}
#endif

static inline wt_w_t wt_radiation(wt_x_t c, wt_x_t t_a_k, wt_x_t t_b_k)
{
    t_a_k = wt_clamp(t_a_k, WT_X_INT(0), WT_X_INT(WT_RAD_T_MAX_K));
    t_b_k = wt_clamp(t_b_k, WT_X_INT(0), WT_X_INT(WT_RAD_T_MAX_K));
#ifdef WT_REFERENCE_DOUBLE
    return c * (t_a_k * t_a_k + t_b_k * t_b_k) * (t_a_k + t_b_k) * (t_a_k - t_b_k)
           / 1099511627776.0;
#else
    return wt_mul_round_sat(c, wt_radiation_k4(t_a_k, t_b_k), 32);
#endif
}

/* wt_radiation without the clamps and the saturation, for temperatures the
 * caller holds in [0, WT_RAD_T_MAX_K) (the model's states and inputs: below
 * WT_T_STATE_MAX_K) and coefficients whose power at WT_T_STATE_MAX_K fits
 * (tests/c/test_range_proof.c). */
static inline wt_w_t wt_radiation_fit(wt_x_t c, wt_x_t t_a_k, wt_x_t t_b_k)
{
#ifdef WT_REFERENCE_DOUBLE
    return wt_radiation(c, t_a_k, t_b_k);
#else
    return wt_mul_round(c, wt_radiation_k4_fit(t_a_k, t_b_k), 32);
#endif
}

/* num / den as a fine ratio (init-time only: a 64-bit division). */
static inline wt_ratio_t wt_ratio_div(wt_x_t num, wt_x_t den)
{
#ifdef WT_REFERENCE_DOUBLE
    return num / den;
#else
    return (den == 0) ? 0 : (((int64_t)num * ((int64_t)1 << 32)) / den);  /* no shift of a negative */
#endif
}

/* num / den for a per-tick ratio, den >= 1 unit: the fixed build takes den
 * to whole units so that it is one 32-bit division (SDIV on the M4, no
 * libgcc call) where wt_ratio_div needs 64 bits; relative error of the
 * result below 1 / (2 den). */
static inline wt_x_t wt_div_whole(wt_x_t num, wt_x_t den)
{
#ifdef WT_REFERENCE_DOUBLE
    return num / den;
#else
    return num / ((den + ((wt_x_t)1 << (WT_Q_X - 1))) >> WT_Q_X);
#endif
}

/* Integer part (floor) of a non-negative quantity: table lookup. */
static inline int32_t wt_x_floor(wt_x_t x)
{
#ifdef WT_REFERENCE_DOUBLE
    return (int32_t)x;
#else
    return x >> WT_Q_X;
#endif
}

/* Largest conductance a flux takes, W/K.  wt_params_compile() holds every
 * conductance, at the top air speed, below it. */
#define WT_G_MAX_W_K 4096
/* Largest |a|, in units, that a prepared share multiplies (wt_mul_share_fit). */
#define WT_SHARE_A_MAX 8192
/* Every temperature the model computes with lies in [0, WT_T_STATE_MAX_K):
 * the model's contract on its states at the start of a step (the app's
 * bound_states holds them tighter), and the DBC ranges of its inputs. */
#define WT_T_STATE_MAX_K 2048
_Static_assert(WT_T_STATE_MAX_K <= WT_RAD_T_MAX_K, "wt_radiation_fit takes the states' temperatures");

/* A conductance prepared for wt_flux: g 2^19, Q12.19 (from Q16.16 exactly,
 * |g| < WT_G_MAX_W_K = 2^12 so that it fits int32).  The model prepares the
 * parameters' conductances once (wt_model_init) and each per-tick one where
 * it is made. */
#ifndef WT_REFERENCE_DOUBLE
static inline wt_cond_t wt_cond(wt_x_t g_w_per_k) { return g_w_per_k * (1 << (19 - WT_Q_X)); }
#endif

/* Heat flow from a to b through conductance g: g * (t_a - t_b), W.
 * Fixed build: one SMMULR on the M4 (the portable twin the same bits) of
 * g 2^19 and (t_a - t_b) 2^20 -- (g dT 2^39 + 2^31) >> 32, the flux in Q7
 * rounded half up -- doubled into Q23.8 (its bit 0 always clear; the double
 * folds into the caller's add as a shifted operand).  So the flux's error is
 * at most 2^-8 W (half the Q7 LSB) instead of 2^-9 W, for 1 product
 * instead of SMULL and three instructions of rounding: at the largest gain
 * (< 1.95e-3 K/W, Q-9.40) below 1e-5 K a tick, and unbiased.  No
 * saturation: |g| < WT_G_MAX_W_K = 2^12 (g 2^19 < 2^31) and both
 * temperatures in [0, WT_T_STATE_MAX_K = 2^11) (|dT| 2^20 < 2^31) give
 * |g dT| < 2^23 W, inside Q23.8 (and the Q7 value below 2^30).  The range
 * proof (tests/c/test_range_proof.c) checks every conductance and
 * temperature against the limits; tests/c/test_num.c the result against
 * the exact product. */
static inline wt_w_t wt_flux(wt_cond_t g, wt_x_t t_a_k, wt_x_t t_b_k)
{
#ifdef WT_REFERENCE_DOUBLE
    return g * (t_a_k - t_b_k);
#else
    _Static_assert((int64_t)WT_G_MAX_W_K * (1 << 19) <= (int64_t)1 << 31 && (int64_t)WT_T_STATE_MAX_K * (1 << 20) <= (int64_t)1 << 31,
                   "wt_flux's operands g 2^19 and dT 2^20 fit int32");
    /* the difference and its scaling unsigned: a state beyond the contract
     * (which the app holds only after the step, tests/c/test_app_task.c)
     * wraps, as the product's 64-bit forms truncate, with no undefined
     * behaviour; inside it the same bits as (t_a - t_b) 16 */
    return wt_mul_round(g, (int32_t)(((uint32_t)t_a_k - (uint32_t)t_b_k) * 16u), 32) * 2;
#endif
}

#endif /* WT_NUM_H */
