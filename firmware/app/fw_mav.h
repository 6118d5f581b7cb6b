/* The MAVLink C library as the application uses it: generated at build time by pymavlink's
 * mavgen (MAVLink 2, common dialect) into $(BUILD)/mavlink, included as a system header
 * (-isystem) so that its own -Wconversion / -Waddress-of-packed-member warnings are not
 * ours. Channel = board link: each link has its own parser state and its own tx sequence.
 * No convenience functions: messages are packed with *_pack_chan, framed by
 * mavlink_msg_to_send_buffer and written with board_write (fw_send).
 */
#ifndef QUADHIL_FW_MAV_H
#define QUADHIL_FW_MAV_H

#define MAVLINK_COMM_NUM_BUFFERS 2
#include "common/mavlink.h"

#include "board.h"

#define FW_SYSID 1 /* the autopilot: system 1, component 1 */
#define FW_COMPID 1

/* Frame and write one packed message on a link (counted: frames, bytes, drops). */
void fw_send(board_link link, const mavlink_message_t *msg);

#endif
