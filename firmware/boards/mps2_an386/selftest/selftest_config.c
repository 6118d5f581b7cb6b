/* The self-test has nothing to configure. */
#include "mps2_an386.h"

void mps2_configure(void)
{
}
