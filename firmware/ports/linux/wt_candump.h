/*
 * wt_candump.h - one line of the candump -L log format, parsed and written.
 *
 *   (1700000000.123456) vcan0 100#0102030405060708
 *
 * Timestamps are integers throughout (seconds and microseconds; 1 to 6
 * fraction digits are accepted, candump writes 6), so the port has no
 * floating point.  Identifiers: 3 hex digits standard, 8 hex digits
 * extended (with SocketCAN's flag bits, so error frames read as such).
 * Data: 0 to 8 bytes as hex pairs, optionally followed by _<dlc> (len8_dlc);
 * "R" or "R<dlc>" a remote frame; "#<flags><data>" after the '#' a CAN FD
 * frame of up to 64 bytes.  An optional direction field after a blank
 * ("R" received, "T" sent: candump -x, python-can's writer) is accepted.
 */
#ifndef WT_CANDUMP_H
#define WT_CANDUMP_H

#include <stddef.h>
#include <stdint.h>

#define WT_CANDUMP_IFNAME_MAX 16   /* IFNAMSIZ, including the terminator */
#define WT_CANDUMP_DATA_MAX   64

enum wt_frame_kind { WT_FRAME_DATA = 0, WT_FRAME_REMOTE, WT_FRAME_ERROR, WT_FRAME_FD };

typedef struct {
    int64_t t_us;                   /* seconds * 1000000 + microseconds */
    char ifname[WT_CANDUMP_IFNAME_MAX];
    uint32_t id;                    /* identifier, CAN_EFF_FLAG set when extended */
    enum wt_frame_kind kind;
    uint8_t len;
    uint8_t data[WT_CANDUMP_DATA_MAX];
} wt_candump_frame_t;

/*
 * Parse one line (without its newline; a trailing '\r' is allowed).
 * Returns 1 for a frame, 0 for a blank line, -1 for a malformed line with a
 * short description of what is wrong in *what.
 */
int wt_candump_parse(const char *line, wt_candump_frame_t *f, const char **what);

/* Format a classic data frame with a standard identifier as one line with
 * its newline; returns the length written, or -1 when buf is too small. */
int wt_candump_format(char *buf, size_t size, int64_t t_us, const char *ifname,
                      uint32_t id, const uint8_t *data, uint8_t len);

#endif /* WT_CANDUMP_H */
