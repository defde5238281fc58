/*
 * fuzz_stdio.c - libFuzzer harness on the whole --stdio back end of
 * wheeltherm-ecu: the input is what arrives on stdin (candump -L lines with
 * any timestamps, gaps, garbage), run through wt_stdio_run with the real
 * application and core, exactly as the binary does.
 *
 * Checked on every input: the exit status is one of the documented ones
 * (0, 1, 2); every output line parses as a candump line on the input's
 * interface, carries a valid E2E CRC, and has a timestamp that never goes
 * back; and the output stays bounded whatever the timestamps say (a gap is
 * run for at most GAP_TICKS_BOUND ticks, then jumped, wt_linux.h), so an
 * hour's or 10^12 s jump cannot flood stdout.
 *
 * stdin and stdout are memfds swapped onto descriptors 0 and 1 for each run.
 */
#define _GNU_SOURCE
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "wt_app.h"
#include "wt_candump.h"
#include "wt_crc.h"
#include "wt_linux.h"
#include "wt_params.h"
#include "wt_port.h"

#define CHECK(cond) do { if (!(cond)) { __builtin_trap(); } } while (0)

#define INPUT_MAX_BYTES   4096
#define GAP_TICKS_BOUND   502      /* wt_stdio.c runs a gap for 500 ticks, then one jump tick */
#define FRAMES_PER_TICK   (2 * WT_CORNERS + 1)
#define LINE_MAX_OUT      128

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    return (port != NULL && port->send != NULL) ? port->send(port, id, data, len) : WT_PORT_ERROR;
}

static wt_app_t s_app;
static int s_in_fd = -1, s_out_fd = -1;

static void swap_in(const uint8_t *data, size_t size)
{
    if (s_in_fd < 0) {
        s_in_fd = memfd_create("fuzz-stdin", 0);
        s_out_fd = memfd_create("fuzz-stdout", 0);
        CHECK(s_in_fd >= 0 && s_out_fd >= 0);
    }
    CHECK(ftruncate(s_in_fd, 0) == 0 && ftruncate(s_out_fd, 0) == 0);
    CHECK(pwrite(s_in_fd, data, size, 0) == (ssize_t)size);
    CHECK(lseek(s_in_fd, 0, SEEK_SET) == 0 && lseek(s_out_fd, 0, SEEK_SET) == 0);
    CHECK(dup2(s_in_fd, STDIN_FILENO) == STDIN_FILENO);
    CHECK(dup2(s_out_fd, STDOUT_FILENO) == STDOUT_FILENO);
}

static size_t count_lines(const uint8_t *data, size_t size)
{
    size_t n = 1u, i;
    for (i = 0u; i < size; i++) { n += (data[i] == '\n'); }
    return n;
}

/* The first frame line's interface name, as the ECU would take it. */
static void first_ifname(const uint8_t *data, size_t size, char ifname[WT_CANDUMP_IFNAME_MAX])
{
    char line[512];
    size_t i = 0u;
    memcpy(ifname, "wt0", 4u);
    while (i < size) {
        size_t n = 0u;
        int bad = 0;
        wt_candump_frame_t f;
        const char *what;
        while (i < size && data[i] != '\n') {
            if (data[i] == '\0' || n + 1u >= sizeof line) { bad = 1; }
            if (!bad) { line[n++] = (char)data[i]; }
            i++;
        }
        i++;
        line[n] = '\0';
        if (!bad && wt_candump_parse(line, &f, &what) == 1) {
            memcpy(ifname, f.ifname, WT_CANDUMP_IFNAME_MAX);
            return;
        }
    }
}

static void check_output(size_t lines_in, const char *ifname)
{
    const off_t size = lseek(s_out_fd, 0, SEEK_END);
    const size_t bound = lines_in * GAP_TICKS_BOUND * FRAMES_PER_TICK;
    char *text, *line, *end;
    size_t lines_out = 0u;
    int64_t last_us = INT64_MIN;
    CHECK(size >= 0);
    if (size == 0) { return; }
    text = mmap(NULL, (size_t)size + 1u, PROT_READ | PROT_WRITE, MAP_PRIVATE, s_out_fd, 0);
    CHECK(text != MAP_FAILED);
    CHECK(text[size - 1] == '\n');
    for (line = text; line < text + size; line = end + 1) {
        wt_candump_frame_t f;
        const char *what = NULL;
        end = memchr(line, '\n', (size_t)(text + size - line));
        CHECK(end != NULL && end - line < LINE_MAX_OUT);
        *end = '\0';
        CHECK(wt_candump_parse(line, &f, &what) == 1);
        CHECK(f.kind == WT_FRAME_DATA && f.len >= 2u && f.id <= 0x7FFu);
        CHECK(strcmp(f.ifname, ifname) == 0);
        CHECK(f.data[0] == wt_crc8_e2e(f.data, f.len, (uint8_t)(f.id & 0xFFu)));
        CHECK(f.t_us >= last_us);
        last_us = f.t_us;
        lines_out++;
    }
    CHECK(lines_out <= bound);
    CHECK(munmap(text, (size_t)size + 1u) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char ifname[WT_CANDUMP_IFNAME_MAX];
    int status;
    if (size > INPUT_MAX_BYTES) { return 0; }
    swap_in(data, size);
    status = wt_stdio_run(&s_app, &wt_params_default);
    CHECK(status == 0 || status == 1 || status == 2);
    CHECK(status != 1);          /* a memfd neither fails to read nor closes */
    first_ifname(data, size, ifname);
    check_output(count_lines(data, size), ifname);
    return 0;
}
