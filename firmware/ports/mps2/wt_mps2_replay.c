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

/* Output records of one tick, in RAM: wt_port_send() only copies a frame
 * here (as a bus port would into a TX mailbox) and run_tick() writes them to
 * the semihosting file after wt_app_tick() returns, so that the tick's
 * instruction count (tools/arm/arm_bench.py) holds no stdio.  Room for two
 * ticks' frames; a full buffer is written out at once (never on this app). */
#define OUT_RECORDS_MAX (2u * WT_APP_FRAMES_PER_TICK)
_Static_assert(sizeof(wt_replay_record_t) == WT_REPLAY_RECORD_BYTES, "record layout");
_Static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "records are written in place, little-endian");

struct wt_port {
    FILE *out;
    uint32_t tick;          /* the tick being run */
    int io_error;
    uint32_t n_out;         /* records waiting in out_rec */
    wt_replay_record_t out_rec[OUT_RECORDS_MAX];
};

static struct wt_port s_port;
static wt_app_t s_app;
static volatile uint32_t s_ticks_run;
static char s_in_buf[IO_BUF_BYTES];
static char s_out_buf[IO_BUF_BYTES];

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void flush_out(wt_port_t *port)
{
    if (port->n_out != 0u && fwrite(port->out_rec, WT_REPLAY_RECORD_BYTES, port->n_out, port->out) != port->n_out) {
        port->io_error = 1;
    }
    port->n_out = 0u;
}

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    wt_replay_record_t *rec;
    uint8_t i;
    if (port == NULL || len > WT_REPLAY_DATA_MAX || port->io_error) { return WT_PORT_ERROR; }
    if (port->n_out == OUT_RECORDS_MAX) { flush_out(port); }
    /* the record's fields in place: the Cortex-M4 is little-endian, as the file */
    rec = &port->out_rec[port->n_out++];
    *rec = (wt_replay_record_t){ .tick = port->tick, .id = (uint16_t)id, .len = len };
    for (i = 0u; i < len; i++) { rec->data[i] = data[i]; }
    return WT_PORT_OK;
}

static void run_tick(uint32_t k)
{
    s_port.tick = k;
    /* called, not jumped to: tools/arm/wt_icount.c measures wt_app_tick
     * from its call to its return address */
    wt_app_tick(&s_app, k * (uint32_t)WT_DT_MS);
    flush_out(&s_port);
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
