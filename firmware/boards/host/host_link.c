/* Serial and UDP links of the host board (see host_link.h). */
#include "host_link.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#define WRITE_WAIT_MS 20

static speed_t baud_constant(long baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 3000000: return B3000000;
    case 4000000: return B4000000;
    default: return 0;
    }
}

static int open_serial(host_link *l, const char *url, const char **error)
{
    char path[256];
    const char *comma = strrchr(url, ',');
    if (!comma || comma == url || (size_t)(comma - url) >= sizeof path) {
        *error = "a serial link is DEVICE,BAUD (e.g. /dev/ttyACM0,921600)";
        return -1;
    }
    char *end;
    long baud = strtol(comma + 1, &end, 10);
    speed_t speed = baud_constant(baud);
    if (*end != '\0' || speed == 0) {
        *error = "unsupported baud rate (9600 .. 4000000, the standard termios rates)";
        return -1;
    }
    memcpy(path, url, (size_t)(comma - url));
    path[comma - url] = '\0';
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        *error = strerror(errno);
        return -1;
    }
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        *error = "not a serial device (tcgetattr failed)";
        close(fd);
        return -1;
    }
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cflag &= ~(tcflag_t)CRTSCTS;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    cfsetispeed(&t, speed);
    cfsetospeed(&t, speed);
    if (tcsetattr(fd, TCSANOW, &t) != 0) {
        *error = "cannot configure the serial device (tcsetattr failed)";
        close(fd);
        return -1;
    }
    l->kind = HOST_LINK_SERIAL;
    l->fd = fd;
    return 0;
}

/* "HOST:PORT" -> address; 0 on success. */
static int parse_addr(const char *s, struct sockaddr_in *a)
{
    char host[64];
    const char *colon = strrchr(s, ':');
    if (!colon || (size_t)(colon - s) >= sizeof host)
        return -1;
    memcpy(host, s, (size_t)(colon - s));
    host[colon - s] = '\0';
    char *end;
    long port = strtol(colon + 1, &end, 10);
    if (*end != '\0' || port <= 0 || port > 65535)
        return -1;
    memset(a, 0, sizeof *a);
    a->sin_family = AF_INET;
    a->sin_port = htons((uint16_t)port);
    if (host[0] == '\0' || strcmp(host, "localhost") == 0)
        strcpy(host, "127.0.0.1");
    return inet_pton(AF_INET, host, &a->sin_addr) == 1 ? 0 : -1;
}

static int open_udp(host_link *l, const char *addr, int listen, const char **error)
{
    struct sockaddr_in a;
    if (parse_addr(addr, &a) != 0) {
        *error = "a UDP link is udpin:HOST:PORT or udpout:HOST:PORT (IPv4)";
        return -1;
    }
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) {
        *error = strerror(errno);
        return -1;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    if (listen) {
        int one = 1;
        setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
            *error = strerror(errno);
            close(fd);
            return -1;
        }
        l->kind = HOST_LINK_UDPIN;
    } else {
        l->peer = a;
        l->has_peer = 1;
        l->kind = HOST_LINK_UDPOUT;
    }
    l->fd = fd;
    return 0;
}

int host_link_open(host_link *l, const char *url, const char **error)
{
    memset(l, 0, sizeof *l);
    l->fd = -1;
    strncpy(l->url, url, sizeof l->url - 1);
    if (strncmp(url, "udpout:", 7) == 0)
        return open_udp(l, url + 7, 0, error);
    if (strncmp(url, "udpin:", 6) == 0)
        return open_udp(l, url + 6, 1, error);
    if (url[0] == '/')
        return open_serial(l, url, error);
    *error = "unknown link (udpin:HOST:PORT, udpout:HOST:PORT or /dev/DEVICE,BAUD)";
    return -1;
}

static size_t hand_out(host_link *l, uint8_t *buf, size_t cap)
{
    size_t n = l->dgram_len - l->dgram_off;
    if (n > cap)
        n = cap;
    memcpy(buf, l->dgram + l->dgram_off, n);
    l->dgram_off += n;
    return n;
}

static int same_addr(const struct sockaddr_in *a, const struct sockaddr_in *b)
{
    return a->sin_addr.s_addr == b->sin_addr.s_addr && a->sin_port == b->sin_port;
}

size_t host_link_read(host_link *l, uint8_t *buf, size_t cap)
{
    if (l->fd < 0)
        return 0;
    if (l->kind == HOST_LINK_SERIAL) {
        ssize_t n = read(l->fd, buf, cap);
        if (n > 0)
            return (size_t)n;
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
            l->read_errors++; /* EIO: nobody has the other end open (yet) */
        return 0;
    }
    if (l->dgram_off < l->dgram_len)
        return hand_out(l, buf, cap);
    for (;;) {
        struct sockaddr_in from;
        socklen_t len = sizeof from;
        ssize_t n = recvfrom(l->fd, l->dgram, sizeof l->dgram, 0, (struct sockaddr *)&from, &len);
        if (n <= 0)
            return 0; /* nothing pending, or an ICMP error of an earlier send */
        if (l->kind == HOST_LINK_UDPIN && !l->has_peer) {
            l->peer = from;
            l->has_peer = 1;
        } else if (!same_addr(&from, &l->peer)) {
            l->foreign_datagrams++;
            continue;
        }
        l->dgram_len = (size_t)n;
        l->dgram_off = 0;
        return hand_out(l, buf, cap);
    }
}

size_t host_link_write(host_link *l, const uint8_t *buf, size_t len)
{
    if (l->fd < 0 || (l->kind != HOST_LINK_SERIAL && !l->has_peer)) {
        l->write_drops += len;
        return 0;
    }
    if (l->kind != HOST_LINK_SERIAL) {
        ssize_t n = sendto(l->fd, buf, len, 0, (const struct sockaddr *)&l->peer, sizeof l->peer);
        if (n != (ssize_t)len) {
            l->write_drops += len;
            return 0;
        }
        return len;
    }
    size_t done = 0;
    int waited = 0;
    while (done < len) {
        ssize_t n = write(l->fd, buf + done, len - done);
        if (n > 0) {
            done += (size_t)n;
            continue;
        }
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
            break;
        if (waited >= WRITE_WAIT_MS)
            break;
        struct pollfd p = {l->fd, POLLOUT, 0};
        poll(&p, 1, 1);
        waited++;
    }
    l->write_drops += len - done;
    return done;
}

int host_link_buffered(const host_link *l) { return l->dgram_off < l->dgram_len; }

void host_link_close(host_link *l)
{
    if (l->fd >= 0)
        close(l->fd);
    l->fd = -1;
}
