/*
 * wt_port.h - everything the application needs from a port.
 *
 * The application (wt_app.c) is driven by the port: the port calls
 * wt_app_on_frame() for every received data frame, wt_app_tick() every
 * 10 ms, and wt_app_note_overrun() when it missed ticks.  In return the port
 * provides one function, so that a microcontroller port can implement it
 * with a single transmit mailbox.
 *
 * wt_port_send
 *   Queue one classic CAN data frame with an 11-bit identifier id and len
 *   (0..8) bytes of data for transmission.  Called only from wt_app_tick(),
 *   never from an interrupt.  It must not block for long: the 100 Hz task
 *   sends 9 frames per tick.  Returns 0 when the frame was queued, nonzero
 *   when it was dropped (the application does not retry: the next tick
 *   sends fresher data).
 */
#ifndef WT_PORT_H
#define WT_PORT_H

#include <stdint.h>

int wt_port_send(uint32_t id, const uint8_t *data, uint8_t len);

#endif /* WT_PORT_H */
