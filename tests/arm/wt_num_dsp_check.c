/*
 * wt_num_dsp_check - the Cortex-M4 products of wt_num.h (WT_NUM_ARM_DSP:
 * SMLAL into the rounding constant; SMULL, LSRS, ORR, ADC for a shift known
 * at compile time; SMMULR for a shift of 32) against the portable 64-bit
 * forms of the same header, on the M4 itself.
 *
 * The host's C tests compile only the portable forms, so a wrong shift or
 * rounding constant in the inline assembly would pass them; the whole-session
 * replay (tests/py/test_arm_qemu.py) sees it only where the session's values
 * reach it.  This program checks every shift 1..32, passed as a variable
 * and as a constant (the two code paths), on edge operands and on
 * pseudo-random ones of every magnitude, the result and whether it
 * saturated, and exits 0 when all agree.  Run under QEMU's mps2-an386 with
 * semihosting (tests/py/test_arm_num.py, tools/mutate.py for wt_num.h).
 * And the saturating add and subtract (QADD, QSUB) against their portable
 * forms, on the same edge and random operands.
 */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>

#include "wt_num.h"

#ifndef WT_NUM_ARM_DSP
#error "built without the DSP products: nothing to check (needs -mcpu=cortex-m4 -mthumb)"
#endif

static uint32_t s_saturations;

void wt_num_check_saturated(void) { s_saturations++; }

static const int32_t EDGES[] = {
    0, 1, -1, 2, -2, 3, -3, 0x7FFF, -0x8000, 0x8000, 0x10000, -0x10000, 46340, 46341, -46341,
    0x55555555, -0x55555556, 0x40000000, -0x40000000, INT32_MAX, INT32_MIN, INT32_MAX - 1, INT32_MIN + 1,
};
#define N_EDGES (sizeof EDGES / sizeof EDGES[0])

static uint32_t s_rng = 0x9E3779B9u;

/* xorshift32: reproducible operands, no libc state */
static uint32_t next_u32(void)
{
    s_rng ^= s_rng << 13;
    s_rng ^= s_rng >> 17;
    s_rng ^= s_rng << 5;
    return s_rng;
}

/* a value of random magnitude (0..31 bits), so that small products, which
 * the model's are, get as many checks as the saturating ones */
static int32_t random_operand(void)
{
    const uint32_t bits = next_u32() & 31u;
    return (int32_t)next_u32() >> bits;
}

static unsigned long s_checked;

/* wt_mul_round and wt_mul_round_sat with the shift a compile-time constant,
 * as the model calls them (WT_NUM_ARM_CONST_SHIFT: SMULL, LSRS, ORR, ADC;
 * SSAT for the saturating check): one function per shift; check() calls them
 * with a variable shift too (SMLAL). */
#define MUL_ROUND_AT(S) static int32_t mul_round_##S(int32_t a, int32_t b) { return wt_mul_round(a, b, S##u); } \
    static int32_t mul_round_sat_##S(int32_t a, int32_t b) { return wt_mul_round_sat(a, b, S##u); }
#define SHIFTS(X) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12) X(13) X(14) X(15) X(16) \
                  X(17) X(18) X(19) X(20) X(21) X(22) X(23) X(24) X(25) X(26) X(27) X(28) X(29) X(30) X(31) X(32)
SHIFTS(MUL_ROUND_AT)
#define MUL_ROUND_ENTRY(S) mul_round_##S,
static int32_t (*const MUL_ROUND_CONST[])(int32_t, int32_t) = { SHIFTS(MUL_ROUND_ENTRY) };
#define MUL_ROUND_SAT_ENTRY(S) mul_round_sat_##S,
static int32_t (*const MUL_ROUND_SAT_CONST[])(int32_t, int32_t) = { SHIFTS(MUL_ROUND_SAT_ENTRY) };

static int check(int32_t a, int32_t b, unsigned s)
{
    const int32_t want = wt_round_low32((int64_t)a * b, s);
    const int32_t got = wt_mul_round(a, b, s);
    const int32_t got_const = MUL_ROUND_CONST[s - 1u](a, b);

    const uint32_t before = s_saturations;
    const int32_t want_sat = wt_sat32(wt_rshift_round_prod((int64_t)a * b, s));
    const uint32_t want_flags = s_saturations - before;
    const int32_t got_sat = wt_mul_round_sat(a, b, s);
    const uint32_t got_flags = s_saturations - before - want_flags;
    const int32_t got_sat_const = MUL_ROUND_SAT_CONST[s - 1u](a, b);
    const uint32_t got_flags_const = s_saturations - before - want_flags - got_flags;

    s_checked++;
    if (got == want && got_const == want && got_sat == want_sat && got_sat_const == want_sat
        && got_flags == want_flags && got_flags_const == want_flags) {
        return 0;
    }
    printf("wt_num_dsp_check: a=%" PRId32 " b=%" PRId32 " s=%u: wt_mul_round %" PRId32 " (constant shift %" PRId32
           ", want %" PRId32 "), wt_mul_round_sat %" PRId32 " (constant shift %" PRId32 ", want %" PRId32
           "), saturated %" PRIu32 " (constant shift %" PRIu32 ", want %" PRIu32 ")\n",
           a, b, s, got, got_const, want, got_sat, got_sat_const, want_sat, got_flags, got_flags_const, want_flags);
    return 1;
}

/* QADD and QSUB (wt_add32_sat, wt_sub32_sat on the M4) against the portable
 * forms, which this build takes (WT_NUM_SATURATE_HOOK), result and count. */
static unsigned long s_sums;

static int check_sum(int32_t a, int32_t b)
{
    const uint32_t before = s_saturations;
    const int32_t want_add = wt_add32_sat(a, b);
    const int32_t want_sub = wt_sub32_sat(a, b);
    const uint32_t saturated = s_saturations - before;
    const int32_t got_add = wt_qadd32(a, b), got_sub = wt_qsub32(a, b);
    s_sums++;
    if ((got_add == want_add) && (got_sub == want_sub) && (s_saturations - before == saturated)) { return 0; }
    printf("wt_num_dsp_check: a=%" PRId32 " b=%" PRId32 ": QADD %" PRId32 " (want %" PRId32 "), QSUB %" PRId32
           " (want %" PRId32 ")\n", a, b, got_add, want_add, got_sub, want_sub);
    return 1;
}

int main(void)
{
    for (unsigned i = 0u; i < N_EDGES; i++) {
        for (unsigned j = 0u; j < N_EDGES; j++) {
            if (check_sum(EDGES[i], EDGES[j]) != 0) { return 1; }
        }
    }
    for (unsigned k = 0u; k < 20000u; k++) {
        if (check_sum(random_operand(), random_operand()) != 0) { return 1; }
    }
    printf("wt_num_dsp_check: %lu sums agree\n", s_sums);
    for (unsigned s = 1u; s <= 32u; s++) {
        for (unsigned i = 0u; i < N_EDGES; i++) {
            for (unsigned j = 0u; j < N_EDGES; j++) {
                if (check(EDGES[i], EDGES[j], s) != 0) {
                    return 1;
                }
            }
        }
        for (unsigned k = 0u; k < 4000u; k++) {
            if (check(random_operand(), random_operand(), s) != 0) {
                return 1;
            }
        }
    }
    printf("wt_num_dsp_check: %lu products agree\n", s_checked);
    return 0;
}
