/* The application entry points a board's main() calls (the self-test's copy of the
 * signatures of firmware/app/fw_app.h). */
#ifndef QUADHIL_FW_APP_H
#define QUADHIL_FW_APP_H

#include <stdint.h>

void fw_app_init(void);
void fw_app_poll(void);
uint32_t fw_app_idle_us(void);
const char *fw_app_error(void);

#endif
