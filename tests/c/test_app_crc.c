/* wt_crc8_e2e against AUTOSAR E2E profile 2 as cantools computes it. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "wt_crc.h"

#include "wt_port.h"

/* The app's port hook is not used here, but the app is linked in. */
wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

/*
 * Expected values computed once with cantools 45.1.0:
 *   from cantools.autosar.end_to_end import compute_profile2_crc
 *   compute_profile2_crc(bytes.fromhex(PAYLOAD), DATA_ID)
 * Byte 0 of the payload (the CRC field) is not covered.
 */
typedef struct {
    uint8_t len;
    uint8_t data[8];
    uint8_t data_id;
    uint8_t crc;
} vector_t;

static const vector_t vectors[] = {
    { 8, { 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00 }, 0x00, 33 },
    { 8, { 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07 }, 0x10, 224 },
    { 8, { 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF }, 0xFF, 198 },
    { 8, { 0x00, 0x0F, 0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC }, 0x00, 39 },
    { 8, { 0x00, 0x05, 0xA5, 0x5A, 0xC3, 0x3C, 0x81, 0x18 }, 0x04, 173 },
    { 4, { 0x00, 0x31, 0x32, 0x33 }, 0x10, 251 },
    { 2, { 0x00, 0xAB }, 0x7F, 58 },
};

static void test_profile2_vectors(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < sizeof vectors / sizeof vectors[0]; i++) {
        assert_int_equal(wt_crc8_e2e(vectors[i].data, vectors[i].len, vectors[i].data_id), vectors[i].crc);
        if (vectors[i].len == 8u) {   /* the app's form for its 8-byte frames */
            assert_int_equal(wt_crc8_e2e_8(vectors[i].data, vectors[i].data_id), vectors[i].crc);
        }
    }
}

static void test_crc_field_not_covered(void **state)
{
    uint8_t a[8] = { 0x00, 0x05, 0xA5, 0x5A, 0xC3, 0x3C, 0x81, 0x18 };
    uint8_t b[8] = { 0xEE, 0x05, 0xA5, 0x5A, 0xC3, 0x3C, 0x81, 0x18 };
    (void)state;
    assert_int_equal(wt_crc8_e2e(a, 8, 0x04), wt_crc8_e2e(b, 8, 0x04));
    /* but every covered bit and the data id are */
    b[7] ^= 0x01u;
    assert_int_not_equal(wt_crc8_e2e(a, 8, 0x04), wt_crc8_e2e(b, 8, 0x04));
    assert_int_not_equal(wt_crc8_e2e(a, 8, 0x04), wt_crc8_e2e(a, 8, 0x05));
}

/* The definition, bit by bit, to check the table against. */
static uint8_t crc8_bitwise(const uint8_t *bytes, size_t n)
{
    unsigned c = 0xFFu;
    size_t i;
    int bit;
    for (i = 0; i < n; i++) {
        c ^= bytes[i];
        for (bit = 0; bit < 8; bit++) {
            c = (c & 0x80u) ? ((c << 1) ^ 0x2Fu) : (c << 1);
        }
        c &= 0xFFu;
    }
    return (uint8_t)(c ^ 0xFFu);
}

/* Every table entry is reached: byte 1 after the initial 0xFF takes all 256
 * indices, and the data id after each of them. */
static void test_every_table_entry(void **state)
{
    unsigned b, id;
    (void)state;
    for (b = 0; b < 256u; b++) {
        for (id = 0; id < 256u; id += 51u) {
            uint8_t frame[2] = { 0x00, (uint8_t)b };
            uint8_t covered[2] = { (uint8_t)b, (uint8_t)id };
            assert_int_equal(wt_crc8_e2e(frame, 2, (uint8_t)id), crc8_bitwise(covered, 2));
        }
    }
}

/* The 8-byte form, every entry reached the same way (byte 1, then the data
 * id), the other bytes a running pattern. */
static void test_every_table_entry_8(void **state)
{
    unsigned b, id;
    (void)state;
    for (b = 0; b < 256u; b++) {
        for (id = 0; id < 256u; id += 17u) {
            uint8_t frame[8] = { 0xA5, (uint8_t)b, (uint8_t)(b * 7u), (uint8_t)(id + 3u), 0x00, 0xFF,
                                 (uint8_t)(b ^ id), (uint8_t)(b + id) };
            assert_int_equal(wt_crc8_e2e_8(frame, (uint8_t)id), crc8_bitwise((const uint8_t[8]){
                frame[1], frame[2], frame[3], frame[4], frame[5], frame[6], frame[7], (uint8_t)id }, 8));
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_profile2_vectors),
        cmocka_unit_test(test_crc_field_not_covered),
        cmocka_unit_test(test_every_table_entry),
        cmocka_unit_test(test_every_table_entry_8),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
