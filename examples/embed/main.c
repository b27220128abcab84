/* Closed loop in plain C: the generated ch3_cstr controller against a C model of the
 * Ray CSTR (thesis eq. 3.29) with its uncertainty (3.33)-(3.34) and input delay.
 *
 * The plant mirrors smcgen's Python simulator (scenario "nominal"): deviation
 * variables, the printed operating point's residual removed, one RK4 step per
 * sample, command held over the sample and delayed by 50 samples (0.5 min).
 * Prints t, x1, x2 (absolute) and u for every sample as CSV.
 */
#include <math.h>
#include <stdio.h>

#include "ch3_cstr.h"

#define DA 0.072
#define PHI 20.0
#define B 8.0
#define DELTA 0.3
#define E_F 0.2       /* uncertain side reaction, nominal */
#define E_G 0.1       /* uncertain input gain */
#define X1_OP 0.144
#define X2_OP 0.886
#define DELAY_SAMPLES 50
#define N_STEPS 6000  /* 60 min */

static double r1, r2; /* F(X_op): residual of the printed operating point */

static void absolute_rhs(double X1, double X2, double *f1, double *f2) {
    double r = DA * (1.0 - X1) * exp(X2 / (1.0 + X2 / PHI));
    *f1 = -X1 + r;
    *f2 = -(1.0 + DELTA) * X2 + B * r;
}

static void rhs(const double *x, double u, double *dx) {
    double f1, f2;
    absolute_rhs(X1_OP + x[0], X2_OP + x[1], &f1, &f2);
    dx[0] = f1 - r1;
    dx[1] = f2 - r2 + DELTA * u - E_F * x[0] + E_G * u;
}

static void rk4(double *x, double u, double h) {
    double k1[2], k2[2], k3[2], k4[2], t[2];
    int i;
    rhs(x, u, k1);
    for (i = 0; i < 2; ++i) t[i] = x[i] + 0.5 * h * k1[i];
    rhs(t, u, k2);
    for (i = 0; i < 2; ++i) t[i] = x[i] + 0.5 * h * k2[i];
    rhs(t, u, k3);
    for (i = 0; i < 2; ++i) t[i] = x[i] + h * k3[i];
    rhs(t, u, k4);
    for (i = 0; i < 2; ++i) x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

int main(void) {
    ch3_cstr_state s;
    double x[2] = {0.4, 0.8};          /* x(0) in deviations (thesis) */
    double hist[N_STEPS];              /* commands, deviation units */
    double y[ch3_cstr_NY], u[ch3_cstr_NU];
    int k, status = 0;
    absolute_rhs(X1_OP, X2_OP, &r1, &r2);
    if (ch3_cstr_init(&s) != 0) return 1;
    printf("t,x1,x2,u\n");
    for (k = 0; k < N_STEPS; ++k) {
        double ud;
        y[0] = X1_OP + x[0];
        y[1] = X2_OP + x[1];
        status |= ch3_cstr_step(&s, y, u);
        hist[k] = u[0] - 0.0;          /* the input's operating value is 0 */
        printf("%.17g,%.17g,%.17g,%.17g\n", k * ch3_cstr_SAMPLE_TIME, y[0], y[1], u[0]);
        ud = k >= DELAY_SAMPLES ? hist[k - DELAY_SAMPLES] : 0.0;
        rk4(x, ud, ch3_cstr_SAMPLE_TIME);
    }
    fprintf(stderr, "%s: status bits %d\n", ch3_cstr_version(), status);
    return status & ch3_cstr_STATUS_BAD_MEASUREMENT;
}
