/*
 * wt_linux.h - the Linux port's back ends, and the wt_port_send() they share.
 *
 * The binary runs exactly one back end; it installs its sender before the
 * application sends anything.  Both back ends run the application in one
 * thread and take time only from integers (timestamps, CLOCK_MONOTONIC).
 */
#ifndef WT_LINUX_H
#define WT_LINUX_H

#include <stdint.h>

typedef int (*wt_linux_sender_t)(uint32_t id, const uint8_t *data, uint8_t len);

void wt_linux_set_sender(wt_linux_sender_t sender);

/*
 * candump -L lines on stdin, output frames in the same format on stdout
 * (tick rule: docs/ARCHITECTURE.md).  Returns the exit status: 0 at EOF,
 * 2 for a malformed line (reported as stdin:LINE: what), 1 for an I/O error.
 */
int wt_stdio_run(void);

/*
 * A raw SocketCAN socket on ifname; one tick per 10 ms of CLOCK_MONOTONIC
 * (timerfd), or with sync one tick per Sync frame.  Returns the exit status:
 * 0 after SIGINT or SIGTERM, 1 when the interface cannot be used.
 */
int wt_socketcan_run(const char *ifname, int sync);

#endif /* WT_LINUX_H */
