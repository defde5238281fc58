/* The stdio back end: candump -L text in, candump -L text out. */
#include <errno.h>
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

static char s_ifname[WT_CANDUMP_IFNAME_MAX] = "wt0";
static int64_t s_tick_us;           /* timestamp of the tick being run */

static char s_in[IN_BUF_BYTES];
static size_t s_in_pos, s_in_len;
static char s_out[OUT_BUF_BYTES];
static size_t s_out_len;
static int s_io_error;

static void out_flush(void)
{
    size_t off = 0u;
    while (off < s_out_len && !s_io_error) {
        ssize_t w = write(STDOUT_FILENO, s_out + off, s_out_len - off);
        if (w < 0) {
            if (errno == EINTR) { continue; }
            fprintf(stderr, "wheeltherm-ecu: stdout: %s\n", strerror(errno));
            s_io_error = 1;
        } else {
            off += (size_t)w;
        }
    }
    s_out_len = 0u;
}

static int stdio_send(uint32_t id, const uint8_t *data, uint8_t len)
{
    int n;
    if (sizeof s_out - s_out_len < LINE_MAX_CHARS) { out_flush(); }
    n = wt_candump_format(s_out + s_out_len, sizeof s_out - s_out_len, s_tick_us, s_ifname, id, data, len);
    if (n < 0 || s_io_error) { return -1; }
    s_out_len += (size_t)n;
    return 0;
}

/*
 * Next line into line[] without its newline.  Returns 1 with a line, 0 at
 * EOF, -1 on a read error, -2 when the line is too long.  Output is flushed
 * before every read that may block, so a reader of stdout that feeds stdin
 * line by line never waits on our buffer.
 */
static int read_line(char *line, size_t size)
{
    size_t n = 0u;
    for (;;) {
        if (s_in_pos == s_in_len) {
            ssize_t r;
            out_flush();
            r = read(STDIN_FILENO, s_in, sizeof s_in);
            if (r < 0) {
                if (errno == EINTR) { continue; }
                return -1;
            }
            if (r == 0) {
                line[n] = '\0';
                return (n > 0u) ? 1 : 0;   /* a last line without newline still counts */
            }
            s_in_pos = 0u;
            s_in_len = (size_t)r;
        }
        while (s_in_pos < s_in_len) {
            char c = s_in[s_in_pos++];
            if (c == '\n') { line[n] = '\0'; return 1; }
            if (c == '\0' || n + 1u >= size) { return -2; }
            line[n++] = c;
        }
    }
}

int wt_stdio_run(void)
{
    char line[LINE_MAX_CHARS];
    unsigned long lineno = 0u;
    int have_t0 = 0;
    int64_t t0_us = 0;
    uint32_t k = 0u;        /* next tick */
    int status = 0;

    wt_linux_set_sender(stdio_send);
    for (;;) {
        wt_candump_frame_t f;
        const char *what = "";
        int r = read_line(line, sizeof line);
        int p;
        if (r == 0) { break; }
        lineno++;
        if (r == -1) {
            fprintf(stderr, "stdin:%lu: read error: %s\n", lineno, strerror(errno));
            status = 1;
            break;
        }
        if (r == -2) {
            fprintf(stderr, "stdin:%lu: line too long or holds a NUL byte (at most %d characters)\n",
                    lineno, LINE_MAX_CHARS - 1);
            status = 2;
            break;
        }
        p = wt_candump_parse(line, &f, &what);
        if (p == 0) { continue; }
        if (p < 0) {
            fprintf(stderr, "stdin:%lu: %s\n", lineno, what);
            status = 2;
            break;
        }
        if (!have_t0) {
            have_t0 = 1;
            t0_us = f.t_us;
            memcpy(s_ifname, f.ifname, sizeof s_ifname);
        }
        /* tick k runs at t0 + 10 ms * k; a frame at t is applied before tick k iff t < t0 + 10 ms * k */
        while (f.t_us >= t0_us + TICK_US * (int64_t)k) {
            s_tick_us = t0_us + TICK_US * (int64_t)k;
            wt_app_tick(k * WT_DT_MS);
            k++;
        }
        if (f.kind == WT_FRAME_DATA) {
            /* the time of a frame is that of the tick before it, as with --sync */
            wt_app_on_frame(f.id, f.data, f.len, (k - 1u) * WT_DT_MS);
        }
    }
    out_flush();
    if (s_io_error && status == 0) { status = 1; }
    return status;
}
