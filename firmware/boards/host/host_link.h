/* One link of the host board: a serial device (a pty works) or a UDP socket, spelled as the
 * Python CLI spells them (DESIGN section 1):
 *   /dev/ttyACM0,921600       a serial device at a baud rate (8N1, raw, no flow control)
 *   udpout:127.0.0.1:14540    send to HOST:PORT, receive its answers on our own port
 *   udpin:127.0.0.1:14560     listen on HOST:PORT, answer the first peer heard (others are
 *                             counted and dropped)
 * Reads and writes never block for long: a write waits at most 20 ms for room, then counts
 * what it could not write as dropped.
 */
#ifndef QUADHIL_HOST_LINK_H
#define QUADHIL_HOST_LINK_H

#include <netinet/in.h>
#include <stddef.h>
#include <stdint.h>

#define HOST_LINK_NONE 0
#define HOST_LINK_SERIAL 1
#define HOST_LINK_UDPOUT 2
#define HOST_LINK_UDPIN 3

typedef struct {
    int kind;
    int fd;
    char url[256];
    struct sockaddr_in peer;
    int has_peer;
    uint8_t dgram[65536]; /* the datagram being handed out */
    size_t dgram_len, dgram_off;
    uint64_t foreign_datagrams, write_drops, read_errors;
} host_link;

/* Open url into *l; 0 on success, else -1 with *error saying why. */
int host_link_open(host_link *l, const char *url, const char **error);
size_t host_link_read(host_link *l, uint8_t *buf, size_t cap);
size_t host_link_write(host_link *l, const uint8_t *buf, size_t len);
/* Bytes already read from the socket and not yet handed out (no wait needed). */
int host_link_buffered(const host_link *l);
void host_link_close(host_link *l);

#endif
