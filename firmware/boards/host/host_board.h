/* What the host board's main() needs of its board (beyond board.h). */
#ifndef QUADHIL_HOST_BOARD_H
#define QUADHIL_HOST_BOARD_H

#include "board.h"
#include "host_link.h"

host_link *host_board_link(board_link link);
void host_board_close(void);

#endif
