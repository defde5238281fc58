/*
 * wt_mps2_replay.c - the firmware's core and application on a Cortex-M4
 * under QEMU (-M mps2-an386 -semihosting), replaying recorded input frames
 * from a file and writing every output frame to another (layout:
 * wt_replay.h).  Files go through newlib's rdimon semihosting, so they are
 * read and written on the host running QEMU.
 *
 *   qemu-system-arm -M mps2-an386 -nographic -kernel wt_mps2_replay.elf \
 *       -semihosting-config enable=on,target=native,arg=replay,arg=IN,arg=OUT
 *
 * Exit status: 0 done, 2 bad arguments or a malformed record, 1 I/O error.
 */
#include <stdio.h>
#include <string.h>

#include "wt_app.h"
#include "wt_params.h"
#include "wt_port.h"
#include "wt_replay.h"

#define IO_BUF_BYTES 65536u
/* Consecutive ticks run for one gap in the input before the rest of it is
 * jumped over in one wt_app_tick() call: GAP_TICKS_RUN of the Linux stdio
 * back end (firmware/ports/linux/wt_stdio.c), so that both builds make the
 * same calls. */
#define GAP_TICKS_RUN 500u

struct wt_port {
    FILE *out;
    uint32_t tick;          /* the tick being run */
    int io_error;
};

static struct wt_port s_port;
static wt_app_t s_app;
static volatile uint32_t s_ticks_run;
static char s_in_buf[IO_BUF_BYTES];
static char s_out_buf[IO_BUF_BYTES];

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    uint8_t rec[WT_REPLAY_RECORD_BYTES] = { 0 };
    if (port == NULL || len > WT_REPLAY_DATA_MAX) { return WT_PORT_ERROR; }
    put_u32(rec, port->tick);
    rec[4] = (uint8_t)id;
    rec[5] = (uint8_t)(id >> 8);
    rec[6] = len;
    memcpy(&rec[8], data, len);
    if (fwrite(rec, sizeof rec, 1u, port->out) != 1u) {
        port->io_error = 1;
        return WT_PORT_ERROR;
    }
    return WT_PORT_OK;
}

static void run_tick(uint32_t k)
{
    s_port.tick = k;
    /* called, not jumped to: tools/arm/wt_icount.c measures wt_app_tick
     * from its call to its return address */
    wt_app_tick(&s_app, k * (uint32_t)WT_DT_MS);
    s_ticks_run++;
}

static int replay(FILE *in)
{
    uint8_t rec[WT_REPLAY_RECORD_BYTES];
    uint32_t next_tick = 0u;
    unsigned long n = 0u;

    while (fread(rec, sizeof rec, 1u, in) == 1u) {
        const uint32_t tick = get_u32(rec);
        const uint32_t id = (uint32_t)rec[4] | ((uint32_t)rec[5] << 8);
        const uint8_t len = rec[6];
        n++;
        if (len > WT_REPLAY_DATA_MAX || tick + 1u < next_tick) {
            fprintf(stderr, "replay: record %lu: %s\n", n,
                    len > WT_REPLAY_DATA_MAX ? "len > 8" : "tick goes back in time");
            return 2;
        }
        {
            uint32_t run = 0u;
            while (next_tick <= tick) {
                if (run == GAP_TICKS_RUN && next_tick < tick) { next_tick = tick; }
                run_tick(next_tick);
                next_tick++;
                run++;
            }
        }
        wt_app_on_frame(&s_app, id, &rec[8], len, tick * (uint32_t)WT_DT_MS);
    }
    if (ferror(in)) {
        fputs("replay: read error\n", stderr);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    FILE *in;
    int status;

    if (argc != 3) {
        fputs("usage: replay IN OUT (semihosting arguments)\n", stderr);
        return 2;
    }
    in = fopen(argv[1], "rb");
    if (in == NULL) {
        fprintf(stderr, "replay: cannot open %s\n", argv[1]);
        return 1;
    }
    s_port.out = fopen(argv[2], "wb");
    if (s_port.out == NULL) {
        fprintf(stderr, "replay: cannot create %s\n", argv[2]);
        (void)fclose(in);
        return 1;
    }
    (void)setvbuf(in, s_in_buf, _IOFBF, sizeof s_in_buf);
    (void)setvbuf(s_port.out, s_out_buf, _IOFBF, sizeof s_out_buf);

    wt_app_init(&s_app, &wt_params_default, &s_port);
    status = replay(in);
    (void)fclose(in);
    if (fclose(s_port.out) != 0) { s_port.io_error = 1; }
    if (status == 0 && s_port.io_error) {
        fprintf(stderr, "replay: cannot write %s\n", argv[2]);
        status = 1;
    }
    return status;
}
