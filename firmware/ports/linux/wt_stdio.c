/* The stdio back end: candump -L text in, candump -L text out. */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "wt_app.h"
#include "wt_candump.h"
#include "wt_linux.h"
#include "wt_params.h"

#define TICK_US ((int64_t)WT_DT_MS * 1000)
#define LINE_MAX_CHARS 512      /* an FD frame of 64 bytes takes < 200 */
#define IN_BUF_BYTES 65536
#define OUT_BUF_BYTES 65536
/* A gap in the log longer than this many ticks is run for this many ticks
 * (inputs go stale, fallbacks take over, as in the car), then jumped over in
 * one call, which the application counts (OverrunCount): the output of any
 * gap is bounded, whatever the timestamps say. */
#define GAP_TICKS_RUN 500
#define MALFORMED_REPORTED 10   /* lines reported one by one; the rest are counted */

typedef struct {
    struct wt_port base;
    char ifname[WT_CANDUMP_IFNAME_MAX];
    int64_t tick_us;            /* timestamp of the tick being run */
    char out[OUT_BUF_BYTES];
    size_t out_len;
    unsigned long lines_out;
    int io_error;
} stdio_port_t;

static char s_in[IN_BUF_BYTES];
static size_t s_in_pos, s_in_len;

static void out_flush(stdio_port_t *sp)
{
    size_t off = 0u;
    while (off < sp->out_len && !sp->io_error) {
        ssize_t w = write(STDOUT_FILENO, sp->out + off, sp->out_len - off);
        if (w < 0) {
            if (errno == EINTR) { continue; }
            if (errno == EPIPE) {
                fprintf(stderr, "wheeltherm-ecu: stdout was closed by its reader after %lu lines; stopping\n",
                        sp->lines_out);
            } else {
                fprintf(stderr, "wheeltherm-ecu: stdout: %s\n", strerror(errno));
            }
            sp->io_error = 1;
        } else {
            off += (size_t)w;
        }
    }
    sp->out_len = 0u;
}

static wt_port_rc_t stdio_send(struct wt_port *self, uint32_t id, const uint8_t *data, uint8_t len)
{
    stdio_port_t *sp = (stdio_port_t *)(void *)self;
    int n;
    if (sizeof sp->out - sp->out_len < LINE_MAX_CHARS) { out_flush(sp); }
    if (sp->io_error) { return WT_PORT_DOWN; }
    n = wt_candump_format(sp->out + sp->out_len, sizeof sp->out - sp->out_len, sp->tick_us, sp->ifname,
                          id, data, len);
    if (n < 0) { return WT_PORT_ERROR; }
    sp->out_len += (size_t)n;
    sp->lines_out++;
    return WT_PORT_OK;
}

/*
 * Next line into line[] without its newline.  Returns 1 with a line, 0 at
 * EOF, -1 on a read error, -2 when the line is too long or holds a NUL (the
 * rest of it is skipped).  Output is flushed before every read that may
 * block, so a reader of stdout that feeds stdin line by line never waits on
 * our buffer.
 */
static int read_line(stdio_port_t *sp, char *line, size_t size)
{
    size_t n = 0u;
    int bad = 0;
    for (;;) {
        if (s_in_pos == s_in_len) {
            ssize_t r;
            out_flush(sp);
            r = read(STDIN_FILENO, s_in, sizeof s_in);
            if (r < 0) {
                if (errno == EINTR) { continue; }
                return -1;
            }
            if (r == 0) {
                line[n] = '\0';
                if (bad) { return -2; }
                return (n > 0u) ? 1 : 0;   /* a last line without newline still counts */
            }
            s_in_pos = 0u;
            s_in_len = (size_t)r;
        }
        while (s_in_pos < s_in_len) {
            char c = s_in[s_in_pos++];
            if (c == '\n') { line[n] = '\0'; return bad ? -2 : 1; }
            if (c == '\0' || n + 1u >= size) { bad = 1; }
            if (!bad) { line[n++] = c; }
        }
    }
}

/* Run ticks up to and including tick index last, bounded per gap. */
static void run_ticks_to(wt_app_t *app, stdio_port_t *sp, int64_t t0_us, int64_t *k, int64_t last)
{
    int64_t run = 0;
    while (*k <= last && !sp->io_error) {
        if (run == GAP_TICKS_RUN && *k < last) { *k = last; }   /* jump: the app counts what it skips */
        sp->tick_us = t0_us + TICK_US * *k;
        /* the app's clock: 10 ms per tick, wrapping harmlessly (differences only) */
        wt_app_tick(app, (uint32_t)((uint64_t)*k * WT_DT_MS));
        (*k)++;
        run++;
    }
}

int wt_stdio_run(wt_app_t *app, const wt_params_t *params)
{
    static stdio_port_t sp;
    char line[LINE_MAX_CHARS];
    unsigned long lineno = 0u;
    unsigned long malformed = 0u;
    int have_t0 = 0;
    int64_t t0_us = 0;
    int64_t k = 0;          /* next tick */
    int status = 0;

    sp.base.send = stdio_send;
    memcpy(sp.ifname, "wt0", 4u);
    /* a closed stdout is an error to report, not a signal to die of */
    (void)signal(SIGPIPE, SIG_IGN);
    wt_app_init(app, params, &sp.base);
    while (!sp.io_error) {
        wt_candump_frame_t f;
        const char *what = "";
        int r = read_line(&sp, line, sizeof line);
        int p;
        if (r == 0) { break; }
        lineno++;
        if (r == -1) {
            fprintf(stderr, "stdin:%lu: read error: %s\n", lineno, strerror(errno));
            status = 1;
            break;
        }
        if (r == -2) {
            what = "line too long or holds a NUL byte (at most 511 characters)";
            p = -1;
        } else {
            p = wt_candump_parse(line, &f, &what);
        }
        if (p == 0) { continue; }
        if (p < 0) {
            if (++malformed <= MALFORMED_REPORTED) { fprintf(stderr, "stdin:%lu: %s (line skipped)\n", lineno, what); }
            continue;
        }
        if (!have_t0) {
            have_t0 = 1;
            t0_us = f.t_us;
            memcpy(sp.ifname, f.ifname, sizeof sp.ifname);
        }
        /* tick k runs at t0 + 10 ms * k; a frame at t is applied before tick k iff t < t0 + 10 ms * k */
        if (f.t_us >= t0_us) { run_ticks_to(app, &sp, t0_us, &k, (f.t_us - t0_us) / TICK_US); }
        if (f.kind == WT_FRAME_DATA) {
            /* the time of a frame is that of the tick before it, as with --sync */
            wt_app_on_frame(app, f.id, f.data, f.len, (uint32_t)((uint64_t)(k - 1) * WT_DT_MS));
        }
    }
    out_flush(&sp);
    if (malformed > 0u) {
        fprintf(stderr, "stdin: %lu malformed line%s skipped of %lu\n", malformed, (malformed == 1u) ? "" : "s",
                lineno);
        if (status == 0) { status = 2; }
    }
    if (sp.io_error) { status = 1; }
    return status;
}
