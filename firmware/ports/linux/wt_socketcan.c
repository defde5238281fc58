/* The SocketCAN back end: raw CAN socket, 10 ms timerfd or Sync frames. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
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

static int s_sock = -1;
static unsigned long s_dropped;

static int socketcan_send(uint32_t id, const uint8_t *data, uint8_t len)
{
    struct can_frame fr;
    int attempt;
    memset(&fr, 0, sizeof fr);
    fr.can_id = id & CAN_SFF_MASK;
    fr.len = len;
    memcpy(fr.data, data, len);
    for (attempt = 0; attempt <= SEND_RETRIES; attempt++) {
        ssize_t w = write(s_sock, &fr, sizeof fr);
        if (w == (ssize_t)sizeof fr) { return 0; }
        if (w < 0 && errno == EINTR) { continue; }
        if (w < 0 && errno == ENOBUFS && attempt < SEND_RETRIES) {
            const struct timespec pause = { 0, SEND_RETRY_NS };
            nanosleep(&pause, NULL);
            continue;
        }
        break;
    }
    s_dropped++;
    return -1;
}

static uint32_t monotonic_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    /* wraps every 49 days: the application only uses differences */
    return (uint32_t)((uint64_t)ts.tv_sec * 1000u + (uint64_t)(ts.tv_nsec / NS_PER_MS));
}

static int open_socket(const char *ifname)
{
    struct ifreq ifr;
    struct sockaddr_can addr;
    const can_err_mask_t no_errors = 0u;

    if (strlen(ifname) >= IFNAMSIZ) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: interface name longer than %d characters\n", ifname, IFNAMSIZ - 1);
        return -1;
    }
    s_sock = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s_sock < 0) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: CAN socket: %s (is CAN in this kernel?)\n", ifname, strerror(errno));
        return -1;
    }
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, ifname, strlen(ifname));
    if (ioctl(s_sock, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: no such interface: %s\n", ifname, strerror(errno));
        return -1;
    }
    (void)setsockopt(s_sock, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &no_errors, sizeof no_errors);
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s_sock, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "wheeltherm-ecu: --can %s: bind: %s\n", ifname, strerror(errno));
        return -1;
    }
    return 0;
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

/* Returns 1 for a frame the application may see, 0 for one to drop, -1 on error. */
static int receive(struct can_frame *fr)
{
    ssize_t r = read(s_sock, fr, sizeof *fr);
    if (r < 0) { return (errno == EINTR || errno == EAGAIN) ? 0 : -1; }
    if (r != (ssize_t)sizeof *fr) { return 0; }   /* not a classic frame */
    if ((fr->can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG)) != 0u) { return 0; }
    return 1;
}

int wt_socketcan_run(const char *ifname, int sync)
{
    struct pollfd pfd[3];
    int sig_fd;
    int timer_fd = -1;
    nfds_t nfds = 2u;
    uint32_t ticks = 0u;
    uint32_t last_tick_ms = 0u;

    if (open_socket(ifname) < 0) { return 1; }
    if ((sig_fd = open_signals()) < 0) { return 1; }
    if (!sync && (timer_fd = open_timer()) < 0) { return 1; }
    wt_linux_set_sender(socketcan_send);

    pfd[0].fd = s_sock;
    pfd[0].events = POLLIN;
    pfd[1].fd = sig_fd;
    pfd[1].events = POLLIN;
    if (!sync) {
        pfd[2].fd = timer_fd;
        pfd[2].events = POLLIN;
        nfds = 3u;
    }
    for (;;) {
        if (poll(pfd, nfds, -1) < 0) {
            if (errno == EINTR) { continue; }
            fprintf(stderr, "wheeltherm-ecu: poll: %s\n", strerror(errno));
            return 1;
        }
        if (pfd[1].revents & POLLIN) { break; }
        if (pfd[0].revents & (POLLERR | POLLHUP | POLLNVAL)) {
            fprintf(stderr, "wheeltherm-ecu: --can %s: socket error\n", ifname);
            return 1;
        }
        if (pfd[0].revents & POLLIN) {
            struct can_frame fr;
            int r = receive(&fr);
            if (r < 0) {
                fprintf(stderr, "wheeltherm-ecu: --can %s: read: %s\n", ifname, strerror(errno));
                return 1;
            }
            if (r > 0 && sync && fr.can_id == WT_CAN_SYNC_FRAME_ID && fr.len == 0u) {
                /* deterministic time: tick k at 10 ms * k, frames stamped with the tick before them */
                last_tick_ms = ticks * WT_DT_MS;
                wt_app_tick(last_tick_ms);
                ticks++;
            } else if (r > 0) {
                wt_app_on_frame(fr.can_id, fr.data, fr.len, sync ? last_tick_ms : monotonic_ms());
            }
        }
        if (!sync && (pfd[2].revents & POLLIN)) {
            uint64_t expirations = 0u;
            if (read(timer_fd, &expirations, sizeof expirations) == (ssize_t)sizeof expirations && expirations > 0u) {
                if (expirations > 1u) {
                    wt_app_note_overrun((expirations - 1u > UINT32_MAX) ? UINT32_MAX : (uint32_t)(expirations - 1u));
                }
                wt_app_tick(monotonic_ms());
            }
        }
    }
    if (s_dropped > 0u) {
        fprintf(stderr, "wheeltherm-ecu: %lu output frames dropped (interface queue full)\n", s_dropped);
    }
    close(s_sock);
    return 0;
}
