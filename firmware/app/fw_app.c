/* The application's loop: read both links, frame bytes with the MAVLink library's parser
 * (one channel per link), hand good frames to the HIL or the ground link, count bad input.
 *
 * A link serves one peer: it locks onto the system id of the first good frame it hears;
 * frames from any other system are counted (foreign_system) and dropped, so nobody can
 * take over a running link (DESIGN section 2). Frames with a wrong checksum are counted
 * (crc_errors), garbage the parser throws away too (parse_errors); neither is acted on.
 */
#include <string.h>

#include "fw_app.h"
#include "fw_internal.h"

#define READ_CHUNK 256
#define MAX_READS_PER_POLL 64 /* chunks per link and poll: a flood cannot stall the loop */

fc_core fw_core;
fw_counters fw_count;
uint64_t fw_now_us;

static fc_config config;
static int config_set;
static const char *init_error;
static int peer_locked[2];
static uint8_t peer_sysid[2];

fc_config *fw_app_config(void)
{
    if (!config_set) {
        fc_config_defaults(&config);
        config_set = 1;
    }
    return &config;
}

const char *fw_app_error(void) { return init_error; }
const fw_counters *fw_app_counters(void) { return &fw_count; }
const fc_core *fw_app_core(void) { return &fw_core; }
void fw_app_set_tick_hook(fw_tick_hook hook) { fw_hil_tick_hook(hook); }
void fw_app_set_link_timeout_us(uint32_t us) { fw_hil_set_link_timeout(us); }

void fw_app_init(void)
{
    memset(&fw_count, 0, sizeof fw_count);
    init_error = 0;
    if (fc_init(&fw_core, fw_app_config()) != FC_OK) {
        init_error = fc_error_text(&fw_core);
        if (init_error == 0 || init_error[0] == '\0')
            init_error = "the flight core refused the configuration";
    }
    peer_locked[0] = peer_locked[1] = 0;
    fw_now_us = board_micros();
    fw_hil_init();
    fw_ground_init();
    fw_mission_init();
}

void fw_copy_name(char *dst, size_t cap, const char *src)
{
    size_t n = strlen(src);
    memset(dst, 0, cap);
    memcpy(dst, src, n < cap ? n : cap);
}

void fw_send(board_link link, const mavlink_message_t *msg)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    uint16_t n = mavlink_msg_to_send_buffer(buf, msg);
    size_t written = board_write(link, buf, n);
    fw_link_counters *c = &fw_count.link[link];
    c->frames_out++;
    c->bytes_out += (uint32_t)written;
    if (written < n)
        c->bytes_dropped += (uint32_t)(n - written);
}

/* One good frame from link: the peer check, then the link's handler. */
static void dispatch(board_link link, const mavlink_message_t *msg)
{
    fw_link_counters *c = &fw_count.link[link];
    if (!peer_locked[link]) {
        peer_locked[link] = 1;
        peer_sysid[link] = msg->sysid;
    } else if (msg->sysid != peer_sysid[link]) {
        c->foreign_system++;
        return;
    }
    c->frames_in++;
    if (link == BOARD_LINK_HIL)
        fw_hil_handle(msg);
    else
        fw_ground_handle(msg);
}

/* One byte through the library's parser on channel `link`; the recovery after a bad
 * checksum is mavlink_parse_char's (restart at this byte if it is a start marker), done
 * here so that a wrong checksum is counted apart from other garbage. */
static void frame_byte(board_link link, uint8_t byte, mavlink_message_t *msg)
{
    uint8_t chan = (uint8_t)link;
    mavlink_status_t status;
    uint8_t r = mavlink_frame_char(chan, byte, msg, &status);
    fw_link_counters *c = &fw_count.link[link];
    c->parse_errors += status.packet_rx_drop_count;
    if (r == MAVLINK_FRAMING_OK) {
        dispatch(link, msg);
    } else if (r == MAVLINK_FRAMING_BAD_CRC || r == MAVLINK_FRAMING_BAD_SIGNATURE) {
        mavlink_message_t *rx = mavlink_get_channel_buffer(chan);
        mavlink_status_t *st = mavlink_get_channel_status(chan);
        c->crc_errors++;
        st->msg_received = MAVLINK_FRAMING_INCOMPLETE;
        st->parse_state = MAVLINK_PARSE_STATE_IDLE;
        if (byte == MAVLINK_STX) {
            st->parse_state = MAVLINK_PARSE_STATE_GOT_STX;
            rx->len = 0;
            mavlink_start_checksum(rx);
        }
    }
}

static void read_link(board_link link)
{
    static uint8_t buf[READ_CHUNK];
    static mavlink_message_t msg;
    for (int k = 0; k < MAX_READS_PER_POLL; k++) {
        size_t n = board_read(link, buf, sizeof buf);
        if (n == 0)
            return;
        fw_count.link[link].bytes_in += (uint32_t)n;
        for (size_t i = 0; i < n; i++)
            frame_byte(link, buf[i], &msg);
    }
}

void fw_app_poll(void)
{
    fw_now_us = board_micros();
    read_link(BOARD_LINK_HIL);
    read_link(BOARD_LINK_GROUND);
    fw_now_us = board_micros();
    fw_hil_periodic();
    fw_ground_periodic();
}

uint32_t fw_app_idle_us(void)
{
    uint64_t now = board_micros();
    uint64_t due = fw_ground_next_due();
    uint64_t hil = fw_hil_next_due();
    if (hil < due)
        due = hil;
    if (due <= now)
        return 0;
    if (due - now > 100000u)
        return 100000u;
    return (uint32_t)(due - now);
}
