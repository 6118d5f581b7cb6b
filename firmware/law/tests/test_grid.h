/* The 64-pair convergence grid on the C baseline (test_grid.c). */
#ifndef QUADHIL_TEST_GRID_H
#define QUADHIL_TEST_GRID_H

/* Adds its checks and failures; report(what, case, bits) is called per failed case
 * (bits: 1 V increased, 2 unwound, 4 did not converge). */
void test_grid(int *checks, int *failures, void (*report)(const char *what, int i, int bad));

#endif
