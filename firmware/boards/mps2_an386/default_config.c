/* The configuration of a plain `make -C firmware mps2` image: the application's defaults (the
 * reference vehicle as design model, paper geometry, complementary filter, 1 kHz). A flight of
 * a mission compiles its own (missions/qemu_vehicle.py writes it from the mission's [design]),
 * as a board has its design model compiled in. */
#include "fw_app.h"
#include "mps2_an386.h"

void mps2_configure(void)
{
}
