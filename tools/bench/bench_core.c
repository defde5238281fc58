/*
 * bench_core.c - cost of one 4-corner tick of the fixed-point core.
 *
 *   bench_core ROWS.bin [REPEAT]
 *
 * ROWS.bin holds hostlib input rows (int32, WT_HL_IN_COLS per tick, written
 * by tools/bench.py from a real session).  They are run through the
 * application (wt_hl_model_inputs) before timing, and what the model
 * received is replayed, so only wt_model_step() is measured; under
 * `valgrind --tool=callgrind --toggle-collect=bench_model_ticks` (the timed
 * loop only: the application's own run calls wt_model_step too) the instruction
 * count divided by the printed tick count is the cost per tick.
 * Prints: ticks, ns per tick, sizeof(wt_model_t).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "wt_hostlib.h"
#include "wt_inputs.h"
#include "wt_model.h"

#define MAX_TICKS 200000

static wt_model_inputs_t inputs[MAX_TICKS];
static uint8_t started[MAX_TICKS];
static int32_t rows[MAX_TICKS][WT_HL_IN_COLS];
static wt_model_t model;

/* The timed loop, by name for callgrind's --toggle-collect. */
__attribute__((noinline)) void bench_model_ticks(size_t n, long repeat);
__attribute__((noinline)) void bench_model_ticks(size_t n, long repeat)
{
    for (long r = 0; r < repeat; r++) {
        for (size_t k = 0; k < n; k++) { wt_model_step(&model, &inputs[k]); }
    }
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_core ROWS.bin [REPEAT]\n");
        return 2;
    }
    const long repeat = (argc > 2) ? strtol(argv[2], NULL, 10) : 1;
    FILE *f = fopen(argv[1], "rb");
    if (f == NULL) { perror(argv[1]); return 2; }
    const size_t n = fread(rows, sizeof rows[0], MAX_TICKS, f);
    fclose(f);
    if (n == 0 || repeat < 1) { fprintf(stderr, "%s: no rows\n", argv[1]); return 2; }

    if (wt_hl_model_inputs(&wt_params_default, &rows[0][0], (int32_t)n, inputs, started) != 0) { return 2; }

    wt_model_init(&model, &wt_params_default);
    /* every corner starts at once, from the parameters' cold fill */
    for (int c = 0; c < WT_CORNERS; c++) {
        wt_model_start_corner(&model, c, wt_params_default.t_cold_k[0], wt_params_default.p_cold_kpa[0],
                              inputs[n - 1].t_air_k);
    }
    const int64_t t0 = now_ns();
    bench_model_ticks(n, repeat);
    const int64_t t1 = now_ns();
    const double ticks = (double)n * (double)repeat;
    wt_corner_out_t out;
    wt_model_output(&model, WT_FL, &out);  /* keep the work observable */
    printf("ticks %.0f ns_per_tick %.1f model_bytes %zu liner_fl_raw %ld\n", ticks,
           (double)(t1 - t0) / ticks, sizeof(wt_model_t), (long)out.t_liner_k);
    return 0;
}
