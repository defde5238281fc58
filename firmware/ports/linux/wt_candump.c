#include "wt_candump.h"

#include <linux/can.h>
#include <string.h>

#define US_PER_S 1000000
#define SECONDS_DIGITS_MAX 12   /* beyond year 30000: a corrupt line, not a time */

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') { return c - '0'; }
    if (c >= 'a' && c <= 'f') { return c - 'a' + 10; }
    if (c >= 'A' && c <= 'F') { return c - 'A' + 10; }
    return -1;
}

static int is_blank(char c) { return c == ' ' || c == '\t'; }

static const char *skip_blanks(const char *p)
{
    while (is_blank(*p)) { p++; }
    return p;
}

/* "(sec.frac)": sec 1..12 digits, frac 1..6 digits. */
static const char *parse_time(const char *p, int64_t *t_us, const char **what)
{
    int64_t sec = 0;
    int64_t frac = 0;
    int n = 0;
    if (*p != '(') { *what = "expected '(' opening the timestamp"; return NULL; }
    p++;
    while (*p >= '0' && *p <= '9') {
        if (++n > SECONDS_DIGITS_MAX) { *what = "timestamp seconds too long"; return NULL; }
        sec = sec * 10 + (*p - '0');
        p++;
    }
    if (n == 0) { *what = "timestamp: expected seconds"; return NULL; }
    if (*p != '.') { *what = "timestamp: expected '.' after the seconds"; return NULL; }
    p++;
    n = 0;
    while (*p >= '0' && *p <= '9') {
        if (++n > 6) { *what = "timestamp: more than 6 fraction digits"; return NULL; }
        frac = frac * 10 + (*p - '0');
        p++;
    }
    if (n == 0) { *what = "timestamp: expected fraction digits"; return NULL; }
    for (; n < 6; n++) { frac *= 10; }
    if (*p != ')') { *what = "timestamp: expected ')'"; return NULL; }
    *t_us = sec * US_PER_S + frac;
    return p + 1;
}

/* Hex pairs up to max bytes; stops at the first character that is not hex. */
static const char *parse_hex_bytes(const char *p, uint8_t *data, uint8_t max, uint8_t *len, const char **what)
{
    uint8_t n = 0u;
    while (hex_value(p[0]) >= 0) {
        int lo = hex_value(p[1]);
        if (lo < 0) { *what = "data: odd number of hex digits"; return NULL; }
        if (n >= max) { *what = "data: too many bytes"; return NULL; }
        data[n++] = (uint8_t)(hex_value(p[0]) * 16 + lo);
        p += 2;
    }
    *len = n;
    return p;
}

int wt_candump_parse(const char *line, wt_candump_frame_t *f, const char **what)
{
    const char *p = skip_blanks(line);
    const char *start;
    size_t n;
    uint32_t id = 0u;
    int digits = 0;

    if (*p == '\r') { p++; }
    if (*p == '\0') { return 0; }
    p = parse_time(p, &f->t_us, what);
    if (p == NULL) { return -1; }
    if (!is_blank(*p)) { *what = "expected a blank after the timestamp"; return -1; }
    p = skip_blanks(p);

    start = p;
    while (*p != '\0' && !is_blank(*p)) { p++; }
    n = (size_t)(p - start);
    if (n == 0u) { *what = "expected an interface name"; return -1; }
    if (n >= WT_CANDUMP_IFNAME_MAX) { *what = "interface name longer than 15 characters"; return -1; }
    memcpy(f->ifname, start, n);
    f->ifname[n] = '\0';
    p = skip_blanks(p);

    while (hex_value(*p) >= 0) {
        if (++digits > 8) { *what = "identifier: more than 8 hex digits"; return -1; }
        id = (id << 4) | (uint32_t)hex_value(*p);
        p++;
    }
    if (*p != '#') { *what = (digits == 0) ? "expected a hex identifier" : "identifier: expected '#'"; return -1; }
    p++;
    if (digits == 3) {
        if (id > CAN_SFF_MASK) { *what = "identifier: standard identifier above 7FF"; return -1; }
    } else if (digits == 8) {
        /* candump writes the flag bits of extended and error frames into the 8 digits */
        id |= CAN_EFF_FLAG;
    } else {
        *what = "identifier: expected 3 (standard) or 8 (extended) hex digits";
        return -1;
    }
    f->id = id;

    if ((id & CAN_ERR_FLAG) != 0u) {
        f->kind = WT_FRAME_ERROR;
    } else if (*p == 'R') {
        f->kind = WT_FRAME_REMOTE;
        p++;
        if (hex_value(*p) >= 0) { p++; }
        f->len = 0u;
    } else if (*p == '#') {
        f->kind = WT_FRAME_FD;
        p++;
        if (hex_value(*p) < 0) { *what = "CAN FD: expected a flags digit after '##'"; return -1; }
        p++;
    } else {
        f->kind = WT_FRAME_DATA;
    }
    if (f->kind != WT_FRAME_REMOTE) {
        uint8_t max = (f->kind == WT_FRAME_FD) ? (uint8_t)WT_CANDUMP_DATA_MAX : (uint8_t)CAN_MAX_DLEN;
        p = parse_hex_bytes(p, f->data, max, &f->len, what);
        if (p == NULL) { return -1; }
        if (f->kind == WT_FRAME_DATA && *p == '_') {
            if (f->len != CAN_MAX_DLEN || hex_value(p[1]) < 9) {
                *what = "data: a _<dlc> suffix needs 8 bytes and a dlc of 9 to F";
                return -1;
            }
            p += 2;
        }
    }
    if (is_blank(*p)) {
        p = skip_blanks(p);
        /* candump -x and python-can write the direction: R received, T sent */
        if ((*p == 'R' || *p == 'T') && (p[1] == '\0' || p[1] == '\r' || is_blank(p[1]))) { p = skip_blanks(p + 1); }
    }
    if (*p == '\r') { p++; }
    if (*p != '\0') { *what = "unexpected characters after the data"; return -1; }
    return 1;
}

int wt_candump_format(char *buf, size_t size, int64_t t_us, const char *ifname,
                      uint32_t id, const uint8_t *data, uint8_t len)
{
    static const char hex[] = "0123456789ABCDEF";
    char digits[24];
    size_t nd = 0u;
    size_t pos = 0u;
    size_t ifl = strlen(ifname);
    int64_t sec = t_us / US_PER_S;
    int64_t usec = t_us % US_PER_S;
    uint8_t i;
    int k;

    /* "(" sec "." 6 ")" " " ifname " " 3 "#" 2*len "\n" */
    do {
        digits[nd++] = (char)('0' + (int)(sec % 10));
        sec /= 10;
    } while (sec > 0 && nd < sizeof digits);
    if (size < nd + ifl + 2u * len + 16u) { return -1; }
    buf[pos++] = '(';
    while (nd > 0u) { buf[pos++] = digits[--nd]; }
    buf[pos++] = '.';
    for (k = 5; k >= 0; k--) {
        buf[pos + (size_t)k] = (char)('0' + (int)(usec % 10));
        usec /= 10;
    }
    pos += 6u;
    buf[pos++] = ')';
    buf[pos++] = ' ';
    memcpy(buf + pos, ifname, ifl);
    pos += ifl;
    buf[pos++] = ' ';
    buf[pos++] = hex[(id >> 8) & 0x7u];
    buf[pos++] = hex[(id >> 4) & 0xFu];
    buf[pos++] = hex[id & 0xFu];
    buf[pos++] = '#';
    for (i = 0u; i < len; i++) {
        buf[pos++] = hex[data[i] >> 4];
        buf[pos++] = hex[data[i] & 0xFu];
    }
    buf[pos++] = '\n';
    return (int)pos;
}
