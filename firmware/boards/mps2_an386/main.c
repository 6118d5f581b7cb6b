/* The mps2-an386 board's program: the board, then the portable application's loop. */
#include "board.h"
#include "fw_app.h"

int main(void)
{
    if (board_init(0, 0) != 0)
        return 1;
    fw_app_init();
    for (;;) {
        board_idle(1000u);
        fw_app_poll();
    }
}
