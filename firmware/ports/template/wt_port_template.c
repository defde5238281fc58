/*
 * wt_port_template.c - the skeleton of a new port (see firmware/app/wt_port.h).
 *
 * Copy this file for a new platform and fill in the three marked places:
 * the transmit path (can_hw_transmit), the receive interrupt (the ISR calls
 * wt_port_template_rx_isr) and the 1 ms clock.  Everything else - the receive
 * queue, draining it before the tick, the 10 ms schedule, counting outages -
 * is the contract, already written.  It builds and runs on a host as is
 * (make build/bin/wt-port-template): the hardware hooks are stubs that
 * loop the bus back, so the contract is exercised end to end.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "wt_app.h"
#include "wt_params.h"
#include "wt_port.h"

#define RX_QUEUE_LEN 64u   /* power of two; > frames per tick on a busy bus */

typedef struct {
    uint32_t id;
    uint8_t len;
    uint8_t data[8];
} rx_frame_t;

struct wt_port {
    /* receive queue: written by the ISR only (head), read by the main loop only (tail) */
    volatile uint32_t rx_head;
    uint32_t rx_tail;
    rx_frame_t rx[RX_QUEUE_LEN];
    volatile uint32_t rx_overflow;  /* frames the queue had no room for */
    volatile uint32_t now_ms;       /* the 1 ms clock (SysTick) */
    volatile uint8_t bus_off;       /* set by the controller's error interrupt */
    uint32_t sent;
};

static struct wt_port s_port;
static wt_app_t s_app;

/* --- 1. hardware: transmit one frame into a free mailbox ----------------------- */
static wt_port_rc_t can_hw_transmit(struct wt_port *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    /* On hardware: find a free TX mailbox, write id/len/data, request
     * transmission; no free mailbox -> WT_PORT_BUSY.  Here: loop back. */
    (void)id;
    (void)data;
    (void)len;
    port->sent++;
    return WT_PORT_OK;
}

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    if ((port == NULL) || (data == NULL && len > 0u) || (len > 8u) || (id > 0x7FFu)) { return WT_PORT_ERROR; }
    if (port->bus_off) { return WT_PORT_DOWN; }
    return can_hw_transmit(port, id, data, len);
}

/* --- 2. hardware: the receive interrupt hands each frame to this ---------------- */
void wt_port_template_rx_isr(uint32_t id, uint8_t extended, const uint8_t *data, uint8_t len);
void wt_port_template_rx_isr(uint32_t id, uint8_t extended, const uint8_t *data, uint8_t len)
{
    struct wt_port *p = &s_port;
    const uint32_t head = p->rx_head;
    rx_frame_t *f;
    if ((head - p->rx_tail) >= RX_QUEUE_LEN) { p->rx_overflow++; return; }
    f = &p->rx[head % RX_QUEUE_LEN];
    f->id = extended ? (id | WT_PORT_ID_EXTENDED) : id;
    f->len = (len > 8u) ? 8u : len;
    memcpy(f->data, data, f->len);
    p->rx_head = head + 1u;   /* publish after the copy */
}

/* --- 3. hardware: SysTick every 1 ms increments now_ms --------------------------- */
static void systick_isr(void) { s_port.now_ms++; }

/* Contract, point 3: every frame received so far, before the tick. */
static void drain_rx(void)
{
    struct wt_port *p = &s_port;
    while (p->rx_tail != p->rx_head) {
        const rx_frame_t *f = &p->rx[p->rx_tail % RX_QUEUE_LEN];
        wt_app_on_frame(&s_app, f->id, f->data, f->len, p->now_ms);
        p->rx_tail++;
    }
}

/* The main loop's body: returns after one 10 ms period. */
static void main_loop_once(uint32_t *next_tick_ms, uint8_t *was_bus_off)
{
    drain_rx();
    if (s_port.bus_off && !*was_bus_off) { wt_app_note_outage(&s_app); }   /* contract, point 5 */
    *was_bus_off = s_port.bus_off;
    if ((int32_t)(s_port.now_ms - *next_tick_ms) >= 0) {
        wt_app_tick(&s_app, s_port.now_ms);   /* late is fine: the app catches up */
        *next_tick_ms += WT_DT_MS;
    }
}

int main(void)
{
    static const uint8_t wheels[8] = { 0x10, 0x27, 0x10, 0x27, 0x10, 0x27, 0x10, 0x27 };  /* 100 rad/s */
    uint32_t next_tick_ms = 0u;
    uint8_t was_bus_off = 0u;
    uint32_t ms;
    wt_app_init(&s_app, &wt_params_default, &s_port);
    /* one simulated second: a wheel-speed frame every 10 ms, a bus-off at 500 ms */
    for (ms = 0u; ms < 1000u; ms++) {
        if (ms % WT_DT_MS == 0u) { wt_port_template_rx_isr(0x100u, 0u, wheels, 8u); }
        s_port.bus_off = (uint8_t)(ms >= 500u && ms < 600u);
        main_loop_once(&next_tick_ms, &was_bus_off);
        systick_isr();
    }
    /* 100 ticks, a Status every tenth (its 100 ms cycle; no corner started:
     * no TPMS, within the wait), the one of 500 ms lost to the bus-off */
    return (s_app.count.ticks == 100u && s_app.count.outages == 1u && s_app.count.tx_fail == 1u
            && s_port.sent == 9u) ? 0 : 1;
}
