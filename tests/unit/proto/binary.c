/*
 * Tests proto/binary.c: the header is laid out byte for byte as PROTOCOL.md says, frames and
 * IMU chunks survive encode -> decode bit for bit (any finite float), and every malformed
 * message (short, wrong magic, version, kind, dims, lengths that disagree, huge counts,
 * non-finite values) is refused with its code and no allocation left behind.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "testutil.h"

static uint32_t rs = 12345;
static uint32_t rnd(void) {
    rs ^= rs << 13, rs ^= rs >> 17, rs ^= rs << 5;
    return rs;
}
static float rnd_finite(void) {
    for (;;) {
        uint32_t u = rnd();
        float f;
        memcpy(&f, &u, 4);
        if (isfinite(f)) return f;
    }
}

static uint32_t le32(const uint8_t *p) {
    return (uint32_t) p[0] | (uint32_t) p[1] << 8 | (uint32_t) p[2] << 16 | (uint32_t) p[3] << 24;
}

static void test_header_layout(void) {
    float v[2 * 51];
    for (int i = 0; i < 2 * 51; i++) v[i] = (float) i * 0.5f - 3.0f;
    mdc_proto_frames_t f = {.handle = 0x01020304u,
                            .sample = 0x0506,
                            .first = 0x0708090a,
                            .count = 2,
                            .rate = 50.0,
                            .data = v};
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 16);
    int rc = mdc_proto_encode_frames_bin(&b, &f);
    T_CHECK(rc == 0 && b.len == 32 + 2 * 51 * 4, "rc %d len %zu", rc, b.len);
    const uint8_t *p = (const uint8_t *) b.data;
    static const uint8_t want[32] = {'M',  'D',  'C',  'B',  1, 1, 32, 0, /* magic ver kind hdr */
                                     4,    3,    2,    1,                 /* handle */
                                     6,    5,    0xff, 0xff,              /* sample, sensor */
                                     0x0a, 0x09, 0x08, 0x07,              /* first */
                                     2,    0,    0,    0,                 /* count */
                                     17,   0,    3,    0,                 /* dims */
                                     0x00, 0x00, 0x48, 0x42};             /* 50.0f */
    int bad = -1;
    for (int i = 0; i < 32; i++)
        if (p[i] != want[i] && bad < 0) bad = i;
    T_CHECK(bad < 0, "header byte %d is %02x, want %02x", bad, bad >= 0 ? p[bad] : 0,
            bad >= 0 ? want[bad] : 0);
    /* value 0 = -3.0f = 0xc0400000 little-endian */
    T_CHECK(le32(p + 32) == 0xc0400000u, "first value bits %08x", le32(p + 32));
    printf("  header: ");
    for (int i = 0; i < 32; i++) printf("%02x%s", p[i], i % 4 == 3 ? " " : "");
    printf("\n");
    mdc_proto_buf_free(&b);
}

static void test_roundtrip(void) {
    enum { N = 250 };
    static float fr[N * 51], im[N * 9];
    for (int i = 0; i < N * 51; i++) fr[i] = rnd_finite();
    for (int i = 0; i < N * 9; i++) im[i] = rnd_finite();
    fr[0] = -0.0f;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    mdc_proto_frames_t f = {
        .handle = 77, .sample = 3, .first = 1000, .count = N, .rate = 29.97, .data = fr};
    T_CHECK(mdc_proto_encode_frames_bin(&b, &f) == 0, "encode");
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_decode_bin(b.data, b.len, NULL, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_FRAMES, "rc %d: %s", rc, e.msg);
    if (rc == 0) {
        int diff = memcmp(m.frames.data, fr, sizeof fr) != 0;
        printf("  frames: %d x 17 x 3 random-bit floats, %zu bytes, bit-exact: %s\n", N, b.len,
               diff ? "NO" : "yes");
        T_CHECK(!diff, "frames differ");
        T_CHECK(m.frames.handle == 77 && m.frames.sample == 3 && m.frames.first == 1000 &&
                    m.frames.count == N && m.frames.rate == (float) 29.97 && m.frames.id[0] == 0,
                "header fields");
    }
    mdc_proto_smsg_free(&m);
    for (int ch = 6; ch <= 9; ch += 3) {
        mdc_proto_imu_chunk_t c = {.handle = 5,
                                   .sample = 1,
                                   .sensor = 65534,
                                   .first = 3,
                                   .count = N,
                                   .channels = ch,
                                   .rate = 100,
                                   .data = im};
        T_CHECK(mdc_proto_encode_imu_bin(&b, &c) == 0, "encode imu");
        rc = mdc_proto_decode_bin(b.data, b.len, NULL, &m, &e);
        T_CHECK(rc == 0 && m.type == MDC_PROTO_T_IMU && m.imu.channels == ch, "rc %d: %s", rc,
                e.msg);
        if (rc == 0) {
            T_CHECK(memcmp(m.imu.data, im, (size_t) N * ch * 4) == 0, "imu differs");
            T_CHECK(m.imu.sensor == 65534 && m.imu.first == 3 && m.imu.rate == 100, "imu header");
        }
        mdc_proto_smsg_free(&m);
    }
    /* zero rows are allowed (an empty chunk) */
    mdc_proto_frames_t z = {.count = 0, .rate = 50};
    T_CHECK(mdc_proto_encode_frames_bin(&b, &z) == 0 && b.len == 32, "empty");
    rc = mdc_proto_decode_bin(b.data, b.len, NULL, &m, &e);
    T_CHECK(rc == 0 && m.frames.count == 0 && m.frames.data == NULL, "empty decode rc %d", rc);
    mdc_proto_smsg_free(&m);
    /* encoder refusals */
    fr[7] = NAN;
    T_CHECK(mdc_proto_encode_frames_bin(&b, &f) == MDC_PROTO_ENOT_FINITE && b.len == 0, "NaN");
    fr[7] = 0;
    mdc_proto_imu_chunk_t c = {.sensor = 0xffff, .count = 1, .channels = 6, .data = im};
    T_CHECK(mdc_proto_encode_imu_bin(&b, &c) == MDC_PROTO_ERANGE, "sensor 0xffff reserved");
    c.sensor = 0, c.channels = 7;
    T_CHECK(mdc_proto_encode_imu_bin(&b, &c) == MDC_PROTO_ERANGE, "7 channels");
    mdc_proto_buf_free(&b);
}

static void expect_bad(const uint8_t *p, size_t len, int code, const char *has, const char *what) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_decode_bin(p, len, NULL, &m, &e);
    T_CHECK(rc == code, "%s: rc %d (%s), want %s: %s", what, rc, mdc_proto_code_name(rc),
            mdc_proto_code_name(code), e.msg);
    T_CHECK(strstr(e.msg, has) != NULL, "%s: message '%s' lacks '%s'", what, e.msg, has);
    static const mdc_proto_smsg_t zero;
    T_CHECK(memcmp(&m, &zero, sizeof m) == 0, "%s: output not zeroed", what);
    printf("  %-22s %-20s %s\n", what, mdc_proto_code_name(rc), e.msg);
}

static void test_malformed(void) {
    float v[3 * 51] = {0};
    mdc_proto_frames_t f = {.handle = 1, .count = 3, .rate = 50, .data = v};
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    mdc_proto_encode_frames_bin(&b, &f);
    uint8_t good[32 + 3 * 51 * 4 + 8], x[sizeof good];
    size_t n = b.len;
    memcpy(good, b.data, n);
    memset(good + n, 0, 8);
    mdc_proto_buf_free(&b);

    expect_bad(good, 0, MDC_PROTO_EBAD_BINARY, "shorter", "empty");
    expect_bad(good, 20, MDC_PROTO_EBAD_BINARY, "shorter than the 32-byte", "20 bytes");
    memcpy(x, good, n), x[0] = 'X';
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "bad magic", "magic");
    memcpy(x, good, n), x[4] = 2;
    expect_bad(x, n, MDC_PROTO_EVERSION, "version 2", "version");
    memcpy(x, good, n), x[5] = 4; /* kind 3 is rig frames since minor 3 */
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "unknown kind 4", "kind");
    memcpy(x, good, n), x[5] = 3; /* frames' dims as rig frames */
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "expected 1..256 joints x 4", "kind 3 dims");
    memcpy(x, good, n), x[6] = 30;
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "header size 30", "header size");
    memcpy(x, good, n), x[24] = 16;
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "dims 16 x 3", "joints");
    memcpy(x, good, n), x[14] = 0;
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "sensor 65280", "frames sensor");
    memcpy(x, good, n), x[5] = 2;
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "imu with dims 17 x 3", "imu dims");
    expect_bad(good, n - 1, MDC_PROTO_EBAD_BINARY, "header says", "one byte short");
    expect_bad(good, n + 4, MDC_PROTO_EBAD_BINARY, "header says", "4 bytes long");
    memcpy(x, good, n), x[20] = 0xff, x[21] = 0xff, x[22] = 0xff, x[23] = 0x7f;
    expect_bad(x, n, MDC_PROTO_EBAD_BINARY, "header says", "count 2^31-1");
    memcpy(x, good, n), x[23] = 0x80;
    expect_bad(x, n, MDC_PROTO_ERANGE, "beyond 2^31", "count >= 2^31");
    memcpy(x, good, n), x[31] = 0x7f, x[30] = 0xc0; /* rate = NaN */
    expect_bad(x, n, MDC_PROTO_ENOT_FINITE, "rate", "rate NaN");
    memcpy(x, good, n), x[32 + 4 * 100 + 3] = 0x7f, x[32 + 4 * 100 + 2] = 0x80; /* +inf */
    expect_bad(x, n, MDC_PROTO_ENOT_FINITE, "value 100 (row 1)", "payload inf");
    /* a longer header (a later minor version) is skipped */
    memcpy(x, good, 32);
    x[6] = 36;
    memset(x + 32, 0xee, 4);
    memcpy(x + 36, good + 32, n - 32);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_decode_bin(x, n + 4, NULL, &m, &e);
    T_CHECK(rc == 0 && m.frames.count == 3, "36-byte header: rc %d %s", rc, e.msg);
    mdc_proto_smsg_free(&m);
    /* unaligned buffer */
    static uint8_t un[sizeof good + 1];
    memcpy(un + 1, good, n);
    rc = mdc_proto_decode_bin(un + 1, n, NULL, &m, &e);
    T_CHECK(rc == 0 && m.frames.count == 3, "unaligned: rc %d %s", rc, e.msg);
    mdc_proto_smsg_free(&m);
}

int main(void) {
    T_RUN(test_header_layout);
    T_RUN(test_roundtrip);
    T_RUN(test_malformed);
    return T_DONE();
}
