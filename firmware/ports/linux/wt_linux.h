/*
 * wt_linux.h - the Linux port's back ends.
 *
 * The binary runs exactly one back end, which owns its struct wt_port and
 * initialises the application with it.  Both back ends run the application
 * in one thread and take time only from integers (timestamps,
 * CLOCK_MONOTONIC).
 */
#ifndef WT_LINUX_H
#define WT_LINUX_H

#include <stdint.h>
#include "wt_app.h"

/* The Linux port's handle: each back end's sender behind one function. */
struct wt_port {
    wt_port_rc_t (*send)(struct wt_port *self, uint32_t id, const uint8_t *data, uint8_t len);
};

/*
 * candump -L lines on stdin, output frames in the same format on stdout
 * (tick rule: docs/ARCHITECTURE.md).  Returns the exit status: 0 at EOF,
 * 2 when malformed lines were skipped (each reported as stdin:LINE: what),
 * 1 for an I/O error (stdout closed by its reader included).
 */
int wt_stdio_run(wt_app_t *app, const wt_params_t *params);

/*
 * A raw SocketCAN socket on ifname; one tick per 10 ms of CLOCK_MONOTONIC
 * (timerfd), or with sync one tick per Sync frame.  Rides through the
 * interface going down and up and through bus-off (counted, reported on
 * stderr), and reopens the socket when the interface disappears.  Returns
 * the exit status: 0 after SIGINT or SIGTERM, 1 when the interface cannot
 * be used at start.
 */
int wt_socketcan_run(wt_app_t *app, const wt_params_t *params, const char *ifname, int sync);

#endif /* WT_LINUX_H */
