/*
 * bxCAN1 driver, RM0090 32.
 *
 *   pins       PB8 CAN1_RX, PB9 CAN1_TX, alternate function 9
 *   bit rate   WT_CAN_BITRATE (build config, 500000 or 1000000), timing
 *              from the APB1 clock actually running (wt_stm32_bittiming.h);
 *              a clock with no exact timing leaves the controller off
 *   filters    16-bit list mode, four identifiers per bank, exactly the
 *              DBC's input messages (wheeltherm_can.h), all into FIFO 0:
 *              the CPU never sees another frame
 *   receive    FIFO 0 message-pending interrupt -> ring of RX_RING frames;
 *              the main loop drains it into wt_app_on_frame() before
 *              every tick (wt_port.h, point 3)
 *   transmit   wt_port_send() queues into a ring of TX_RING frames, the
 *              mailbox-empty interrupt moves them into the three mailboxes
 *              in request order (TXFP), so the 9 frames of a tick go out in
 *              the order the application sent them
 *   bus-off    ABOM: the controller rejoins by itself after 128 x 11
 *              recessive bits; the status-change interrupt counts events,
 *              the poll tells the application (wt_app_note_outage) and
 *              sends return WT_PORT_DOWN until the controller is back
 *
 * Every wait on the controller is bounded.  When initialisation times out
 * (no transceiver, bus stuck dominant, or QEMU, which has no bxCAN and
 * reads 0) the driver reports WT_CAN_INIT_TIMEOUT, drops what the
 * application sends, and wt_stm32_can_poll() tries again once a second.
 */
#include <stddef.h>
#include "stm32f4_regs.h"
#include "wheeltherm_can.h"
#include "wt_app.h"
#include "wt_port.h"
#include "wt_stm32.h"
#include "wt_stm32_bittiming.h"

#ifndef WT_CAN_BITRATE
#define WT_CAN_BITRATE 500000u
#endif
_Static_assert(WT_CAN_BITRATE == 500000u || WT_CAN_BITRATE == 1000000u || WT_CAN_BITRATE == 250000u,
               "WT_CAN_BITRATE: 250000, 500000 or 1000000");

#define RX_RING 32u     /* power of two; 4 input frames per 10 ms at 100 Hz, TPMS and environment at 1 Hz */
#define TX_RING 16u     /* power of two; 9 frames per tick */
#define WAIT_LOOPS 20000u     /* ~1 ms at 168 MHz; INAK follows 11 recessive bits after the frame on the bus */
#define RETRY_MS 1000u
#define CAN_IRQ_PRIORITY 0x80u

typedef struct {
    uint16_t id;
    uint8_t len;
    uint8_t data[8];
} frame_t;

static const uint16_t s_input_ids[] = {
    WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID,
    WHEELTHERM_CAN_IMU_FRAME_ID, WHEELTHERM_CAN_DRIVER_FRAME_ID,
    WHEELTHERM_CAN_TPMS_FL_FRAME_ID, WHEELTHERM_CAN_TPMS_FR_FRAME_ID,
    WHEELTHERM_CAN_TPMS_RL_FRAME_ID, WHEELTHERM_CAN_TPMS_RR_FRAME_ID,
    WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID, WHEELTHERM_CAN_BLANKING_FRAME_ID,
};
#define INPUT_IDS (sizeof s_input_ids / sizeof s_input_ids[0])
#define FILTER_BANKS ((INPUT_IDS + 3u) / 4u)

/* The port handle of wt_port.h: bxCAN1 and its queues. */
struct wt_port {
    frame_t rx[RX_RING];
    volatile uint32_t rx_head;      /* written by the RX interrupt only */
    volatile uint32_t rx_tail;      /* by the main loop only */
    frame_t tx[TX_RING];
    volatile uint32_t tx_head;      /* by wt_port_send only */
    volatile uint32_t tx_tail;      /* by fill_mailboxes, interrupts masked */
    uint32_t apb1_hz;
    uint32_t last_try_ms;
    uint8_t was_down;               /* the application was told of this outage */
};

static struct wt_port s_can1;

wt_port_t *wt_stm32_can_port(void) { return &s_can1; }

static int wait_msr(uint32_t mask, uint32_t value)
{
    uint32_t n;
    for (n = 0u; n < WAIT_LOOPS; n++) {
        if ((CAN1->MSR & mask) == value) { return 1; }
    }
    return 0;
}

static void pins_init(void)
{
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOBEN;
    GPIOB->MODER = (GPIOB->MODER & ~((3u << 16) | (3u << 18))) | (GPIO_MODE_AF << 16) | (GPIO_MODE_AF << 18);
    GPIOB->OSPEEDR |= (GPIO_SPEED_HIGH << 16) | (GPIO_SPEED_HIGH << 18);
    GPIOB->AFR[1] = (GPIOB->AFR[1] & ~0xFFu) | (GPIO_AF9_CAN1 << 0) | (GPIO_AF9_CAN1 << 4);
}

/* 16-bit list mode: FR1 = id0 | id1 << 16, FR2 = id2 | id3 << 16; an
 * unused slot repeats the bank's first identifier. */
static void filters_init(void)
{
    uint32_t bank;
    CAN1->FMR |= CAN_FMR_FINIT;
    CAN1->FA1R = 0u;
    for (bank = 0u; bank < FILTER_BANKS; bank++) {
        uint32_t f[4];
        uint32_t k;
        for (k = 0u; k < 4u; k++) {
            const uint32_t i = bank * 4u + k;
            f[k] = CAN_FILTER16_STID(s_input_ids[i < INPUT_IDS ? i : bank * 4u]);
        }
        CAN1->FB[bank].FR1 = f[0] | (f[1] << 16);
        CAN1->FB[bank].FR2 = f[2] | (f[3] << 16);
    }
    CAN1->FM1R = (1u << FILTER_BANKS) - 1u;
    CAN1->FS1R = 0u;
    CAN1->FFA1R = 0u;
    CAN1->FA1R = (1u << FILTER_BANKS) - 1u;
    CAN1->FMR &= ~CAN_FMR_FINIT;
}

static void try_init(struct wt_port *p)
{
    wt_can_timing_t t;
    if (wt_can_timing(p->apb1_hz, WT_CAN_BITRATE, &t) != 0) {
        wt_stm32_diag.can_state = WT_CAN_OFF;      /* no exact bit timing at this clock */
        return;
    }
    wt_stm32_diag.can_init_attempts++;
    CAN1->MCR = CAN_MCR_INRQ;                      /* leaves sleep, requests initialisation */
    if (!wait_msr(CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK)) {
        wt_stm32_diag.can_state = WT_CAN_INIT_TIMEOUT;
        return;
    }
    CAN1->MCR = CAN_MCR_INRQ | CAN_MCR_ABOM | CAN_MCR_TXFP | CAN_MCR_DBF;
    CAN1->BTR = CAN_BTR_BRP(t.brp - 1u) | CAN_BTR_TS1(t.ts1_tq - 1u) | CAN_BTR_TS2(t.ts2_tq - 1u)
              | CAN_BTR_SJW(t.sjw_tq - 1u);
    filters_init();
    CAN1->IER = CAN_IER_TMEIE | CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_BOFIE | CAN_IER_ERRIE;
    CAN1->MCR &= ~CAN_MCR_INRQ;                    /* normal mode after 11 recessive bits */
    if (!wait_msr(CAN_MSR_INAK, 0u)) {
        wt_stm32_diag.can_state = WT_CAN_INIT_TIMEOUT;
        return;
    }
    wt_stm32_diag.can_state = WT_CAN_ON;
}

void wt_stm32_can_init(uint32_t apb1_hz)
{
    s_can1.apb1_hz = apb1_hz;
    RCC->APB1ENR |= RCC_APB1ENR_CAN1EN;
    pins_init();
    nvic_enable(IRQ_CAN1_TX, CAN_IRQ_PRIORITY);
    nvic_enable(IRQ_CAN1_RX0, CAN_IRQ_PRIORITY);
    nvic_enable(IRQ_CAN1_SCE, CAN_IRQ_PRIORITY);
    try_init(&s_can1);
}

void wt_stm32_can_rx0_irq(void);
void wt_stm32_can_rx0_irq(void)
{
    struct wt_port *p = &s_can1;
    uint32_t guard;
    /* bounded: at most the three frames FIFO 0 holds, even if FMP0 misreads */
    for (guard = 0u; guard < 3u && (CAN1->RF0R & CAN_RF0R_FMP0_MASK) != 0u; guard++) {
        const stm32_can_rx_fifo_t *m = &CAN1->RX[0];
        const uint32_t rir = m->RIR;
        const uint32_t head = p->rx_head;
        if ((rir & (CAN_RIR_IDE | CAN_RIR_RTR)) == 0u && head - p->rx_tail < RX_RING) {
            frame_t *f = &p->rx[head & (RX_RING - 1u)];
            const uint32_t lo = m->RDLR, hi = m->RDHR;
            uint32_t dlc = m->RDTR & 0xFu;
            f->id = (uint16_t)(rir >> CAN_RIR_STID_SHIFT);
            f->len = (uint8_t)(dlc > 8u ? 8u : dlc);
            f->data[0] = (uint8_t)lo; f->data[1] = (uint8_t)(lo >> 8);
            f->data[2] = (uint8_t)(lo >> 16); f->data[3] = (uint8_t)(lo >> 24);
            f->data[4] = (uint8_t)hi; f->data[5] = (uint8_t)(hi >> 8);
            f->data[6] = (uint8_t)(hi >> 16); f->data[7] = (uint8_t)(hi >> 24);
            p->rx_head = head + 1u;      /* published after the copy */
        } else if ((rir & (CAN_RIR_IDE | CAN_RIR_RTR)) == 0u) {
            wt_stm32_diag.can_rx_overflows++;
        }
        CAN1->RF0R = CAN_RF0R_RFOM0;               /* release the output mailbox */
    }
    if ((CAN1->RF0R & CAN_RF0R_FOVR0) != 0u) {
        wt_stm32_diag.can_rx_overflows++;
        CAN1->RF0R = CAN_RF0R_FOVR0;               /* rc_w1 */
    }
}

static void fill_mailboxes(struct wt_port *p)
{
    uint32_t tsr = CAN1->TSR;
    while (p->tx_tail != p->tx_head && (tsr & CAN_TSR_TME_ALL) != 0u) {
        const uint32_t box = (tsr >> 24) & 3u;     /* CODE: the next empty mailbox */
        const frame_t *f = &p->tx[p->tx_tail & (TX_RING - 1u)];
        stm32_can_tx_mailbox_t *m;
        if (box > 2u) { break; }
        m = &CAN1->TX[box];
        m->TDTR = f->len;
        m->TDLR = (uint32_t)f->data[0] | ((uint32_t)f->data[1] << 8) | ((uint32_t)f->data[2] << 16)
                | ((uint32_t)f->data[3] << 24);
        m->TDHR = (uint32_t)f->data[4] | ((uint32_t)f->data[5] << 8) | ((uint32_t)f->data[6] << 16)
                | ((uint32_t)f->data[7] << 24);
        m->TIR = ((uint32_t)f->id << CAN_TIR_STID_SHIFT) | CAN_TIR_TXRQ;
        p->tx_tail++;
        wt_stm32_diag.can_tx_frames++;
        tsr = CAN1->TSR;
    }
}

void wt_stm32_can_tx_irq(void);
void wt_stm32_can_tx_irq(void)
{
    CAN1->TSR = (1u << 0) | (1u << 8) | (1u << 16);   /* RQCP0..2, rc_w1: acknowledges the interrupt */
    fill_mailboxes(&s_can1);
}

void wt_stm32_can_sce_irq(void);
void wt_stm32_can_sce_irq(void)
{
    if ((CAN1->ESR & CAN_ESR_BOFF) != 0u) {
        wt_stm32_diag.can_bus_off_events++;
        wt_stm32_diag.can_state = WT_CAN_BUS_OFF;   /* ABOM brings it back */
        CAN1->IER &= ~CAN_IER_BOFIE;               /* one count per event: re-armed by the poll */
    }
    CAN1->MSR = CAN_MSR_ERRI;                      /* rc_w1 */
}

static uint32_t le32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/* Kept whether or not the bus takes it: with no bus (or none yet) the
 * ECU's own verdict is still readable over the debug port. */
static void keep_status(const uint8_t *data)
{
    wt_stm32_diag.status_lo = le32(data);
    wt_stm32_diag.status_hi = le32(data + 4);
}

static int can_down(void)
{
    const uint32_t st = wt_stm32_diag.can_state;
    return st == WT_CAN_OFF || st == WT_CAN_INIT_TIMEOUT || st == WT_CAN_BUS_OFF;
}

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    uint32_t head;
    frame_t *f;
    uint8_t i;
    if (port == NULL || len > 8u || id > 0x7FFu || (data == NULL && len > 0u)) {
        wt_stm32_diag.can_tx_dropped++;
        return WT_PORT_ERROR;
    }
    if (id == WHEELTHERM_CAN_STATUS_FRAME_ID && len == 8u) { keep_status(data); }
    if (can_down()) {
        wt_stm32_diag.can_tx_dropped++;
        return WT_PORT_DOWN;
    }
    head = port->tx_head;
    if (head - port->tx_tail >= TX_RING) {
        wt_stm32_diag.can_tx_dropped++;
        return WT_PORT_BUSY;
    }
    f = &port->tx[head & (TX_RING - 1u)];
    f->id = (uint16_t)id;
    f->len = len;
    for (i = 0u; i < len; i++) { f->data[i] = data[i]; }
    port->tx_head = head + 1u;
    /* the mailboxes may all be empty, with no interrupt to come: fill them
     * here, with interrupts masked so that this and the TX interrupt do not
     * both take one frame */
    {
        const uint32_t primask = wt_stm32_irq_save();
        fill_mailboxes(port);
        wt_stm32_irq_restore(primask);
    }
    return WT_PORT_OK;
}

void wt_stm32_can_poll(wt_app_t *app, uint32_t now_ms)
{
    struct wt_port *p = &s_can1;
    while (p->rx_tail != p->rx_head) {
        const frame_t *f = &p->rx[p->rx_tail & (RX_RING - 1u)];
        wt_app_on_frame(app, f->id, f->data, f->len, now_ms);
        p->rx_tail++;
        wt_stm32_diag.can_rx_frames++;
    }
    if (wt_stm32_diag.can_state == WT_CAN_BUS_OFF && (CAN1->ESR & CAN_ESR_BOFF) == 0u) {
        const uint32_t primask = wt_stm32_irq_save();
        wt_stm32_diag.can_state = WT_CAN_ON;       /* recovered (ABOM) */
        CAN1->IER |= CAN_IER_BOFIE;
        wt_stm32_irq_restore(primask);
    }
    if (wt_stm32_diag.can_state == WT_CAN_INIT_TIMEOUT && (uint32_t)(now_ms - p->last_try_ms) >= RETRY_MS) {
        p->last_try_ms = now_ms;
        try_init(p);
    }
    /* contract, point 5: the application hears of each outage once */
    if (can_down() && !p->was_down) { wt_app_note_outage(app); }
    p->was_down = (uint8_t)can_down();
}
