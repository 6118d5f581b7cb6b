/* The mps2-an386 board's program: the board, the build's configuration, then the portable
 * application's loop (firmware/app/fw_app.h). */
#include "board.h"
#include "fw_app.h"
#include "mps2_an386.h"

int main(void)
{
    if (board_init(0, 0) != 0)
        return 1;
    mps2_configure();
    fw_app_init();
    if (fw_app_error() != 0)
        mps2_console_line("E ", fw_app_error());
    for (;;) {
        board_idle(fw_app_idle_us());
        fw_app_poll();
    }
}
