/* Anchor for bench_simulate.py: a plain hand-written Dormand-Prince 5(4) in C for the
 * double pendulum (unit masses and lengths, g = 9.81, angles from the downward vertical),
 * closed-form accelerations, SciPy's step-size control. Compiled with gcc -O2 by the
 * benchmark; this is what "as fast as hand-written C" is measured against. */
#include <math.h>

static void f(const double *y, double *dy) {
    const double g = 9.81, t1 = y[0], t2 = y[1], w1 = y[2], w2 = y[3];
    const double d = t1 - t2, s = sin(d), c = cos(d), den = 2.0 - c * c;
    dy[0] = w1;
    dy[1] = w2;
    dy[2] = (-g * sin(t1) - g * s * cos(t2) - s * (w2 * w2 + w1 * w1 * c)) / den;
    dy[3] = s * (2.0 * w1 * w1 + 2.0 * g * cos(t1) + w2 * w2 * c) / den;
}

long dopri5(double t_end, double *y, double rtol, double atol, long *nfev) {
    static const double C[7] = {0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1, 1};
    static const double A[7][6] = {
        {0}, {1.0 / 5}, {3.0 / 40, 9.0 / 40}, {44.0 / 45, -56.0 / 15, 32.0 / 9},
        {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
        {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
        {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
    static const double E[7] = {-71.0 / 57600, 0, 71.0 / 16695, -71.0 / 1920, 17253.0 / 339200,
                                -22.0 / 525, 1.0 / 40};
    double K[7][4], yn[4], t = 0, h = 1e-3, e[4];
    long steps = 0; *nfev = 0;
    f(y, K[0]); (*nfev)++;
    while (t < t_end) {
        if (t + h > t_end) h = t_end - t;
        for (int s = 1; s < 7; s++) {
            double ys[4];
            for (int i = 0; i < 4; i++) {
                double acc = 0;
                for (int j = 0; j < s; j++) acc += A[s][j] * K[j][i];
                ys[i] = y[i] + h * acc;
            }
            f(ys, K[s]); (*nfev)++;
            if (s == 6) for (int i = 0; i < 4; i++) yn[i] = ys[i];
        }
        double err = 0;
        for (int i = 0; i < 4; i++) {
            double acc = 0;
            for (int j = 0; j < 7; j++) acc += E[j] * K[j][i];
            e[i] = h * acc;
            double sc = atol + fmax(fabs(y[i]), fabs(yn[i])) * rtol;
            err += (e[i] / sc) * (e[i] / sc);
        }
        err = sqrt(err / 4);
        (void)C;
        if (err < 1) {
            t += h;
            for (int i = 0; i < 4; i++) { y[i] = yn[i]; K[0][i] = K[6][i]; }
            h *= err == 0 ? 10 : fmin(10, 0.9 * pow(err, -0.2));
            steps++;
        } else {
            h *= fmax(0.2, 0.9 * pow(err, -0.2));
        }
    }
    return steps;
}
