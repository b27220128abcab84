/* Timing driver: N steps of the generated ch3_cstr_step and of the hand-written step,
 * on the same deterministic measurement sequence; prints ns/step and a checksum. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ch3_cstr.h"
#include "handwritten_ch3.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000000, k;
    const char *mode = argc > 2 ? argv[2] : "gen";
    static double seq[4096][2];   /* measurements, generated before timing */
    double *y, u[1], sum = 0.0, t0, t1, maxdiff = 0.0;
    ch3_cstr_state s;
    hw_state h;
    for (k = 0; k < 4096; ++k) {
        seq[k][0] = 0.144 + 0.05 * sin(0.0015 * k);
        seq[k][1] = 0.886 + 0.05 * cos(0.0023 * k);
    }
    ch3_cstr_init(&s);
    hw_init(&h);
    t0 = now();
    for (k = 0; k < n; ++k) {
        y = seq[k & 4095];
        if (mode[0] == 'g') { ch3_cstr_step(&s, y, u); sum += u[0]; }
        else if (mode[0] == 'h') { sum += hw_step(&h, y); }
        else {   /* "check": both, report the largest difference */
            double uh = hw_step(&h, y);
            ch3_cstr_step(&s, y, u);
            if (fabs(u[0] - uh) > maxdiff) maxdiff = fabs(u[0] - uh);
        }
    }
    t1 = now();
    printf("%s %ld %.3f %.17g %.3g\n", mode, n, 1e9 * (t1 - t0) / n, sum, maxdiff);
    return 0;
}
