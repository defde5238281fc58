/*
 * wt_port.h - the port contract: what the application needs from a platform,
 * and what a platform must do for the application.
 *
 * One application (firmware/app) runs on every platform: the Linux ECU
 * (ports/linux: SocketCAN and candump text), the host reference library
 * (ports/hostlib) and microcontrollers (ports/template is the skeleton a new
 * port starts from).  The application keeps all of its state in a wt_app_t
 * the port owns (static storage on a microcontroller); it never allocates,
 * blocks or touches hardware.
 *
 * The port provides (link-time, one definition per binary)
 *
 *   wt_port_send(port, id, data, len)
 *     Queue one classic CAN data frame: 11-bit identifier id, len 0..8
 *     bytes.  Called only from wt_app_tick(), never from an interrupt, up to
 *     WT_APP_FRAMES_PER_TICK times per tick; it must not block for long.
 *     Returns a wt_port_rc_t.  Anything but WT_PORT_OK means the frame was
 *     dropped: the application does not retry (the next tick sends fresher
 *     data), counts the failure and shows the count in Status (TxFailCount).
 *     port is the pointer given to wt_app_init(), passed back unchanged.
 *
 * The port must
 *   1. call wt_app_init() once before anything else;
 *   2. hand every received classic data frame to wt_app_on_frame(), with
 *      extended identifiers marked by WT_PORT_ID_EXTENDED (bit 31, as
 *      SocketCAN's CAN_EFF_FLAG); remote, error and CAN FD frames are not
 *      handed over (the application ignores what it does not know anyway);
 *   3. before each wt_app_tick(), deliver every frame received up to that
 *      moment (drain the receive queue), so an input is never seen stale
 *      while a fresh frame of it waits in a queue;
 *   4. call wt_app_tick() every WT_DT_MS (10 ms) of a monotonic millisecond
 *      clock.  A late call is not an error: the application integrates the
 *      time that passed (up to WT_APP_CATCHUP_TICKS steps) and counts the
 *      missed ticks in Status (OverrunCount); the port never runs ticks
 *      itself to catch up;
 *   5. report an outage of the bus (link down, bus-off, controller restart)
 *      with wt_app_note_outage() and keep calling wt_app_tick(): the
 *      application keeps its state, its inputs go STALE, sends fail and are
 *      counted, and everything resumes when frames flow again;
 *   6. call all of the above from one context (a microcontroller port
 *      queues frames in its receive interrupt and hands them over from the
 *      main loop).
 */
#ifndef WT_PORT_H
#define WT_PORT_H

#include <stdint.h>

#define WT_PORT_ID_EXTENDED 0x80000000u

typedef enum {
    WT_PORT_OK = 0,     /* queued for transmission */
    WT_PORT_BUSY,       /* transmit queue or mailboxes full: frame dropped */
    WT_PORT_DOWN,       /* link down or controller bus-off: frame dropped */
    WT_PORT_ERROR       /* any other failure (bad argument, I/O error): frame dropped */
} wt_port_rc_t;

/* Defined by each port: its driver handle, socket, output buffer ... */
typedef struct wt_port wt_port_t;

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len);

#endif /* WT_PORT_H */
