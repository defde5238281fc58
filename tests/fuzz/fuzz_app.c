/*
 * fuzz_app.c - libFuzzer harness over the application's whole input path.
 *
 * The input is a script of events for one wt_app_t:
 *   op % 4 != 3  a frame: selector byte (an input message id, or any 11/29-bit
 *                id), length byte (0..8, sometimes the message's own), data
 *   op % 4 == 3  a tick after 0..255 ms (0 ms: a repeated call; 255: a stall)
 * After every tick every frame the app sent is checked: length, CRC, alive
 * counter (+1 per message, mod 16), every signal inside its DBC range (the
 * generated *_is_in_range), Status values inside their VAL_ tables and the
 * Status rules (RUNNING only with every required input OK or CLAMPED and no
 * flag; one PredA and PredB per started corner), and the model state finite
 * and inside the physical bounds.  Any violation traps (a crash for
 * libFuzzer); ASan and UBSan catch the rest.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "wheeltherm_can.h"
#include "wt_app.h"
#include "wt_crc.h"

#define MAX_SENT 16
typedef struct {
    uint32_t id;
    uint8_t len;
    uint8_t data[8];
} sent_t;

struct wt_port {
    sent_t sent[MAX_SENT];
    int n;
    uint8_t refuse;     /* the port refuses every frame (bus-off) */
};

#define CHECK(cond) do { if (!(cond)) { __builtin_trap(); } } while (0)

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    CHECK(port->n < MAX_SENT);
    CHECK(len <= 8u);
    port->sent[port->n].id = id;
    port->sent[port->n].len = len;
    memcpy(port->sent[port->n].data, data, len);
    port->n++;
    return port->refuse ? WT_PORT_DOWN : WT_PORT_OK;
}

static const uint32_t s_input_ids[] = {
    WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID, WHEELTHERM_CAN_IMU_FRAME_ID,
    WHEELTHERM_CAN_DRIVER_FRAME_ID, WHEELTHERM_CAN_TPMS_FL_FRAME_ID, WHEELTHERM_CAN_TPMS_FR_FRAME_ID,
    WHEELTHERM_CAN_TPMS_RL_FRAME_ID, WHEELTHERM_CAN_TPMS_RR_FRAME_ID, WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID,
    WHEELTHERM_CAN_BLANKING_FRAME_ID,
};
static const uint8_t s_input_len[] = {
    WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH, WHEELTHERM_CAN_BRAKE_PRESSURE_LENGTH, WHEELTHERM_CAN_IMU_LENGTH,
    WHEELTHERM_CAN_DRIVER_LENGTH, WHEELTHERM_CAN_TPMS_FL_LENGTH, WHEELTHERM_CAN_TPMS_FR_LENGTH,
    WHEELTHERM_CAN_TPMS_RL_LENGTH, WHEELTHERM_CAN_TPMS_RR_LENGTH, WHEELTHERM_CAN_ENVIRONMENT_LENGTH,
    WHEELTHERM_CAN_BLANKING_LENGTH,
};
#define N_INPUTS (sizeof s_input_ids / sizeof s_input_ids[0])

static wt_app_t s_app;
static struct wt_port s_port;
static uint8_t s_alive[0x800];
static uint8_t s_alive_seen[0x800];

static void check_alive(uint32_t id, uint8_t counter)
{
    if (s_alive_seen[id]) { CHECK(counter == (uint8_t)((s_alive[id] + 1u) % 16u)); }
    s_alive[id] = counter;
    s_alive_seen[id] = 1u;
}

#define CHECK_PRED(cl, CU)                                                                     \
    static void check_pred_##cl(const sent_t *f)                                               \
    {                                                                                          \
        struct wheeltherm_can_pred_a##cl##_t a;                                                \
        struct wheeltherm_can_pred_b##cl##_t b;                                                \
        if (f->id == WHEELTHERM_CAN_PRED_A##CU##_FRAME_ID) {                                   \
            CHECK(f->len == WHEELTHERM_CAN_PRED_A##CU##_LENGTH);                               \
            CHECK(wheeltherm_can_pred_a##cl##_unpack(&a, f->data, f->len) == 0);               \
            check_alive(f->id, a.alive_counter);                                               \
            CHECK(wheeltherm_can_pred_a##cl##_t_liner_pred_##cl##_is_in_range(a.t_liner_pred_##cl)); \
            CHECK(wheeltherm_can_pred_a##cl##_p_tyre_pred_##cl##_is_in_range(a.p_tyre_pred_##cl));   \
            CHECK(wheeltherm_can_pred_a##cl##_t_gas_pred_##cl##_is_in_range(a.t_gas_pred_##cl));     \
        } else if (f->id == WHEELTHERM_CAN_PRED_B##CU##_FRAME_ID) {                            \
            CHECK(f->len == WHEELTHERM_CAN_PRED_B##CU##_LENGTH);                               \
            CHECK(wheeltherm_can_pred_b##cl##_unpack(&b, f->data, f->len) == 0);               \
            check_alive(f->id, b.alive_counter);                                               \
            CHECK(wheeltherm_can_pred_b##cl##_t_disc_pred_##cl##_is_in_range(b.t_disc_pred_##cl));   \
            CHECK(wheeltherm_can_pred_b##cl##_t_rim_pred_##cl##_is_in_range(b.t_rim_pred_##cl));     \
            CHECK(wheeltherm_can_pred_b##cl##_t_bulk_pred_##cl##_is_in_range(b.t_bulk_pred_##cl));   \
            CHECK(wheeltherm_can_pred_b##cl##_t_surf_pred_##cl##_is_in_range(b.t_surf_pred_##cl));   \
        }                                                                                      \
    }
CHECK_PRED(fl, FL)
CHECK_PRED(fr, FR)
CHECK_PRED(rl, RL)
CHECK_PRED(rr, RR)

static int usable(uint8_t st) { return st == 0u || st == 2u; }   /* OK, CLAMPED */

static void check_status(const sent_t *f, int started)
{
    struct wheeltherm_can_status_t s;
    uint8_t st[WT_IN_COUNT];
    int i;
    CHECK(f->len == WHEELTHERM_CAN_STATUS_LENGTH);
    CHECK(wheeltherm_can_status_unpack(&s, f->data, f->len) == 0);
    check_alive(f->id, s.alive_counter);
    st[0] = s.st_wheel_fl; st[1] = s.st_wheel_fr; st[2] = s.st_wheel_rl; st[3] = s.st_wheel_rr;
    st[4] = s.st_brake_f; st[5] = s.st_brake_r; st[6] = s.st_imu; st[7] = s.st_throttle;
    st[8] = s.st_tpms_fl; st[9] = s.st_tpms_fr; st[10] = s.st_tpms_rl; st[11] = s.st_tpms_rr;
    st[12] = s.st_env; st[13] = s.st_blanking;
    for (i = 0; i < WT_IN_COUNT; i++) { CHECK(st[i] <= 3u); }
    CHECK(s.model_state <= 2u);
    CHECK(wheeltherm_can_status_tx_fail_count_is_in_range(s.tx_fail_count));
    CHECK(s.implausible <= 1u && s.bounded <= 1u);
    CHECK((s.model_state == 0u) == (started != 0xF));
    if (s.model_state == 1u) {   /* RUNNING */
        static const int required[] = { 0, 1, 2, 3, 4, 5, 8, 9, 10, 11 };
        for (i = 0; i < (int)(sizeof required / sizeof required[0]); i++) { CHECK(usable(st[required[i]])); }
        CHECK(s.implausible == 0u && s.bounded == 0u);
    }
    CHECK(s.overrun_count == (uint8_t)(s_app.count.overrun_ticks + s_app.count.lost_ticks));
    CHECK(s.clamp_count == (uint8_t)s_app.count.clamps);
}

static void check_states(void)
{
    const wt_tk_t lo = wt_tk_from_x(WT_X_RATIO(WT_APP_T_MIN_CK + 27315, 100));
    const wt_tk_t hi = wt_tk_from_x(WT_X_RATIO(WT_APP_T_DISC_MAX_CK + 27315, 100));
    int c, n;
    for (c = 0; c < WT_CORNERS; c++) {
        if (!s_app.model.corner[c].started) { continue; }
        for (n = 0; n < WT_NODES; n++) {
            CHECK(s_app.model.corner[c].t_node[n] >= lo && s_app.model.corner[c].t_node[n] <= hi);
        }
    }
}

static void check_tick(void)
{
    int started = 0;
    int preds = 0;
    int i;
    for (i = 0; i < WT_CORNERS; i++) {
        if (s_app.model.corner[i].started) { started |= 1 << i; }
    }
    /* the frames of the tick: those its schedule made due (wt_app.h: bit 0
     * Status, 1..4 PredB FL..RR, 5..8 PredA FL..RR), of the started corners,
     * each once, at most WT_APP_FRAMES_PER_TICK (a late call) */
    {
        const uint32_t due = s_app.sent_due;
        int want = (int)(due & 1u);
        for (i = 0; i < WT_CORNERS; i++) {
            if ((started >> i) & 1) { want += (int)((due >> (1 + i)) & 1u) + (int)((due >> (5 + i)) & 1u); }
        }
        CHECK(s_port.n == want);
        CHECK(s_port.n <= (int)WT_APP_FRAMES_PER_TICK);
        CHECK(due < (1u << WT_APP_OUTPUTS));
    }
    for (i = 0; i < s_port.n; i++) {
        const sent_t *f = &s_port.sent[i];
        CHECK(f->len >= 2u);
        CHECK(f->data[0] == wt_crc8_e2e(f->data, f->len, (uint8_t)(f->id & 0xFFu)));
        if (f->id == WHEELTHERM_CAN_STATUS_FRAME_ID) {
            CHECK(i == s_port.n - 1);
            check_status(f, started);
        } else {
            preds++;
            check_pred_fl(f);
            check_pred_fr(f);
            check_pred_rl(f);
            check_pred_rr(f);
        }
    }
    CHECK(preds == s_port.n - (int)(s_app.sent_due & 1u));
    check_states();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t p = 0u;
    uint32_t now_ms = 0u;
    wt_app_init(&s_app, &wt_params_default, &s_port);
    s_port.n = 0;
    s_port.refuse = 0u;
    memset(s_alive_seen, 0, sizeof s_alive_seen);
    while (p < size) {
        const uint8_t op = data[p++];
        if ((op & 3u) == 3u) {
            now_ms += (p < size) ? data[p++] : 10u;
            s_port.n = 0;
            s_port.refuse = (uint8_t)((op & 0x80u) != 0u && (op & 0x40u) != 0u);
            wt_app_tick(&s_app, now_ms);
            check_tick();
        } else {
            uint8_t buf[8] = { 0 };
            uint32_t id;
            uint8_t len, sel;
            if (p + 2u > size) { break; }
            sel = data[p++];
            len = data[p++];
            if (sel < 0xF0u) {
                id = s_input_ids[sel % N_INPUTS];
                len = (len & 0x80u) ? (uint8_t)(len % 9u) : s_input_len[sel % N_INPUTS];
            } else {
                id = ((uint32_t)len << 3) | (sel & 7u);    /* any standard id */
                if (sel & 8u) { id |= WT_PORT_ID_EXTENDED; }
                len = (uint8_t)(sel % 9u);
            }
            if (p + len > size) { len = (uint8_t)(size - p); }
            memcpy(buf, data + p, len);
            p += len;
            wt_app_on_frame(&s_app, id, buf, len, now_ms);
        }
    }
    return 0;
}
