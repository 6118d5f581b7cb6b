/* The application entry points a board's main() calls (the self-test's copy of the
 * signatures of firmware/app/fw_app.h). */
#ifndef QUADHIL_FW_APP_H
#define QUADHIL_FW_APP_H

void fw_app_init(void);
void fw_app_poll(void);

#endif
