/*
 * fuzz_candump.c - libFuzzer harness on the candump -L line parser of the
 * Linux port (wheeltherm-ecu --stdio reads every byte of its input with it).
 *
 * Every input is one line (NUL-terminated copy, no newline).  The parser
 * must return 1, 0 or -1 with a message, never read past the line; a data
 * frame with a standard id it accepts must format back to a line that parses
 * to the same frame (the round trip the ECU's own output takes).
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "wt_candump.h"

#define CHECK(cond) do { if (!(cond)) { __builtin_trap(); } } while (0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char line[512];
    char again[512];
    wt_candump_frame_t f, g;
    const char *what = NULL;
    int r;
    if (size >= sizeof line) { return 0; }   /* the ECU refuses longer lines before parsing */
    memcpy(line, data, size);
    line[size] = '\0';
    if (memchr(line, '\n', size) != NULL) { return 0; }
    r = wt_candump_parse(line, &f, &what);
    CHECK(r == 1 || r == 0 || r == -1);
    if (r == -1) { CHECK(what != NULL && what[0] != '\0'); }
    if (r == 1 && f.kind == WT_FRAME_DATA && (f.id & 0x80000000u) == 0u) {
        int n;
        CHECK(f.len <= 8u && f.id <= 0x7FFu && f.t_us >= 0);
        n = wt_candump_format(again, sizeof again, f.t_us, f.ifname, f.id, f.data, f.len);
        CHECK(n > 0 && (size_t)n < sizeof again && again[n - 1] == '\n');
        again[n - 1] = '\0';
        CHECK(wt_candump_parse(again, &g, &what) == 1);
        CHECK(g.t_us == f.t_us && g.id == f.id && g.len == f.len && g.kind == f.kind);
        CHECK(memcmp(g.data, f.data, f.len) == 0 && strcmp(g.ifname, f.ifname) == 0);
    }
    return 0;
}
