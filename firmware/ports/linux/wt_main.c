/* wheeltherm-ecu: the firmware on Linux, on SocketCAN or on candump text. */
#include <stdio.h>
#include <string.h>

#include "wt_app.h"
#include "wt_linux.h"
#include "wt_port.h"

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    return (port != NULL && port->send != NULL) ? port->send(port, id, data, len) : WT_PORT_ERROR;
}

static const char usage_text[] =
    "usage: wheeltherm-ecu --stdio\n"
    "       wheeltherm-ecu --can IFACE [--sync]\n"
    "\n"
    "Run the wheeltherm firmware (100 Hz brake and tyre thermal model).\n"
    "\n"
    "  --stdio       read candump -L lines from stdin, write the output frames\n"
    "                in the same format on stdout; time comes from the log\n"
    "  --can IFACE   use the SocketCAN interface IFACE (e.g. vcan0), 10 ms timer\n"
    "  --sync        with --can: one tick per Sync frame (ID 080, no data)\n"
    "                instead of the timer, for deterministic replays\n"
    "  -h, --help    show this help\n";

static int usage_error(const char *what, const char *arg)
{
    if (arg != NULL) {
        fprintf(stderr, "wheeltherm-ecu: %s: %s\n", what, arg);
    } else {
        fprintf(stderr, "wheeltherm-ecu: %s\n", what);
    }
    fputs(usage_text, stderr);
    return 2;
}

int main(int argc, char **argv)
{
    int use_stdio = 0;
    int sync = 0;
    const char *ifname = NULL;
    int i;

    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(usage_text, stdout);
            return 0;
        } else if (strcmp(a, "--stdio") == 0) {
            use_stdio = 1;
        } else if (strcmp(a, "--sync") == 0) {
            sync = 1;
        } else if (strcmp(a, "--can") == 0) {
            if (i + 1 >= argc || argv[i + 1][0] == '-') { return usage_error("--can needs an interface name", NULL); }
            ifname = argv[++i];
        } else {
            return usage_error("unknown argument", a);
        }
    }
    if (use_stdio && ifname != NULL) { return usage_error("choose one of --stdio and --can", NULL); }
    if (sync && ifname == NULL) { return usage_error("--sync needs --can (with --stdio the log's timestamps give the time)", NULL); }
    if (!use_stdio && ifname == NULL) { return usage_error("choose a back end: --stdio or --can IFACE", NULL); }

    {
        static wt_app_t app;   /* about 2 KB: static, as on a microcontroller */
        return use_stdio ? wt_stdio_run(&app, &wt_params_default)
                         : wt_socketcan_run(&app, &wt_params_default, ifname, sync);
    }
}
