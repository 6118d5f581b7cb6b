/* Link fuzzer: the whole application (app/ + the law) on a board whose two links are fed
 * from a seeded generator, N frames (default 100,000) over both links:
 *
 *   valid        frames of the protocols (HIL_SENSOR in time order, repeated and older
 *                times, other sensor ids, garbage float values; HIL_GPS, truth; commands,
 *                parameters, mission items, requests with random fields) and frames of any
 *                message id with a random payload and a correct checksum;
 *   garbage      random bytes (start markers included);
 *   truncated    a valid frame cut short;
 *   wrong CRC    a valid frame with one byte changed after the start marker;
 *   foreign      a valid frame from another system than the link's peer.
 *
 * Every bad item is followed by MAVLINK_MAX_PACKET_LEN zero bytes, which end whatever frame
 * the parser believed it was in, and is made again in the rare case where a private parser
 * finds a good frame in it (padding that completes a cut frame, a change the checksum
 * matches by chance), so the accounting is exact: each valid frame must arrive
 * (frames_in), each foreign one be counted (foreign_system) and dropped, each new sensor
 * frame be flown and answered once, each repeated one answered again, each older one not
 * answered. Bytes are handed to the application in random chunks. Exit status 0 when every
 * check holds; the counts go to stdout as one JSON line. Built with
 * -fsanitize=address,undefined by the test (tests/firmware/test_fw_link_fuzz.py).
 *
 *   fw_fuzz [FRAMES [SEED]]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "board.h"
#include "fw_app.h"
#include "fw_mav.h"

#define PEER_HIL 1 /* the plant: system 1, component 200 */
#define PEER_GROUND 245
#define PAD MAVLINK_MAX_PACKET_LEN

enum { K_VALID, K_GARBAGE, K_TRUNCATED, K_BAD_CRC, K_FOREIGN, K_N };

typedef struct {
    uint8_t buf[4096];
    size_t len, off;
    unsigned long sent[K_N];
} feed;

static feed feeds[2];
static uint64_t now_us;
static uint64_t rng_state;
static unsigned long actuators_out;
static unsigned long sensor_new, sensor_dup, sensor_stale, sensor_other_id;
static uint64_t sensor_t;

static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 16);
}

static uint32_t below(uint32_t n) { return n ? rnd() % n : 0; }

static float rnd_float(void)
{
    switch (below(8)) {
    case 0: return NAN;
    case 1: return below(2) ? INFINITY : -INFINITY;
    case 2: return (float)(int32_t)rnd() * 1e10f;
    case 3: return 0.0f;
    default: return ((float)below(20001) - 10000.0f) * 1e-3f;
    }
}

/* --- the board --------------------------------------------------------------------- */
int board_init(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    return 0;
}

size_t board_read(board_link link, uint8_t *buf, size_t cap)
{
    feed *f = &feeds[link];
    size_t left = f->len - f->off;
    if (left == 0)
        return 0;
    size_t n = 1 + below((uint32_t)cap);
    if (n > left)
        n = left;
    memcpy(buf, f->buf + f->off, n);
    f->off += n;
    return n;
}

size_t board_write(board_link link, const uint8_t *buf, size_t len)
{
    /* MAVLink 2 header: msgid in bytes 7..9 */
    if (link == BOARD_LINK_HIL && len > 9 && buf[0] == MAVLINK_STX &&
        (buf[7] | buf[8] << 8 | buf[9] << 16) == MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS)
        actuators_out++;
    return len;
}

uint64_t board_micros(void) { return now_us; }
void board_idle(uint32_t max_us) { (void)max_us; }
void board_tick_begin(void) {}
void board_tick_end(void) {}

/* --- frames ------------------------------------------------------------------------ */
static size_t frame(const mavlink_message_t *m, uint8_t *out) { return mavlink_msg_to_send_buffer(out, m); }

/* A message of id msgid with a random payload, finalized with its own CRC extra. */
static int random_message(uint32_t msgid, uint8_t sys, uint8_t comp, mavlink_message_t *m)
{
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(msgid);
    if (!e)
        return 0;
    mavlink_status_t st;
    memset(&st, 0, sizeof st);
    memset(m, 0, sizeof *m);
    uint8_t len = (uint8_t)(e->min_msg_len + below((uint32_t)(e->max_msg_len - e->min_msg_len) + 1u));
    uint8_t *p = (uint8_t *)_MAV_PAYLOAD_NON_CONST(m);
    for (uint8_t i = 0; i < len; i++)
        p[i] = (uint8_t)rnd();
    m->msgid = msgid & 0xFFFFFFu;
    mavlink_finalize_message_buffer(m, sys, comp, &st, e->min_msg_len, len, e->crc_extra);
    return 1;
}

static void hil_sensor(mavlink_message_t *m, uint8_t sys)
{
    uint64_t t;
    uint8_t id = 0;
    uint32_t r = below(20);
    if (r == 0 && sensor_t > 0) {
        t = sensor_t;
        sensor_dup++;
    } else if (r == 1 && sensor_t > 5000) {
        t = sensor_t - 1000u * (1u + below(5));
        sensor_stale++;
    } else if (r == 2) {
        t = sensor_t + 1000u;
        id = (uint8_t)(1 + below(3));
        sensor_other_id++;
    } else {
        sensor_t += 1000u;
        t = sensor_t;
        sensor_new++;
    }
    int garbage = below(10) == 0;
    float v[13];
    for (int i = 0; i < 13; i++)
        v[i] = garbage ? rnd_float() : 0.0f;
    if (!garbage) {
        v[2] = -9.80665f; /* level, at rest */
        v[6] = 0.2f;      /* mag north */
        v[9] = 955.0f;    /* hPa */
    }
    mavlink_msg_hil_sensor_pack(sys, 200, m, t, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7],
                                v[8], v[9], v[10], v[11], v[12], 0x1FFFu, id);
}

/* A valid frame for the HIL link from sys; 1 if it is a sensor frame (its counts kept). */
static void hil_valid(mavlink_message_t *m, uint8_t sys, int count)
{
    uint32_t r = below(10);
    if (r < 6) {
        uint64_t t0 = sensor_t;
        unsigned long n0 = sensor_new, d0 = sensor_dup, s0 = sensor_stale, o0 = sensor_other_id;
        hil_sensor(m, sys);
        if (!count) { /* a frame that will not arrive as itself: undo its bookkeeping */
            sensor_t = t0;
            sensor_new = n0;
            sensor_dup = d0;
            sensor_stale = s0;
            sensor_other_id = o0;
        }
        return;
    }
    if (r == 6) {
        mavlink_msg_hil_gps_pack(sys, 200, m, sensor_t, 3, 473977420, 85455940, 489500, 30, 40,
                                 0, (int16_t)rnd(), (int16_t)rnd(), (int16_t)rnd(), 65535, 10,
                                 0, 0);
        return;
    }
    uint32_t id;
    do { /* any message but HIL_SENSOR, whose random times would end the sequence */
        id = below(400);
    } while (id == MAVLINK_MSG_ID_HIL_SENSOR || !mavlink_get_msg_entry(id));
    random_message(id, sys, 200, m);
}

static const char *const NAMES[] = {"ATT_KQ", "ATT_W0", "ADAPTIVE", "MRAC_KE", "EST_KP",
                                    "NO_SUCH_PARAM", "att_kw", "HGT_KP", "MRAC_PCH",
                                    "ATT_HYST_DLT_XYZ"};

static void ground_valid(mavlink_message_t *m, uint8_t sys)
{
    const uint8_t comp = 190;
    float p[7];
    for (int i = 0; i < 7; i++)
        p[i] = below(3) ? (float)below(5) : rnd_float();
    switch (below(12)) {
    case 0: {
        static const uint16_t cmds[] = {400, 400, 176, 300, 224, 31012, 510, 511, 512, 520, 1, 31013};
        mavlink_msg_command_long_pack(sys, comp, m, 1, 1, cmds[below(12)], (uint8_t)below(3),
                                      p[0], p[1], p[2], p[3], p[4], p[5], p[6]);
        break;
    }
    case 1:
        mavlink_msg_command_int_pack(sys, comp, m, 1, 1, (uint8_t)below(5), (uint16_t)below(65536),
                                     0, 0, p[0], p[1], p[2], p[3], (int32_t)rnd(), (int32_t)rnd(),
                                     p[6]);
        break;
    case 2: {
        char id[16] = {0};
        const char *n = NAMES[below(10)];
        memcpy(id, n, strlen(n) < 16 ? strlen(n) : 16);
        mavlink_msg_param_set_pack(sys, comp, m, 1, 1, id, rnd_float(), (uint8_t)below(11));
        break;
    }
    case 3: {
        char id[16] = {0};
        const char *n = NAMES[below(10)];
        memcpy(id, n, strlen(n) < 16 ? strlen(n) : 16);
        mavlink_msg_param_request_read_pack(sys, comp, m, 1, 1, id, (int16_t)(below(80) - 10));
        break;
    }
    case 4:
        mavlink_msg_param_request_list_pack(sys, comp, m, 1, 1);
        break;
    case 5:
        mavlink_msg_mission_count_pack(sys, comp, m, 1, 1, (uint16_t)below(140), (uint8_t)below(2));
        break;
    case 6:
        mavlink_msg_mission_item_int_pack(sys, comp, m, 1, 1, (uint16_t)below(10),
                                          (uint8_t)(below(4) ? 2 : below(20)),
                                          (uint16_t)(31010 + below(5)), (uint8_t)below(2), 1,
                                          p[0], p[1], p[2], p[3], (int32_t)(rnd() % 20000000u),
                                          0, p[6], 0);
        break;
    case 7:
        mavlink_msg_mission_request_int_pack(sys, comp, m, 1, 1, (uint16_t)below(10), 0);
        break;
    case 8:
        mavlink_msg_mission_request_list_pack(sys, comp, m, 1, (uint8_t)below(2), (uint8_t)below(3));
        break;
    case 9:
        mavlink_msg_mission_set_current_pack(sys, comp, m, 1, 1, (uint16_t)below(10));
        break;
    default: {
        uint32_t id;
        do {
            id = below(400);
        } while (!mavlink_get_msg_entry(id));
        random_message(id, sys, comp, m);
        break;
    }
    }
}

/* Whether a parser starting idle finds a good frame in buf (a private parser instance:
 * the application's channels are not touched). */
static int has_frame(const uint8_t *buf, size_t len)
{
    static mavlink_message_t rx, out;
    mavlink_status_t st, rst;
    memset(&st, 0, sizeof st);
    memset(&rx, 0, sizeof rx);
    for (size_t i = 0; i < len; i++)
        if (mavlink_frame_char_buffer(&rx, &st, buf[i], &out, &rst) == MAVLINK_FRAMING_OK)
            return 1;
    return 0;
}

/* Damage the valid frame in f (kind K_TRUNCATED or K_BAD_CRC), padded, so that no good
 * frame is left in it: a cut whose missing bytes the padding happens to complete, or a
 * change the checksum happens to match, is tried again. */
static void damage(feed *f, int kind)
{
    uint8_t frame_bytes[MAVLINK_MAX_PACKET_LEN];
    size_t full = f->len;
    memcpy(frame_bytes, f->buf, full);
    do {
        memcpy(f->buf, frame_bytes, full);
        if (kind == K_TRUNCATED) {
            f->len = 1 + below((uint32_t)full - 1u);
        } else {
            size_t i = 1 + below((uint32_t)full - 1u);
            f->buf[i] = (uint8_t)(f->buf[i] ^ (1u + below(255)));
            f->len = full;
        }
        memset(f->buf + f->len, 0, PAD);
    } while (has_frame(f->buf, f->len + PAD));
    f->len += PAD;
}

/* Put the next item of link into its feed. */
static void next_item(board_link link)
{
    feed *f = &feeds[link];
    mavlink_message_t m;
    uint8_t peer = link == BOARD_LINK_HIL ? PEER_HIL : PEER_GROUND;
    uint32_t r = below(100);
    int kind = r < 40 ? K_VALID : r < 55 ? K_GARBAGE : r < 70 ? K_TRUNCATED : r < 85 ? K_BAD_CRC
                                                                                   : K_FOREIGN;
    uint8_t sys = peer;
    if (kind == K_FOREIGN)
        do
            sys = (uint8_t)rnd();
        while (sys == peer);
    f->off = 0;
    f->len = 0;
    f->sent[kind]++;
    if (kind == K_GARBAGE) {
        do {
            f->len = 1 + below(300);
            for (size_t i = 0; i < f->len; i++)
                f->buf[i] = below(8) ? (uint8_t)rnd() : MAVLINK_STX;
            memset(f->buf + f->len, 0, PAD);
            f->len += PAD;
        } while (has_frame(f->buf, f->len));
        return;
    }
    if (link == BOARD_LINK_HIL)
        hil_valid(&m, sys, kind == K_VALID);
    else
        ground_valid(&m, sys);
    f->len = frame(&m, f->buf);
    if (kind == K_TRUNCATED || kind == K_BAD_CRC)
        damage(f, kind);
    else if (kind == K_FOREIGN) {
        memset(f->buf + f->len, 0, PAD);
        f->len += PAD;
    }
}

static void first_frames(void)
{
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack(PEER_HIL, 200, &m, MAV_TYPE_GENERIC, MAV_AUTOPILOT_INVALID, 0, 0, 0);
    feeds[BOARD_LINK_HIL].len = frame(&m, feeds[BOARD_LINK_HIL].buf);
    feeds[BOARD_LINK_HIL].sent[K_VALID]++;
    mavlink_msg_command_long_pack(PEER_GROUND, 190, &m, 1, 1, 400, 0, 1.0f, NAN, NAN, NAN, NAN,
                                  NAN, NAN); /* arm: the law flies the fuzzed sensor frames */
    feeds[BOARD_LINK_GROUND].len = frame(&m, feeds[BOARD_LINK_GROUND].buf);
    feeds[BOARD_LINK_GROUND].sent[K_VALID]++;
}

static int check(const char *what, unsigned long got, unsigned long want)
{
    if (got == want)
        return 0;
    fprintf(stderr, "fw_fuzz: %s: %lu, expected %lu\n", what, got, want);
    return 1;
}

int main(int argc, char **argv)
{
    long frames = argc > 1 ? atol(argv[1]) : 100000;
    rng_state = argc > 2 ? (uint64_t)atoll(argv[2]) : 0x9E3779B97F4A7C15ull;
    if (rng_state == 0)
        rng_state = 1;
    now_us = 1000000u;
    board_init(argc, argv);
    fw_app_init();
    if (fw_app_error()) {
        fprintf(stderr, "fw_fuzz: %s\n", fw_app_error());
        return 1;
    }
    first_frames();
    long made = 2;
    while (made < frames || feeds[0].off < feeds[0].len || feeds[1].off < feeds[1].len) {
        for (int k = 0; k < 2; k++) {
            if (feeds[k].off == feeds[k].len && made < frames && (k == 0 ? below(10) < 6 : 1)) {
                next_item((board_link)k);
                made++;
            }
        }
        fw_app_poll();
        now_us += 100u + below(400);
    }
    for (int i = 0; i < 50; i++) { /* the parser is idle; let timers and lists finish */
        fw_app_poll();
        now_us += 1000u;
    }
    const fw_counters *c = fw_app_counters();
    const fw_link_counters *h = &c->link[BOARD_LINK_HIL], *g = &c->link[BOARD_LINK_GROUND];
    int bad = 0;
    bad += check("HIL frames_in", h->frames_in, feeds[0].sent[K_VALID]);
    bad += check("ground frames_in", g->frames_in, feeds[1].sent[K_VALID]);
    bad += check("HIL foreign_system", h->foreign_system, feeds[0].sent[K_FOREIGN]);
    bad += check("ground foreign_system", g->foreign_system, feeds[1].sent[K_FOREIGN]);
    bad += check("sensor frames flown", c->sensor_frames + c->refused_ticks, sensor_new);
    bad += check("repeated sensor frames", c->duplicate_sensor, sensor_dup);
    bad += check("older sensor frames", c->stale_sensor, sensor_stale);
    bad += check("other sensor ids", c->other_sensor_id, sensor_other_id);
    bad += check("actuator frames", actuators_out, c->sensor_frames + c->duplicate_sensor);
    for (int k = 0; k < 2; k++) { /* every damaged frame and garbage run is thrown away */
        const fw_link_counters *l = &c->link[k];
        unsigned long damaged = feeds[k].sent[K_BAD_CRC] + feeds[k].sent[K_TRUNCATED];
        if (l->crc_errors + l->parse_errors < damaged / 2 || l->crc_errors == 0) {
            fprintf(stderr, "fw_fuzz: link %d: %u CRC and %u parse errors for %lu damaged frames\n",
                    k, l->crc_errors, l->parse_errors, damaged);
            bad++;
        }
    }
    printf("{\"frames\": %ld, \"hil_sent\": [%lu, %lu, %lu, %lu, %lu], "
           "\"ground_sent\": [%lu, %lu, %lu, %lu, %lu], \"sensor_new\": %lu, "
           "\"hil_crc_errors\": %u, \"hil_parse_errors\": %u, \"ground_crc_errors\": %u, "
           "\"ground_parse_errors\": %u, \"ticks\": %u, \"bad_sensor_frames\": %u, "
           "\"commands\": %u, \"params_set\": %u, \"params_rejected\": %u, "
           "\"mission_items_in\": %u, \"mission_rejected\": %u, \"failed_checks\": %d}\n",
           frames, feeds[0].sent[0], feeds[0].sent[1], feeds[0].sent[2], feeds[0].sent[3],
           feeds[0].sent[4], feeds[1].sent[0], feeds[1].sent[1], feeds[1].sent[2],
           feeds[1].sent[3], feeds[1].sent[4], sensor_new, h->crc_errors, h->parse_errors,
           g->crc_errors, g->parse_errors, c->sensor_frames,
           fc_get_counters(fw_app_core())->bad_sensor_frames, c->commands, c->params_set,
           c->params_rejected, c->mission_items_in, c->mission_rejected, bad);
    return bad ? 1 : 0;
}
