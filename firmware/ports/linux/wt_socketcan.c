/* The SocketCAN back end: raw CAN socket, 10 ms timerfd or Sync frames.
 *
 * Faults of the bus are ridden through, never fatal once running:
 *   - interface down (ENETDOWN on the socket, POLLERR): counted as an
 *     outage, ticks go on (sends fail and are counted), frames resume when
 *     it is up again;
 *   - bus-off / controller restart (error frames CAN_ERR_BUSOFF,
 *     CAN_ERR_RESTARTED): counted as an outage, as above;
 *   - interface gone (ENODEV, POLLHUP/POLLNVAL): the socket is closed and
 *     reopened once a second until the interface is back.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "wt_app.h"
#include "wt_can_scale.h"
#include "wt_linux.h"
#include "wt_params.h"

#define NS_PER_MS 1000000L
/* ENOBUFS: the interface queue is full.  Wait for it a little, but never
 * long enough to make the 10 ms task late by itself. */
#define SEND_RETRIES 5
#define SEND_RETRY_NS 200000L
#define REOPEN_EVERY_MS 1000u
#define RX_BURST_MAX 4096       /* frames read per drain: a flood cannot starve the tick */

typedef struct {
    struct wt_port base;
    const char *ifname;
    int sock;
    int down;                   /* an outage is in progress */
    unsigned long outages;
    unsigned long dropped;
} can_port_t;

static uint32_t monotonic_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    /* wraps every 49 days: the application only uses differences */
    return (uint32_t)((uint64_t)ts.tv_sec * 1000u + (uint64_t)(ts.tv_nsec / NS_PER_MS));
}

static void outage(wt_app_t *app, can_port_t *cp, const char *why)
{
    if (!cp->down) {
        cp->down = 1;
        cp->outages++;
        wt_app_note_outage(app);
        fprintf(stderr, "wheeltherm-ecu: --can %s: %s; running on, waiting for the bus\n", cp->ifname, why);
    }
}

static void resumed(can_port_t *cp)
{
    if (cp->down) {
        cp->down = 0;
        fprintf(stderr, "wheeltherm-ecu: --can %s: bus back, resumed\n", cp->ifname);
    }
}

static wt_port_rc_t can_send(struct wt_port *self, uint32_t id, const uint8_t *data, uint8_t len)
{
    can_port_t *cp = (can_port_t *)(void *)self;
    struct can_frame fr;
    int attempt;
    if (cp->sock < 0 || len > CAN_MAX_DLEN) { cp->dropped++; return cp->sock < 0 ? WT_PORT_DOWN : WT_PORT_ERROR; }
    memset(&fr, 0, sizeof fr);
    fr.can_id = id & CAN_SFF_MASK;
    fr.len = len;
    memcpy(fr.data, data, len);
    for (attempt = 0; attempt <= SEND_RETRIES; attempt++) {
        ssize_t w = write(cp->sock, &fr, sizeof fr);
        if (w == (ssize_t)sizeof fr) { resumed(cp); return WT_PORT_OK; }
        if (w < 0 && errno == EINTR) { continue; }
        if (w < 0 && errno == ENOBUFS && attempt < SEND_RETRIES) {
            const struct timespec pause = { 0, SEND_RETRY_NS };
            nanosleep(&pause, NULL);
            continue;
        }
        break;
    }
    cp->dropped++;
    if (errno == ENOBUFS || errno == EAGAIN) { return WT_PORT_BUSY; }
    if (errno == ENETDOWN || errno == ENODEV || errno == ENXIO) { return WT_PORT_DOWN; }
    return WT_PORT_ERROR;
}

/* Open and bind; quiet when retrying after the interface disappeared. */
static int open_socket(can_port_t *cp, int verbose)
{
    struct ifreq ifr;
    struct sockaddr_can addr;
    const can_err_mask_t errors = CAN_ERR_BUSOFF | CAN_ERR_RESTARTED;
    const char *ifname = cp->ifname;
    int s;

    if (strlen(ifname) >= IFNAMSIZ) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: interface name longer than %d characters\n", ifname, IFNAMSIZ - 1);
        return -1;
    }
    s = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (s < 0) {
        if (verbose) {
            fprintf(stderr, "wheeltherm-ecu: --can %s: CAN socket: %s (is CAN in this kernel? modprobe can can_raw)\n",
                    ifname, strerror(errno));
        }
        return -1;
    }
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, ifname, strlen(ifname));
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        if (verbose) { fprintf(stderr, "wheeltherm-ecu: --can %s: no such interface: %s\n", ifname, strerror(errno)); }
        close(s);
        return -1;
    }
    (void)setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors);
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
        if (verbose) { fprintf(stderr, "wheeltherm-ecu: --can %s: bind: %s\n", ifname, strerror(errno)); }
        close(s);
        return -1;
    }
    cp->sock = s;
    return 0;
}

static void close_socket(can_port_t *cp)
{
    if (cp->sock >= 0) { close(cp->sock); }
    cp->sock = -1;
}

static int open_timer(void)
{
    const struct itimerspec period = { { 0, WT_DT_MS * NS_PER_MS }, { 0, WT_DT_MS * NS_PER_MS } };
    int fd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
    if (fd < 0 || timerfd_settime(fd, 0, &period, NULL) < 0) {
        fprintf(stderr, "wheeltherm-ecu: timerfd: %s\n", strerror(errno));
        return -1;
    }
    return fd;
}

static int open_signals(void)
{
    sigset_t set;
    int fd;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    if (sigprocmask(SIG_BLOCK, &set, NULL) < 0 || (fd = signalfd(-1, &set, SFD_CLOEXEC)) < 0) {
        fprintf(stderr, "wheeltherm-ecu: signalfd: %s\n", strerror(errno));
        return -1;
    }
    return fd;
}

/* The socket reported an error: read and clear it, then decide. */
static void socket_error(wt_app_t *app, can_port_t *cp)
{
    int err = 0;
    socklen_t n = sizeof err;
    if (getsockopt(cp->sock, SOL_SOCKET, SO_ERROR, &err, &n) < 0) { err = errno; }
    if (err == ENODEV || err == EBADF) {
        outage(app, cp, "interface gone");
        close_socket(cp);
    } else if (err != 0) {
        outage(app, cp, strerror(err));
    }
}

typedef struct {
    int sync;
    uint32_t ticks;             /* Sync ticks run */
    uint32_t last_tick_ms;
} tick_clock_t;

static void on_error_frame(wt_app_t *app, can_port_t *cp, const struct can_frame *fr)
{
    if ((fr->can_id & CAN_ERR_BUSOFF) != 0u) { outage(app, cp, "bus-off"); }
    if ((fr->can_id & CAN_ERR_RESTARTED) != 0u) { resumed(cp); }
}

/* Hand every queued frame to the application (a Sync runs its tick in
 * order).  Returns after the queue is empty or after a burst. */
static void drain(wt_app_t *app, can_port_t *cp, tick_clock_t *clk)
{
    int n;
    for (n = 0; n < RX_BURST_MAX && cp->sock >= 0; n++) {
        struct can_frame fr;
        ssize_t r = read(cp->sock, &fr, sizeof fr);
        if (r < 0) {
            if (errno == EINTR) { continue; }
            if (errno == EAGAIN) { return; }
            if (errno == ENODEV) {
                outage(app, cp, "interface gone");
                close_socket(cp);
            } else {
                outage(app, cp, strerror(errno));
            }
            return;
        }
        if (r != (ssize_t)sizeof fr) { continue; }   /* not a classic frame */
        if ((fr.can_id & CAN_ERR_FLAG) != 0u) { on_error_frame(app, cp, &fr); continue; }
        if ((fr.can_id & CAN_RTR_FLAG) != 0u) { continue; }
        resumed(cp);
        if (clk->sync && fr.can_id == WT_CAN_SYNC_FRAME_ID && fr.len == 0u) {
            /* deterministic time: tick k at 10 ms * k, frames stamped with the tick before them */
            clk->last_tick_ms = clk->ticks * WT_DT_MS;
            wt_app_tick(app, clk->last_tick_ms);
            clk->ticks++;
            /* the tick is done: its output frames (none, one or two on their
             * cycle times) are out; the bus master waits for this, not for a
             * Status (DBC SyncAck) */
            {
                static const uint8_t no_data[1] = { 0u };
                (void)can_send(&cp->base, WT_CAN_SYNCACK_FRAME_ID, no_data, 0u);
            }
        } else {
            uint32_t id = fr.can_id & CAN_EFF_MASK;
            if ((fr.can_id & CAN_EFF_FLAG) != 0u) { id |= WT_PORT_ID_EXTENDED; }
            wt_app_on_frame(app, id, fr.data, fr.len, clk->sync ? clk->last_tick_ms : monotonic_ms());
        }
    }
}

int wt_socketcan_run(wt_app_t *app, const wt_params_t *params, const char *ifname, int sync)
{
    static can_port_t cp;
    struct pollfd pfd[3];
    tick_clock_t clk = { sync, 0u, 0u };
    int sig_fd;
    int timer_fd = -1;
    uint32_t last_reopen_ms = 0u;

    cp.base.send = can_send;
    cp.ifname = ifname;
    cp.sock = -1;
    if (open_socket(&cp, 1) < 0) { return 1; }
    if ((sig_fd = open_signals()) < 0) { return 1; }
    if (!sync && (timer_fd = open_timer()) < 0) { return 1; }
    wt_app_init(app, params, &cp.base);

    for (;;) {
        const nfds_t nfds = 3u;
        pfd[0].fd = sig_fd;
        pfd[0].events = POLLIN;
        pfd[1].fd = timer_fd;       /* -1 with --sync: poll ignores it */
        pfd[1].events = POLLIN;
        pfd[2].fd = cp.sock;        /* -1 while the interface is gone */
        pfd[2].events = POLLIN;
        pfd[2].revents = 0;
        if (poll(pfd, nfds, (sync && cp.sock < 0) ? (int)REOPEN_EVERY_MS : -1) < 0) {
            if (errno == EINTR) { continue; }
            fprintf(stderr, "wheeltherm-ecu: poll: %s\n", strerror(errno));
            return 1;
        }
        if (pfd[0].revents & POLLIN) { break; }
        if (cp.sock >= 0 && (pfd[2].revents & (POLLHUP | POLLNVAL))) {
            outage(app, &cp, "socket closed");
            close_socket(&cp);
        }
        if (cp.sock >= 0 && (pfd[2].revents & POLLERR)) { socket_error(app, &cp); }
        /* drain before the tick: an input is never stale while its frame waits */
        if (cp.sock >= 0 && (pfd[2].revents & POLLIN)) { drain(app, &cp, &clk); }
        if (!sync && (pfd[1].revents & POLLIN)) {
            uint64_t expirations = 0u;
            if (read(timer_fd, &expirations, sizeof expirations) == (ssize_t)sizeof expirations) {
                if (cp.sock >= 0) { drain(app, &cp, &clk); }
                /* late or not, one call: the app integrates the time that passed */
                wt_app_tick(app, monotonic_ms());
            }
        }
        if (cp.sock < 0 && (uint32_t)(monotonic_ms() - last_reopen_ms) >= REOPEN_EVERY_MS) {
            last_reopen_ms = monotonic_ms();
            if (open_socket(&cp, 0) == 0) {
                fprintf(stderr, "wheeltherm-ecu: --can %s: interface back, socket reopened\n", ifname);
            }
        }
    }
    if (cp.outages > 0u || cp.dropped > 0u) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: %lu outage%s, %lu output frames dropped, %lu ticks late\n",
                ifname, cp.outages, cp.outages == 1u ? "" : "s", cp.dropped,
                (unsigned long)(app->count.overrun_ticks + app->count.lost_ticks));
    }
    close_socket(&cp);
    return 0;
}
