/* dynsim integrators: the whole integration loop in C, one translation unit per model.
 *
 * The generated model code above this text defines NX, NU, NP, NB, NG, NEV, NY, BIDX[], the
 * method tableaux and the functions model_phi, model_jrhs, model_outputs, model_events,
 * model_reset and model_inputs. The model is E(x) x' = phi(x, u, t); the rows outside BIDX
 * are unit rows (x_i' = phi_i) and the block E_BB is solved by LU with partial pivoting.
 *
 * Methods (after Hairer, Norsett & Wanner, Solving ODEs I and II, and SciPy's _ivp), one row
 * each in METHODS below; dynsim/numeric/integrators.py is the Python side of that table:
 *   RK45    Dormand-Prince 5(4) with 4th-order dense output;
 *   DOP853  Dormand-Prince 8(5,3) with 7th-order dense output;
 *   Radau   Radau IIA order 5 (3 stages) with simplified Newton and analytic Jacobian;
 *   auto    Dormand-Prince 5(4) (DOP853 at rtol <= 1e-9) and Radau IIA, whichever advances
 *           further per unit of work (auto_decide): the running method hands over to the
 *           other for a trial of AUTO_TRIAL steps when Hairer's stiffness test (see
 *           STIFF_LIMIT) fires or its work since the last trial has grown past a budget
 *           that doubles with every trial lost; the trial's progress per work is compared with
 *           that of the steps before it, and the loser gives way. Both directions, with
 *           O(NX) bookkeeping per step and no eigenvalues.
 * Events: sign changes of g(t, x, u) located on the dense output by the Illinois method;
 * switching surfaces (indices < NG) switch the mode that holds a non-smooth branch, decided
 * from the exact rates of both sides' laws (decide_surface): crossed, or slid on where both
 * push the state back (Filippov, slide_solve; the exit is located as an event on the
 * sliding weight). Relays with hysteresis, unilateral contacts (impacts, resting, lift-off),
 * the play operator and held integers are kinds of surface of their own (enum SurfaceKind).
 * User events (the rest) may reset the state or stop the run.
 * Input breakpoints split [t0, t1] into segments. Every step ends on or before the end of
 * its segment, and the inputs are evaluated with the segment: model_inputs(t, ts, ...)
 * takes t for the smooth parts and ts, a time strictly inside the current segment, for
 * every on/off decision. A stage at the segment's end therefore sees the left limit and
 * the first stage of the next segment the right limit, by construction (no comparison of
 * t with an edge, whose rounding would pick a side by accident).
 *
 * All buffers whose size grows with the model (the NB x NB mass block, the Radau stages)
 * live in the heap-allocated Work, never on the stack: a large model runs in a thread with
 * a small stack.
 */
#include <complex.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Two builds of this one text. A model's own unit (codegen) defines the sizes (NX, NG, ...)
 * and tables as constants and its functions as static ones before this text, so the
 * compiler specializes the whole loop to the model. The shared runtime (DYNSIM_RUNTIME:
 * built once per installation, build.runtime) reads them from the model's descriptor M
 * (DynModel, printed from numeric/abi.MODEL_FIELDS), in scope in every function that reads
 * one (MODEL_OF, or a parameter MP); then only the model's functions are compiled per
 * model. The arithmetic is the same expression for expression in both, so both give the
 * same steps and digits. */
#ifdef DYNSIM_RUNTIME
#define NX (M->nx)
#define NU (M->nu)
#define NP (M->np)
#define NY (M->ny)
#define NG (M->ng)
#define NEV (M->nev)
#define NB (M->nb)
#define EB_DIAGONAL (M->eb_diagonal)
#define EB_NBLK (M->eb_nblk)
#define EBLK (M->eblk)
#define HAVE_JACOBIAN (M->have_jacobian)
#define JBAND (M->jband)
#define JSPARSE (M->jsparse)
#define JKL (M->jkl)
#define JKU (M->jku)
#define JRED (M->jred)
#define SNNZ (M->snnz)
#define NJQP (M->njqp)
#define JPERM (M->jperm)
#define SRP (M->srp)
#define SCI (M->sci)
#define SDIAG (M->sdiag)
#define RPOS (M->rpos)
#define RVEL (M->rvel)
#define RPOS_OF (M->rpos_of)
#define JQP_R (M->jqp_r)
#define JQP_S (M->jqp_s)
#define JQP_C (M->jqp_c)
#define BIDX (M->bidx)
#define EV_START (M->ev_start)
#define SURF_U (M->surf_u)
#define SKIND (M->skind)
#define SNEST (M->snest)
#define ANY_NESTED (M->any_nested)
#define SLINK (M->slink)
#define MINIT (M->minit)
#define NSAMPLE (M->nsample)
#define SAMPLE_DT (M->sample_dt)
#define model_phi (M->phi)
#define model_outputs (M->outputs)
#define model_orate (M->orate)
#define model_jrhs (M->jrhs)
#define model_events (M->events)
#define model_restitution (M->restitution)
#define model_memory0 (M->memory0)
#define model_saxis (M->saxis)
#define model_srate (M->srate)
#define model_reset (M->reset)
#define model_sample (M->sample)
#define model_inputs (M->inputs)
#define MODEL_OF(ctx) const DynModel *const M = (ctx)->M
#define MP const DynModel *M,
#define MA M,
#else
#define MODEL_OF(ctx) (void)0
#define MP
#define MA
#endif
/* The arrays sized by the model: members of fixed size in a model's own unit, carved from
 * one allocation in the runtime (ARRAY: n items; ROWS: r rows of n, r a constant; VROWS: r
 * rows of n, r the model's) */
#ifdef DYNSIM_RUNTIME
#define ARRAY(T, name, n) T *name;
#define ROWS(T, name, r, n) T *name[r];
#define VROWS(T, name, r, n) T **name;
#else
#define ARRAY(T, name, n) T name[n];
#define ROWS(T, name, r, n) T name[r][n];
#define VROWS(T, name, r, n) T name[r][n];
#endif

#ifdef DYNSIM_RUNTIME
#define ANALYTIC_JACOBIAN 1  /* compiled: a model without one never reaches it */
#else
#define ANALYTIC_JACOBIAN HAVE_JACOBIAN
#endif
#define NG_ALL (NG + NEV)
/* The kinds of switching surface (SKIND, from codegen; enum SurfaceKind is printed from
 * numeric/abi.SurfaceKind): a plain one (Filippov: crossed,
 * or slid on when both sides push back), a relay's hysteresis (its surface moves with its
 * mode: always crossed, never slid on), and the two of a unilateral contact (a stop, a
 * cable): its gap (SK_GAP: closing crossings are impacts) and the gap's rate (SK_CONTACT:
 * never crossed; the state slides on it while it rests on the contact, the weight being
 * the contact force, which must stay >= 0). SLINK[gap] is the rate's surface. */
/* An ideal diode's held conduction is SK_DIODE: a held mode like a relay's (its surface is
 * its current while conducting, its v - Vf while blocking), except that at exactly 0 it
 * keeps its mode unless the surface's rate carries it out (a diode at v = Vf whose voltage
 * is not rising stays blocking). */
#define HELD_MODE(k) (SKIND[k] == SK_HYST || SKIND[k] == SK_DIODE)
/* floor(z) (and ceiling, Mod, frac, a quantizer through it) is SK_FLOOR: the held integer
 * n = MEM(k) while n <= z < n + 1, z on the SK_AUX surface SLINK[k]; its event function
 * (z - n)(n + 1 - z) turns negative where z leaves [n, n + 1]. */
/* A play operator (backlash of a signal) is SK_PLAY, with SLINK[k] the SK_AUX surface that
 * holds its input x (never an event itself); its mode is 0 (held: the output is the value
 * MEM(k) = m[2 NG + k]) or +-1 (engaged above or below: x -+ w/2, w = model_restitution). */
#define NGA (NG_ALL > 0 ? NG_ALL : 1)
#define NBA (NB > 0 ? NB : 1)
#define NXA (NX > 0 ? NX : 1)

/* enum Status, enum MethodId with the adaptive methods' METHODS rows, enum FixedScheme,
 * input_cb and the Run struct come before this file, printed from numeric/abi.py (the one
 * source of every table Python and C share). */

/* Tuning constants, named once. */
/* Hairer's test (DOPRI5: h |lambda| > 3.25, the edge of RK45's stability region, on 15
 * steps). It only asks auto for a trial of Radau, so it fires earlier, at 2: on a stiff
 * problem the step-size controller holds h |lambda| oscillating about 3 to 3.5 (BRUSS,
 * ROBER), and below 3.25 on every few steps, which reset Hairer's count for thousands of
 * steps; a non-stiff problem's accuracy-bound steps stay far below (Kepler: 0.03-0.06). */
#define STIFF_LIMIT 2.0
#define STIFF_LIMIT8 3.75    /* ... DOP853's (Hairer's dop853: 6.1), scaled alike */
#define STIFF_STEPS 15       /* ... on this many accepted steps asks for a trial of Radau */
#define AUTO_DOP853_RTOL 1e-9  /* auto's explicit method: DOP853 at rtol <= 1e-9, else RK45 */
#define NONSTIFF_RESET 6     /* ... this many non-stiff steps in a row reset the count */
#define AUTO_WIN 6           /* auto: a method's progress per work is that of its last 6 steps */
#define AUTO_TRIAL 12        /* ... a trial of the other method lasts 12 accepted steps */
#define AUTO_BUDGET 10.0     /* ... and waits for 10x its own (estimated) work before it */
#define AUTO_MARGIN 1.1      /* ... and takes over when it advanced 10 % further per work */
#define ZENO_RUN 30          /* events with shrinking gaps before a run is called Zeno */
#define ZENO_MAX 1000        /* ... or this many in a row, whatever their gaps */
#define ZENO_SPAN 1e-6       /* ... when the gaps are below this fraction of the span */


/* Scratch space of the model evaluations (rhs, Jacobian), sized by the model. Filippov
 * sliding (slide_solve): the fields of the corners, the surfaces' rates, the rate matrix,
 * the weights and its pivots; a play operator's input rate (play_rate). */
#define SCRATCH_ARRAYS(A, R, V)                                                            \
    A(double, u, NU + 1) A(double, phi, NXA) A(double, Eb, NBA * NBA) A(double, b, NBA)     \
    A(int, piv, NBA) V(double, sf, NGA + 1, NXA) A(double, sr, NGA) A(double, sh0, NGA)    \
    A(double, sH, NGA * NGA) A(double, sw, NGA) A(int, spiv, NGA) A(double, pf, NXA)       \
    A(double, pr, NGA)
typedef struct { SCRATCH_ARRAYS(ARRAY, ROWS, VROWS) } Scratch;

/* m[k]: the held mode of switching surface k, +1 or -1 (the side), or 0 (resting on it
 * under the model's own value there); m[NG + k]: 1 while the state is held on surface k
 * (sliding or at mode 0), which is what Eq(g_k, 0) reads in the model; S: the surfaces the
 * state slides on (Filippov), in order; sl[k]: k is one of them; wgt[k]: the weight of the
 * +1 side's law in the motion on it (see slide_solve) */
#define CTX_ARRAYS(A, R, V)                                                                \
    A(double, m, 3 * NGA) A(int, S, NGA) A(int, sl, NGA) A(double, wgt, NGA)
typedef struct {
    const DynModel *M;  /* the model (read by the runtime build only) */
    const double *p; const double *sp; input_cb cb;
    CTX_ARRAYS(ARRAY, ROWS, VROWS)
    int nsl;
    double t0;        /* the start of the run: an initial state must be strictly valid */
    double rest_at;   /* where the last impact's bounces accumulate (see impact) */
    double flight;    /* ... and how long the flight after it lasts */
    double seg_end;   /* end of the current input segment (a breakpoint, a sample or t1) */
    double sample_t;  /* the next sample instant k SAMPLE_DT after the current time */
    double ts;        /* a time strictly inside the current segment: its on/off side */
    Scratch *s;
    Run *run;
} Ctx;

/* Radau's Newton matrices: dense, or (JBAND, from structure.newton_band) band matrices in
 * LAPACK's dgbtrf storage, A(i, j) at [j * LDAB + KV + i - j] for the states in the order
 * JPERM (new -> old), with KL more upper diagonals for the row interchanges. */
#define KV (JKL + JKU)
#define LDAB (2 * JKL + JKU + 1)
#define NBAND (NX - JRED)  /* the rows x_p' = x_v are folded out (structure.newton_band) */
/* JSPARSE, no narrow band: the filled pattern's SNNZ entries (SRP, SCI, SDIAG) */
#define LU_SIZE (JBAND ? (JSPARSE ? SNNZ : NXA * LDAB) : NXA * NXA)

/* The per-run buffers: the steppers' states and stages (RK: K, DOP853's dense output F8,
 * Radau: Z, its dense output Q, W and F), the Jacobian and Radau's factors (JBAND: a
 * permuted right-hand side pr, pc), the event functions at both ends of a step, both
 * sides of an event and a probe point. */
#define WORK_ARRAYS(A, R, V)                                                               \
    A(double, x, NXA) A(double, f, NXA) A(double, x_old, NXA) R(double, K, 16, NXA)        \
    R(double, F8, 7, NXA) A(double, J, NXA * NXA) A(double, LUr, LU_SIZE) A(int, pivr, NXA) \
    A(double complex, LUc, LU_SIZE) A(int, pivc, NXA) A(double, pr, NXA)                   \
    A(double complex, pc, NXA) R(double, Z, 3, NXA) R(double, Q, 3, NXA) A(double, y6, NXA) \
    A(double, g_old, NGA) A(double, g_new, NGA) A(double, y_new, NXA) A(double, f_new, NXA) \
    A(double, scale, NXA) A(double, yy, NXA) A(double, e, NXA) A(double, ZE, NXA)          \
    A(double, ff, NXA) R(double, W, 3, NXA) R(double, F, 3, NXA) A(double, fr, NXA)        \
    A(double complex, fc, NXA) A(double, xb, NXA) A(double, xa, NXA) A(double, probe, NXA)
typedef struct {
    Ctx c; Scratch s;
    WORK_ARRAYS(ARRAY, ROWS, VROWS)
    double t, h_abs;
    double t_old, h;
    int dense8_ready;
    long dense_fev;  /* evaluations for output between steps only: no work of auto's */
    int current_jac, lu_valid, have_sol, have_old;
    int kvr, kvc;  /* JBAND: U's bandwidths */
    double igr; double complex igc;  /* JBAND: h/mu of the factored matrices */
    double h_abs_old, err_old;
    int stiff_count, nonstiff_count;
    int armed_k; double armed_t;  /* the event just handled; its probe time (see rearm) */
    /* auto (auto_decide): the steps' sizes and work (in right-hand-side evaluations, see
     * auto_work) of the running method's last AUTO_WIN steps, its steps and work since it
     * took over; the work a trial of the other method must wait for (index: from the
     * explicit method, from Radau); the trial running (0: none), the progress per work of
     * the method it may replace, that method and its next step size */
    long nit;  /* Radau's Newton iterations (every method; the work model reads them) */
    double a_h[AUTO_WIN], a_w[AUTO_WIN], a_mark, a_work, a_wait[2], a_rate_before, a_h_prev;
    double a_wait_stiff;  /* ... and a trial of Radau that Hairer's test asks for */
    double a_regret;      /* ... the progress per work of the method that last gave way */
    long a_steps; int a_trial, a_prev, have_jac;  /* a_trial 2: asked for by the test */
    int a_explicit, track_stiff;  /* auto's explicit method; 1 under auto */
} Work;

/* A zeroed Work for model M (NULL when out of memory), its context wired to its scratch;
 * work_free releases it. In the runtime build its arrays are carved from one block, each
 * 16-byte aligned (double complex). */
#define WORK_ALIGN(bytes) (((bytes) + 15) & ~(size_t)15)
#ifdef DYNSIM_RUNTIME
#define SIZE_A(T, name, n) bytes += WORK_ALIGN(sizeof(T) * (size_t)(n));
#define SIZE_R(T, name, r, n) bytes += (size_t)(r) * WORK_ALIGN(sizeof(T) * (size_t)(n));
#define SIZE_V(T, name, r, n) bytes += WORK_ALIGN(sizeof(T *) * (size_t)(r)) \
                                     + (size_t)(r) * WORK_ALIGN(sizeof(T) * (size_t)(n));
#define CARVE_A(T, name, n) o->name = (T *)(void *)at; at += WORK_ALIGN(sizeof(T) * (size_t)(n));
#define CARVE_R(T, name, r, n) for (int q_ = 0; q_ < (r); q_++) {                          \
        o->name[q_] = (T *)(void *)at; at += WORK_ALIGN(sizeof(T) * (size_t)(n)); }
#define CARVE_V(T, name, r, n) o->name = (T **)(void *)at;                                 \
    at += WORK_ALIGN(sizeof(T *) * (size_t)(r));                                           \
    for (int q_ = 0; q_ < (r); q_++) {                                                     \
        o->name[q_] = (T *)(void *)at; at += WORK_ALIGN(sizeof(T) * (size_t)(n)); }
static Work *work_new(const DynModel *M) {
    size_t bytes = 0;
    CTX_ARRAYS(SIZE_A, SIZE_R, SIZE_V) SCRATCH_ARRAYS(SIZE_A, SIZE_R, SIZE_V)
    WORK_ARRAYS(SIZE_A, SIZE_R, SIZE_V)
    Work *w = (Work *)calloc(1, sizeof(Work));
    char *at = w ? (char *)calloc(1, bytes) : NULL;
    if (!at) { free(w); return NULL; }
    { Ctx *o = &w->c; CTX_ARRAYS(CARVE_A, CARVE_R, CARVE_V) }
    { Scratch *o = &w->s; SCRATCH_ARRAYS(CARVE_A, CARVE_R, CARVE_V) }
    { Work *o = w; WORK_ARRAYS(CARVE_A, CARVE_R, CARVE_V) }
    w->c.M = M; w->c.s = &w->s;
    return w;
}
/* (the block starts at the first array carved: the context's m) */
static void work_free(Work *w) { if (w) free(w->c.m); free(w); }
#else
static Work *work_new(const DynModel *M) {
    Work *w = (Work *)calloc(1, sizeof(Work));
    if (w) { w->c.M = M; w->c.s = &w->s; }
    return w;
}
static void work_free(Work *w) { free(w); }
#endif

/* ---------------------------------------------------------------- linear algebra -------- */
static int lu_real(double *A, int *piv, int n) {
    for (int k = 0; k < n; k++) {
        int p = k; double big = fabs(A[k * n + k]);
        for (int i = k + 1; i < n; i++) if (fabs(A[i * n + k]) > big) { big = fabs(A[i * n + k]); p = i; }
        if (big == 0.0 || !isfinite(big)) return -1;
        piv[k] = p;
        if (p != k) for (int j = 0; j < n; j++) { double tmp = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = tmp; }
        double inv = 1.0 / A[k * n + k];
        for (int i = k + 1; i < n; i++) {
            double l = A[i * n + k] * inv; A[i * n + k] = l;
            if (l != 0.0) for (int j = k + 1; j < n; j++) A[i * n + j] -= l * A[k * n + j];
        }
    }
    return 0;
}
static void lu_solve_real(const double *A, const int *piv, int n, double *b) {
    for (int k = 0; k < n; k++) { int p = piv[k]; if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; } }
    for (int i = 1; i < n; i++) { double s = b[i]; for (int j = 0; j < i; j++) s -= A[i * n + j] * b[j]; b[i] = s; }
    for (int i = n - 1; i >= 0; i--) { double s = b[i]; for (int j = i + 1; j < n; j++) s -= A[i * n + j] * b[j]; b[i] = s / A[i * n + i]; }
}
static int lu_cplx(double complex *A, int *piv, int n) {
    for (int k = 0; k < n; k++) {
        int p = k; double big = cabs(A[k * n + k]);
        for (int i = k + 1; i < n; i++) if (cabs(A[i * n + k]) > big) { big = cabs(A[i * n + k]); p = i; }
        if (big == 0.0 || !isfinite(big)) return -1;
        piv[k] = p;
        if (p != k) for (int j = 0; j < n; j++) { double complex tmp = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = tmp; }
        double complex inv = 1.0 / A[k * n + k];
        for (int i = k + 1; i < n; i++) {
            double complex l = A[i * n + k] * inv; A[i * n + k] = l;
            if (l != 0.0) for (int j = k + 1; j < n; j++) A[i * n + j] -= l * A[k * n + j];
        }
    }
    return 0;
}
static void lu_solve_cplx(const double complex *A, const int *piv, int n, double complex *b) {
    for (int k = 0; k < n; k++) { int p = piv[k]; if (p != k) { double complex tmp = b[k]; b[k] = b[p]; b[p] = tmp; } }
    for (int i = 1; i < n; i++) { double complex s = b[i]; for (int j = 0; j < i; j++) s -= A[i * n + j] * b[j]; b[i] = s; }
    for (int i = n - 1; i >= 0; i--) { double complex s = b[i]; for (int j = i + 1; j < n; j++) s -= A[i * n + j] * b[j]; b[i] = s / A[i * n + i]; }
}

/* LU with partial pivoting of a band matrix (LAPACK's dgbtf2, 0-based; Golub and Van Loan,
 * Matrix Computations, 4.3.5): the row interchanges are applied to the columns to the
 * right only, so the solve interleaves them with the columns of L (dgbtrs). O(n kl (kl +
 * ku)) instead of O(n^3). One body for the real and the complex matrix. */
#define BAND_LU(NAME, SOLVE, T, ABS)                                                      \
__attribute__((unused)) static int NAME(MP T *AB, int *piv, int *kv) {                                                \
    int ju = 0; *kv = 0;                                                                   \
    for (int j = 0; j < NBAND; j++) {                                                      \
        int km = JKL < NBAND - 1 - j ? JKL : NBAND - 1 - j;                                \
        T *col = AB + (long)j * LDAB + KV;                                                 \
        int jp = 0; double big = ABS(col[0]);                                              \
        for (int i = 1; i <= km; i++) if (ABS(col[i]) > big) { big = ABS(col[i]); jp = i; } \
        if (big == 0.0 || !isfinite(big)) return -1;                                       \
        piv[j] = j + jp;                                                                   \
        int top = j + JKU + jp < NBAND - 1 ? j + JKU + jp : NBAND - 1;                     \
        if (top > ju) ju = top;                                                            \
        if (jp != 0)                                                                       \
            for (int c = j; c <= ju; c++) {                                                \
                T *a = AB + (long)c * LDAB + KV - c;                                       \
                T tmp = a[j]; a[j] = a[j + jp]; a[j + jp] = tmp;                            \
            }                                                                              \
        T inv = 1.0 / col[0];                                                              \
        col[0] = inv;  /* the solve multiplies by the pivot's reciprocal */                \
        for (int i = 1; i <= km; i++) col[i] *= inv;                                       \
        for (int c = j + 1; c <= ju; c++) {                                                \
            T *a = AB + (long)c * LDAB + KV - c, u = a[j];                                 \
            if (u != 0.0) for (int i = 1; i <= km; i++) a[j + i] -= col[i] * u;           \
        }                                                                                  \
        if (ju - j > *kv) *kv = ju - j;                                                    \
    }                                                                                      \
    return 0;                                                                              \
}                                                                                          \
/* kv: the upper bandwidth U reached (JKU without row interchanges, at most KV) */         \
__attribute__((unused)) static void SOLVE(MP const T *AB, const int *piv, int kv, T *b) {    \
    for (int j = 0; j < NBAND - 1; j++) {                                                  \
        int km = JKL < NBAND - 1 - j ? JKL : NBAND - 1 - j, p = piv[j];                    \
        if (p != j) { T tmp = b[j]; b[j] = b[p]; b[p] = tmp; }                             \
        const T *col = AB + (long)j * LDAB + KV;                                           \
        for (int i = 1; i <= km; i++) b[j + i] -= col[i] * b[j];                           \
    }                                                                                      \
    for (int j = NBAND - 1; j >= 0; j--) {                                                 \
        const T *a = AB + (long)j * LDAB + KV - j;                                         \
        b[j] *= a[j];                                                                      \
        for (int i = j - kv > 0 ? j - kv : 0; i < j; i++) b[i] -= a[i] * b[j];             \
    }                                                                                      \
}
BAND_LU(band_lu_real, band_solve_real, double, fabs)
BAND_LU(band_lu_cplx, band_solve_cplx, double complex, cabs)

/* LU of a sparse matrix on its filled pattern, computed once by structure._sparse_of (a
 * minimum-degree order of the symmetrized pattern, George and Liu 1989; Davis, Direct
 * Methods for Sparse Linear Systems, 2006, ch. 6-7): row i of SRP/SCI holds L's columns
 * below the diagonal SDIAG[i], then U's, each ascending; rows are eliminated in order
 * (row-wise Doolittle, IKJ, on a scattered work row). The pivots are the diagonal (static
 * pivoting, as SuperLU_DIST's): one smaller than SPIVTOL times its row's largest entry is
 * refused, and Radau retries the step smaller, where mu/h I - J is more diagonally
 * dominant; the Newton iteration converges to the stage equations whatever the factors'
 * accuracy, or fails. The diagonal stores the pivot's reciprocal. */
#define SPIVTOL 1e-8
#define SPARSE_LU(NAME, SOLVE, T, ABS)                                                    \
__attribute__((unused)) static int NAME(MP T *a, int *piv, int *kv) {                       \
    (void)piv; *kv = 0;                                                                    \
    T wv[NBAND];                                                                           \
    memset(wv, 0, sizeof(wv));                                                             \
    for (int i = 0; i < NBAND; i++) {                                                      \
        double big = 0.0;                                                                  \
        for (int q = SRP[i]; q < SRP[i + 1]; q++) {                                        \
            wv[SCI[q]] = a[q];                                                             \
            if (ABS(a[q]) > big) big = ABS(a[q]);                                          \
        }                                                                                  \
        for (int q = SRP[i]; q < SDIAG[i]; q++) {                                          \
            int k = SCI[q];                                                                \
            T l = wv[k] * a[SDIAG[k]];                                                     \
            wv[k] = l;                                                                     \
            if (l != 0.0)                                                                  \
                for (int r = SDIAG[k] + 1; r < SRP[k + 1]; r++) wv[SCI[r]] -= l * a[r];    \
        }                                                                                  \
        double d = ABS(wv[i]);                                                             \
        if (!(d > SPIVTOL * big) || !isfinite(d) || !isfinite(big)) return -1;             \
        for (int q = SRP[i]; q < SRP[i + 1]; q++) { a[q] = wv[SCI[q]]; wv[SCI[q]] = 0.0; } \
        a[SDIAG[i]] = 1.0 / a[SDIAG[i]];                                                   \
    }                                                                                      \
    return 0;                                                                              \
}                                                                                          \
__attribute__((unused)) static void SOLVE(MP const T *a, const int *piv, int kv, T *b) {    \
    (void)piv; (void)kv;                                                                   \
    for (int i = 0; i < NBAND; i++) {                                                      \
        T acc = b[i];                                                                      \
        for (int q = SRP[i]; q < SDIAG[i]; q++) acc -= a[q] * b[SCI[q]];                   \
        b[i] = acc;                                                                        \
    }                                                                                      \
    for (int i = NBAND - 1; i >= 0; i--) {                                                 \
        T acc = b[i];                                                                      \
        for (int q = SDIAG[i] + 1; q < SRP[i + 1]; q++) acc -= a[q] * b[SCI[q]];           \
        b[i] = acc * a[SDIAG[i]];                                                          \
    }                                                                                      \
}
SPARSE_LU(sparse_lu_real, sparse_solve_real, double, fabs)
SPARSE_LU(sparse_lu_cplx, sparse_solve_cplx, double complex, cabs)
/* Radau's structured factors: the sparse LU (JSPARSE) or the band one */
#define STRUCT_LU(NAME, SOLVE, T, SPARSE, SPARSE_SOLVE, BAND, BAND_SOLVE)                  \
__attribute__((unused)) static int NAME(MP T *a, int *piv, int *kv) {                       \
    return JSPARSE ? SPARSE(MA a, piv, kv) : BAND(MA a, piv, kv);                          \
}                                                                                          \
__attribute__((unused)) static void SOLVE(MP const T *a, const int *piv, int kv, T *b) {    \
    if (JSPARSE) SPARSE_SOLVE(MA a, piv, kv, b); else BAND_SOLVE(MA a, piv, kv, b);          \
}
STRUCT_LU(struct_lu_real, struct_solve_real, double, sparse_lu_real, sparse_solve_real,
          band_lu_real, band_solve_real)
STRUCT_LU(struct_lu_cplx, struct_solve_cplx, double complex, sparse_lu_cplx,
          sparse_solve_cplx, band_lu_cplx, band_solve_cplx)

/* ---------------------------------------------------------------- model evaluation ------ */
static void eval_inputs(Ctx *c, double t, double *u) {
    MODEL_OF(c);
    model_inputs(t, c->ts, c->sp, u, c->cb);
}

/* E_BB block lower triangular (EBLK: the blocks' first rows, in BIDX order): each diagonal
 * block is factored alone, its row swaps confined to its own columns, so the entries left
 * of it keep their rows; the solve is a block forward substitution. A model with its
 * sensitivities (E on every diagonal block, K_j below the first) or an interconnection of
 * mechanical systems costs the sum of the blocks' cubes instead of the whole block's. */
__attribute__((unused)) static int lu_diag_block(MP double *A, int *piv, int o, int n) {
    for (int k = o; k < o + n; k++) {
        int p = k; double big = fabs(A[k * NB + k]);
        for (int i = k + 1; i < o + n; i++) if (fabs(A[i * NB + k]) > big) { big = fabs(A[i * NB + k]); p = i; }
        if (big == 0.0 || !isfinite(big)) return -1;
        piv[k] = p;
        if (p != k) for (int j = o; j < o + n; j++) { double tmp = A[k * NB + j]; A[k * NB + j] = A[p * NB + j]; A[p * NB + j] = tmp; }
        double inv = 1.0 / A[k * NB + k];
        for (int i = k + 1; i < o + n; i++) {
            double l = A[i * NB + k] * inv; A[i * NB + k] = l;
            if (l != 0.0) for (int j = k + 1; j < o + n; j++) A[i * NB + j] -= l * A[k * NB + j];
        }
    }
    return 0;
}

/* Solve E_BB y = b in place: closed form for blocks of size 1 and 2 (a mass, a double
 * pendulum), LU with partial pivoting beyond (by diagonal blocks when block lower
 * triangular). Returns nonzero when singular. */
static inline int block_factor(MP double *Eb, int *piv) {
    if (EB_DIAGONAL) {
        for (int k = 0; k < NB; k++) if (Eb[k] == 0.0 || !isfinite(Eb[k])) return 1;
        return 0;
    }
    if (EB_NBLK > 1) {
        for (int q = 0; q < EB_NBLK; q++)
            if (lu_diag_block(MA Eb, piv, EBLK[q], EBLK[q + 1] - EBLK[q])) return 1;
        return 0;
    }
    if (NB == 1) return Eb[0] == 0.0 || !isfinite(Eb[0]);
    if (NB == 2) {
        double det = Eb[0] * Eb[3] - Eb[1] * Eb[2];
        double sc = fabs(Eb[0] * Eb[3]) + fabs(Eb[1] * Eb[2]);
        if (!(fabs(det) > 1e-14 * sc)) return 1;
        double inv = 1.0 / det, a = Eb[0];
        Eb[0] = Eb[3] * inv; Eb[1] = -Eb[1] * inv; Eb[2] = -Eb[2] * inv; Eb[3] = a * inv;
        return 0;
    }
    return lu_real(Eb, piv, NB);
}
static inline void block_solve(MP const double *Eb, const int *piv, double *b) {
    if (EB_DIAGONAL) {
        for (int k = 0; k < NB; k++) b[k] /= Eb[k];
    } else if (EB_NBLK > 1) {
        for (int q = 0; q < EB_NBLK; q++) {
            int o = EBLK[q], e = EBLK[q + 1];
            for (int i = o; i < e; i++) {  /* the solved blocks' part, by the original rows */
                double s = b[i];
                for (int j = 0; j < o; j++) s -= Eb[i * NB + j] * b[j];
                b[i] = s;
            }
            for (int k = o; k < e; k++) { int p = piv[k]; if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; } }
            for (int i = o + 1; i < e; i++) { double s = b[i]; for (int j = o; j < i; j++) s -= Eb[i * NB + j] * b[j]; b[i] = s; }
            for (int i = e - 1; i >= o; i--) { double s = b[i]; for (int j = i + 1; j < e; j++) s -= Eb[i * NB + j] * b[j]; b[i] = s / Eb[i * NB + i]; }
        }
    } else if (NB == 1) {
        b[0] /= Eb[0];
    } else if (NB == 2) {
        double b0 = b[0];
        b[0] = Eb[0] * b0 + Eb[1] * b[1]; b[1] = Eb[2] * b0 + Eb[3] * b[1];
    } else {
        lu_solve_real(Eb, piv, NB, b);
    }
}

/* The buffers of rhs(): on the stack while they are small (a few hundred bytes, which the
 * compiler keeps in registers: the inner loop of every method), in the heap-allocated
 * Scratch beyond, so that a large model runs on a small thread stack. */
#define RHS_HEAP double *phi = s->phi, *Eb = s->Eb, *b = s->b; int *piv = s->piv
#ifdef DYNSIM_RUNTIME
#define RHS_BUFFERS RHS_HEAP
#elif NX <= 32 && NB <= 8
#define RHS_BUFFERS double phi[NXA], Eb[NBA * NBA], b[NBA]; int piv[NBA]; (void)s
#else
#define RHS_BUFFERS RHS_HEAP
#endif

static int rhs_modes(Ctx *c, double t, const double *x, double *f) {
    MODEL_OF(c);
    Scratch *s = c->s;
    double u[NU + 1];
    RHS_BUFFERS;
    eval_inputs(c, t, u);
    model_phi(t, x, u, c->p, c->m, phi, Eb);
    c->run->nfev++;
    for (int i = 0; i < NX; i++) f[i] = phi[i];
    if (NB > 0) {
        if (block_factor(MA Eb, piv) != 0) return ST_SINGULAR;
        for (int k = 0; k < NB; k++) b[k] = phi[BIDX[k]];
        block_solve(MA Eb, piv, b);
        for (int k = 0; k < NB; k++) f[BIDX[k]] = b[k];
    }
    for (int i = 0; i < NX; i++) if (!isfinite(f[i])) { c->run->saw_nonfinite |= 1; return ST_NONFINITE; }
    return ST_OK;
}

/* r_k = dg_k/dt along x' = f (k < NG): dg_k/dx f + dg_k/dt + dg_k/du u'. The inputs' rates
 * are central differences within the current segment (signals are smooth between their
 * breakpoints), taken only when a surface depends on an input. */
__attribute__((unused)) static void surface_rates(Ctx *c, double t, const double *x, const double *f, double *r) {
    MODEL_OF(c);
    if (NG == 0) return;
    double u[NU + 1], du[NU + 1];
    eval_inputs(c, t, u);
    if (SURF_U) {
        double up[NU + 1], um[NU + 1], d = 1e-6 * fmax(1.0, fabs(t));
        model_inputs(t + d, c->ts, c->sp, up, c->cb);
        model_inputs(t - d, c->ts, c->sp, um, c->cb);
        for (int j = 0; j < NU; j++) du[j] = (up[j] - um[j]) / (2 * d);
    } else {
        for (int j = 0; j < NU + 1; j++) du[j] = 0.0;
    }
    model_srate(t, x, u, du, c->p, c->m, f, r);
}

static void follow_nested(Ctx *c, double t, const double *x);

/* Filippov sliding on the surfaces S = c->S[0..nsl-1] (Filippov 1988, Differential
 * Equations with Discontinuous Righthand Sides; Utkin's equivalent control): the state is
 * held on every g_k = 0 of S, each flag m[NG + k] = 1, and moves with
 *     f = f_0 + sum_b w_b (f_b - f_0),
 * f_0 the field with every mode of S at -1 and f_b the one with mode S[b] at +1 instead;
 * the weights w solve  sum_b (r_a(f_b) - r_a(f_0)) w_b = -r_a(f_0)  for every a in S, so
 * that each g_a keeps rate 0. For one surface this is Filippov's convex combination
 * (1 - w) f^- + w f^+ of the laws on its two sides, whatever their form; for several it is
 * exact when the laws are affine in each mode (friction contacts, relays). The state stays
 * on a surface while its weight is within [0, 1] (the exit event, eval_events); w_b is the
 * stuck friction force as a fraction of the stick band. Writes c->wgt and, if f is given,
 * the field. A rate matrix that is singular (a surface whose rate no mode changes) cannot
 * be decided: ST_SLIDING. */
static int slide_solve(Ctx *c, double t, const double *x, double *f) {
    MODEL_OF(c);
    if (NG == 0) return ST_OK;
    Scratch *s = c->s;
    int n = c->nsl, st;
    double held[NGA];  /* the nested surfaces' modes, which each corner sets anew */
    memcpy(held, c->m, sizeof(double) * NG);
    for (int a = 0; a < n; a++) c->m[c->S[a]] = -1.0;
    follow_nested(c, t, x);
    if ((st = rhs_modes(c, t, x, s->sf[0]))) return st;
    surface_rates(c, t, x, s->sf[0], s->sr);
    for (int a = 0; a < n; a++) s->sh0[a] = s->sr[c->S[a]];
    for (int b = 0; b < n; b++) {
        c->m[c->S[b]] = 1.0;
        follow_nested(c, t, x);
        st = rhs_modes(c, t, x, s->sf[b + 1]);
        c->m[c->S[b]] = -1.0;
        if (st) return st;
        surface_rates(c, t, x, s->sf[b + 1], s->sr);
        for (int a = 0; a < n; a++) s->sH[a * n + b] = s->sr[c->S[a]] - s->sh0[a];
    }
    for (int k = 0; k < NG; k++) if (SNEST[k] && !c->sl[k]) c->m[k] = held[k];
    for (int a = 0; a < n; a++) s->sw[a] = -s->sh0[a];
    if (n == 1) {
        if (!isfinite(s->sH[0])) return ST_SLIDING;
        if (s->sH[0] == 0.0)
            /* the two sides' laws agree (a friction level that is zero now): the motion is
             * theirs; it stays on the surface if its rate is zero, else it leaves to the side
             * it moves to (a weight beyond [0, 1] is the exit event's signal) */
            s->sw[0] = s->sh0[0] == 0.0 ? 0.5 : (s->sh0[0] > 0 ? 2.0 : -1.0);
        else s->sw[0] /= s->sH[0];
    } else {
        if (lu_real(s->sH, s->spiv, n)) return ST_SLIDING;
        lu_solve_real(s->sH, s->spiv, n, s->sw);
    }
    for (int a = 0; a < n; a++) {
        if (!isfinite(s->sw[a])) return ST_SLIDING;
        c->wgt[c->S[a]] = s->sw[a];
    }
    if (f) {
        for (int i = 0; i < NX; i++) {
            double v = s->sf[0][i];
            for (int b = 0; b < n; b++) v += s->sw[b] * (s->sf[b + 1][i] - s->sf[0][i]);
            f[i] = v;
        }
        /* a surface that is one state (a velocity, v - v_belt) is held exactly: the rate of
         * that state is set to what keeps g' = 0, so a stuck contact's velocity does not
         * drift by rounding (and its position stays bit for bit) */
        double coef;
        int any = 0;
        for (int a = 0; a < n; a++) any |= model_saxis(c->S[a], c->p, &coef) >= 0;
        if (any) {
            surface_rates(c, t, x, f, s->sr);
            for (int a = 0; a < n; a++) {
                int i = model_saxis(c->S[a], c->p, &coef);
                if (i >= 0 && coef != 0.0) f[i] -= s->sr[c->S[a]] / coef;
            }
        }
    }
    return ST_OK;
}

/* The field under the held modes, or the sliding motion while the state is on surfaces. */
static int rhs(Ctx *c, double t, const double *x, double *f) {
    if (c->nsl) return slide_solve(c, t, x, f);
    return rhs_modes(c, t, x, f);
}

/* J = df/dx = E^{-1} (dphi/dx - sum_k dE/dx_k f e_k^T); model_jrhs gives the bracket. */
static int jacobian(Ctx *c, double t, const double *x, const double *f, double *J) {
    MODEL_OF(c);
    Scratch *s = c->s;
    if (c->nsl || !HAVE_JACOBIAN) {
        /* the sliding motion's weights depend on x, and a library built for the explicit
         * methods has no analytic Jacobian: forward differences of the field */
        double xp[NXA], fp[NXA];
        memcpy(xp, x, sizeof(double) * NX);
        for (int j = 0; j < NX; j++) {
            double d = 1.4901161193847656e-08 * fmax(1.0, fabs(x[j]));
            xp[j] = x[j] + d;
            int st = rhs(c, t, xp, fp);
            xp[j] = x[j];
            if (st) return st;
            for (int i = 0; i < NX; i++) J[i * NX + j] = (fp[i] - f[i]) / d;
        }
        c->run->njev++;
        return ST_OK;
    }
#if ANALYTIC_JACOBIAN  /* (a model unit without one has no jrhs) */
    memset(s->u, 0, sizeof(double) * (NU + 1));
    eval_inputs(c, t, s->u);
    model_jrhs(t, x, s->u, c->p, c->m, f, J);
    c->run->njev++;
    if (NB > 0) {
        model_phi(t, x, s->u, c->p, c->m, s->phi, s->Eb);
        if (block_factor(MA s->Eb, s->piv) != 0) return ST_SINGULAR;
        for (int j = 0; j < NX; j++) {
            for (int k = 0; k < NB; k++) s->b[k] = J[BIDX[k] * NX + j];
            block_solve(MA s->Eb, s->piv, s->b);
            for (int k = 0; k < NB; k++) J[BIDX[k] * NX + j] = s->b[k];
        }
    }
    for (int i = 0; i < NX * NX; i++)
        if (!isfinite(J[i])) { c->run->saw_nonfinite |= 2; return ST_NONFINITE; }
#else
    (void)s;
#endif
    return ST_OK;
}

/* The switching surfaces g_k and the user events at (t, x), as the model defines them. */
static void eval_surfaces(Ctx *c, double t, const double *x, double *g) {
    MODEL_OF(c);
    if (NG_ALL == 0) return;
    double u[NU + 1];
    eval_inputs(c, t, u);
    model_events(t, x, u, c->p, c->m, g);
}
/* x' of a play operator's input (surface SLINK[k]) at (t, x), along the motion. */
__attribute__((unused))
static double play_rate(Ctx *c, double t, const double *x, int k) {
    MODEL_OF(c);
    if (NG == 0) return 0.0;
    if (rhs(c, t, x, c->s->pf)) return NAN;
    surface_rates(c, t, x, c->s->pf, c->s->pr);
    return c->s->pr[SLINK[k]];
}

/* The event functions located on each step: for a surface the state slides on, its exit
 * function min(w, 1 - w) of the weight (slide_solve), which turns negative where the
 * holding law would need more than one side can give (friction breaking away). */
static void eval_events(Ctx *c, double t, const double *x, double *g) {
    MODEL_OF(c);
    eval_surfaces(c, t, x, g);
    if (NG == 0) return;
    if (c->nsl) {
        int ok = slide_solve(c, t, x, NULL) == ST_OK;
        for (int a = 0; a < c->nsl; a++) {
            int k = c->S[a];
            /* a contact holds while its force pushes (>= 0); any other sliding motion
             * while its weight is within [0, 1] */
            if (SKIND[k] == SK_CONTACT) g[k] = ok ? c->wgt[k] : 1.0;
            /* beyond [0, 1] by more than rounding: a weight exactly at an edge (a push of
             * exactly Fs) holds */
            else g[k] = ok ? fmin(c->wgt[k], 1.0 - c->wgt[k]) + 4 * DBL_EPSILON : 0.5;
        }
    }
    for (int k = 0; k < NG; k++) {
        /* a contact's rate is never crossed; its gap is not watched while it rests on it */
        if (SKIND[k] == SK_CONTACT && !c->sl[k]) g[k] = 1.0;
        if (SKIND[k] == SK_GAP && c->sl[SLINK[k]]) g[k] = 1.0;
        if (SKIND[k] == SK_PLAY) {
            /* held: the input inside the gap; engaged: the input still pushing */
            double xin = g[SLINK[k]], half = 0.5 * model_restitution(k, c->p);
            double d = xin - c->m[2 * NG + k];
            g[k] = c->m[k] == 0.0 ? half * half - d * d : c->m[k] * play_rate(c, t, x, k);
        }
    }
    for (int k = 0; k < NG; k++)
        if (SKIND[k] == SK_FLOOR) {
            double z = g[SLINK[k]], n = c->m[2 * NG + k];
            g[k] = (z - n) * (n + 1 - z);
        }
    for (int k = 0; k < NG; k++) if (SKIND[k] == SK_AUX) g[k] = 1.0;
}

static double rms(MP const double *v, const double *scale) {
    double s = 0.0;
    for (int i = 0; i < NX; i++) { double e = v[i] / scale[i]; s += e * e; }
    return sqrt(s / NXA);
}

/* The error weights atol_i + rtol max(|x_i|, |y_i|) (y may be NULL). */
static void weights(MP const Run *r, const double *x, const double *y, double *scale) {
    for (int i = 0; i < NX; i++) {
        double a = fabs(x[i]);
        if (y) a = fmax(a, fabs(y[i]));
        scale[i] = r->atol[i] + a * r->rtol;
    }
}

/* ---------------------------------------------------------------- recording -------------- */
/* Grow an array to hold `need` items; 0 on success, -1 when memory ran out (the array is
 * then unchanged). */
static int grow(void **ptr, long cap, long need, size_t size) {
    if (need <= cap) return 0;
    long nc = cap ? cap : 64;
    while (nc < need) nc *= 2;
    void *np_ = realloc(*ptr, (size_t)nc * size);
    if (!np_) return -1;
    *ptr = np_; return 0;
}
static long next_cap(long cap, long need) {
    if (need <= cap) return cap;
    long nc = cap ? cap : 64;
    while (nc < need) nc *= 2;
    return nc;
}
/* Append a point to the recorded steps; ST_NOMEM (and nothing recorded) when memory ran
 * out, so that the caller stops with what was recorded rather than skip points. */
/* The modes as the outputs need them (dynsim_signals): m[k] (+-1, 0), or SLIDE_WORD while
 * the state slides on surface k (its weights depend on the point and are solved there). */
#define SLIDE_WORD 2.0  /* NW (codegen.MODE_WORD): the mode, then a held value */
__attribute__((unused)) static void mode_word(const Ctx *c, double *out) {
    MODEL_OF(c);
    for (int k = 0; k < NG; k++) {
        out[NW * k] = c->sl[k] ? SLIDE_WORD : c->m[k];
        out[NW * k + 1] = c->m[2 * NG + k];
    }
}
static int record(const Ctx *c, double t, const double *x) {
    MODEL_OF(c);
    Run *r = c->run;
    if (!r->record_steps) return ST_OK;
    long nc = next_cap(r->cap_rec, r->n_rec + 1);
    if (nc != r->cap_rec) {
        if (grow((void **)&r->ts, r->cap_rec, nc, sizeof(double))) return ST_NOMEM;
        if (grow((void **)&r->xs, r->cap_rec, nc, sizeof(double) * NXA)) return ST_NOMEM;
        if (grow((void **)&r->ms, r->cap_rec, nc, sizeof(double) * NW * NGA)) return ST_NOMEM;
        r->cap_rec = nc;
    }
    r->ts[r->n_rec] = t;
    memcpy(r->xs + r->n_rec * NX, x, sizeof(double) * NX);
    mode_word(c, r->ms + r->n_rec * NW * NG);
    r->n_rec++;
    return ST_OK;
}
static int record_event(MP Run *r, double t, int k, const double *xb, const double *xa) {
    long nc = next_cap(r->cap_ev, r->n_ev + 1);
    if (nc != r->cap_ev) {
        if (grow((void **)&r->ev_t, r->cap_ev, nc, sizeof(double))
            || grow((void **)&r->ev_k, r->cap_ev, nc, sizeof(int))
            || grow((void **)&r->ev_xb, r->cap_ev, nc, sizeof(double) * NXA)
            || grow((void **)&r->ev_xa, r->cap_ev, nc, sizeof(double) * NXA)) return ST_NOMEM;
        r->cap_ev = nc;
    }
    r->ev_t[r->n_ev] = t; r->ev_k[r->n_ev] = k;
    memcpy(r->ev_xb + r->n_ev * NX, xb, sizeof(double) * NX);
    memcpy(r->ev_xa + r->n_ev * NX, xa, sizeof(double) * NX);
    r->n_ev++;
    return ST_OK;
}

/* ---------------------------------------------------------------- explicit RK ------------ */
/* DOP853's error |h| e5 / sqrt((e5 + e3 / 100) NX) where its squared sums underflowed (a
 * state of 1e-158 against atol 1e-12: e3 a subnormal whose hundredth is 0, and 0 / 0):
 * the same quotient with each component divided by the largest first, which it does not
 * change (it is of degree 1 in them); a normal run never comes here. */
static double dop853_tiny_error(MP const Work *w, double h, const double *scale) {
    double big = 0.0;
    for (int i = 0; i < NX; i++) {
        double a5 = 0.0, a3 = 0.0;
        for (int j = 0; j <= 12; j++) { a5 += RK8_E5[j] * w->K[j][i]; a3 += RK8_E3[j] * w->K[j][i]; }
        big = fmax(big, fmax(fabs(a5 / scale[i]), fabs(a3 / scale[i])));
    }
    if (big == 0.0) return 0.0;
    double e5 = 0.0, e3 = 0.0;
    for (int i = 0; i < NX; i++) {
        double a5 = 0.0, a3 = 0.0;
        for (int j = 0; j <= 12; j++) { a5 += RK8_E5[j] * w->K[j][i]; a3 += RK8_E3[j] * w->K[j][i]; }
        a5 = a5 / scale[i] / big; a3 = a3 / scale[i] / big;
        e5 += a5 * a5; e3 += a3 * a3;
    }
    return fabs(h) * big * e5 / sqrt((e5 + 0.01 * e3) * NXA);
}

/* always_inline with a literal `which`: the tableau is resolved at compile time. */
static inline __attribute__((always_inline))
int rk_step(Ctx *c, Work *w, int which, double h, double *y_new, double *f_new, double *err_norm) {
    MODEL_OF(c);
    const int S = METHODS[which].stages;
    double *yy = w->yy, *scale = w->scale;
    for (int i = 0; i < NX; i++) w->K[0][i] = w->f[i];
    for (int s = 1; s < S; s++) {
        for (int i = 0; i < NX; i++) {
            double acc = 0.0;
            for (int j = 0; j < s; j++)
                acc += (which == M_RK45 ? RK5_A[s][j] : RK8_A[s][j]) * w->K[j][i];
            yy[i] = w->x[i] + h * acc;
        }
        if (which == M_RK45 && s == 5) memcpy(w->y6, yy, sizeof(double) * NX);
        /* DOP853's stage 12 (c = 1) for the stiffness test, under auto */
        if (which == M_DOP853 && s == 11 && w->track_stiff) memcpy(w->y6, yy, sizeof(double) * NX);
        int st = rhs(c, w->t + (which == M_RK45 ? RK5_C[s] : RK8_C[s]) * h, yy, w->K[s]);
        if (st) return st;
    }
    for (int i = 0; i < NX; i++) {
        double acc = 0.0;
        for (int j = 0; j < S; j++) acc += (which == M_RK45 ? RK5_B[j] : RK8_B[j]) * w->K[j][i];
        y_new[i] = w->x[i] + h * acc;
    }
    int st = rhs(c, w->t + h, y_new, f_new);
    if (st) return st;
    for (int i = 0; i < NX; i++) w->K[S][i] = f_new[i];
    weights(MA c->run, w->x, y_new, scale);
    if (which == M_RK45) {
        for (int i = 0; i < NX; i++) {
            double acc = 0.0;
            for (int j = 0; j <= S; j++) acc += RK5_E[j] * w->K[j][i];
            w->e[i] = h * acc;
        }
        *err_norm = rms(MA w->e, scale);
    } else {
        double e5 = 0.0, e3 = 0.0;
        for (int i = 0; i < NX; i++) {
            double a5 = 0.0, a3 = 0.0;
            for (int j = 0; j <= S; j++) { a5 += RK8_E5[j] * w->K[j][i]; a3 += RK8_E3[j] * w->K[j][i]; }
            a5 /= scale[i]; a3 /= scale[i];
            e5 += a5 * a5; e3 += a3 * a3;
        }
        double den = (e5 + 0.01 * e3) * NXA;
        if (e5 == 0.0 && e3 == 0.0) *err_norm = 0.0;
        else if (den >= DBL_MIN) *err_norm = fabs(h) * e5 / sqrt(den);
        else *err_norm = dop853_tiny_error(MA w, h, scale);
    }
    if (!isfinite(*err_norm)) return ST_NONFINITE;
    return ST_OK;
}

static int dense8_prepare(Ctx *c, Work *w) {
    MODEL_OF(c);
    if (w->dense8_ready) return ST_OK;
    double h = w->h, *yy = w->yy;
    for (int s = 13; s < 16; s++) {
        for (int i = 0; i < NX; i++) {
            double acc = 0.0;
            for (int j = 0; j < s; j++) acc += RK8_A[s][j] * w->K[j][i];
            yy[i] = w->x_old[i] + h * acc;
        }
        int st = rhs(c, w->t_old + RK8_C[s] * h, yy, w->K[s]);
        w->dense_fev++;
        if (st) return st;
    }
    for (int i = 0; i < NX; i++) {
        double dy = w->x[i] - w->x_old[i];
        w->F8[0][i] = dy;
        w->F8[1][i] = h * w->K[0][i] - dy;
        w->F8[2][i] = 2 * dy - h * (w->f[i] + w->K[0][i]);
        for (int r = 0; r < 4; r++) {
            double acc = 0.0;
            for (int j = 0; j < 16; j++) acc += RK8_D[r][j] * w->K[j][i];
            w->F8[3 + r][i] = h * acc;
        }
    }
    w->dense8_ready = 1;
    return ST_OK;
}

/* State at t_old + theta h on the last accepted step (DOP853: after dense8_prepare). */
static void dense(Work *w, int method, double theta, double *out) {
    MODEL_OF(&w->c);
    if (method == M_RK45) {
        double pw[4] = {theta, theta * theta, theta * theta * theta, theta * theta * theta * theta};
        for (int i = 0; i < NX; i++) {
            double acc = 0.0;
            for (int j = 0; j < 7; j++) {
                double q = 0.0;
                for (int r = 0; r < 4; r++) q += RK5_P[j][r] * pw[r];
                acc += w->K[j][i] * q;
            }
            out[i] = w->x_old[i] + w->h * acc;
        }
    } else if (method == M_DOP853) {
        for (int i = 0; i < NX; i++) {
            double y = 0.0;
            for (int r = 6; r >= 0; r--) {
                y += w->F8[r][i];
                if ((6 - r) % 2 == 0) y *= theta; else y *= 1 - theta;
            }
            out[i] = y + w->x_old[i];
        }
    } else {
        double pw[3] = {theta, theta * theta, theta * theta * theta};
        for (int i = 0; i < NX; i++)
            out[i] = w->x_old[i] + w->Q[0][i] * pw[0] + w->Q[1][i] * pw[1] + w->Q[2][i] * pw[2];
    }
}

/* ---------------------------------------------------------------- Radau IIA -------------- */
static int radau_lu(Work *w, double h) {
    MODEL_OF(&w->c);
    const double complex muc_h = (RAD_MUC_RE + I * RAD_MUC_IM) / h;
    const double mur_h = RAD_MUR / h;
    if (JBAND) {
        /* the band (JSPARSE: the filled pattern) of mu/h I - J in the order JPERM; the
         * entries outside it are zero in the model's Jacobian (a sliding motion's
         * difference quotients may hold more: then this is a modified Newton matrix, whose
         * iteration still converges to the stage equations or fails, and the step is
         * retried smaller) */
        w->igr = 1.0 / mur_h; w->igc = 1.0 / muc_h;
        if (JSPARSE) {
            for (int i = 0; i < NBAND; i++) {
                long row = (long)JPERM[i] * NX;
                for (int q = SRP[i]; q < SRP[i + 1]; q++) {
                    int j = SCI[q], p = JRED ? RPOS_OF[j] : -1;
                    double e = (i == j) ? 1.0 : 0.0, a = w->J[row + JPERM[j]];
                    double ap = p >= 0 ? w->J[row + p] : 0.0;
                    w->LUr[q] = mur_h * e - a - ap * w->igr;
                    w->LUc[q] = muc_h * e - a - ap * w->igc;
                }
            }
        } else {
            memset(w->LUr, 0, sizeof(double) * LU_SIZE);
            memset(w->LUc, 0, sizeof(double complex) * LU_SIZE);
            for (int j = 0; j < NBAND; j++) {
                int lo = j - JKU > 0 ? j - JKU : 0, hi = j + JKL < NBAND - 1 ? j + JKL : NBAND - 1;
                /* K = gamma I - J_QQ - J_QP Pi / gamma: column j also takes the column of
                 * the position p whose velocity is state JPERM[j] (RPOS_OF) */
                int p = JRED ? RPOS_OF[j] : -1;
                for (int i = lo; i <= hi; i++) {
                    long row = (long)JPERM[i] * NX;
                    double e = (i == j) ? 1.0 : 0.0, a = w->J[row + JPERM[j]];
                    double ap = p >= 0 ? w->J[row + p] : 0.0;
                    w->LUr[(long)j * LDAB + KV + i - j] = mur_h * e - a - ap * w->igr;
                    w->LUc[(long)j * LDAB + KV + i - j] = muc_h * e - a - ap * w->igc;
                }
            }
        }
        if (struct_lu_real(MA w->LUr, w->pivr, &w->kvr)
            || struct_lu_cplx(MA w->LUc, w->pivc, &w->kvc))
            return ST_SINGULAR;
    } else {
        for (int i = 0; i < NX; i++)
            for (int j = 0; j < NX; j++) {
                double e = (i == j) ? 1.0 : 0.0;
                w->LUr[i * NX + j] = mur_h * e - w->J[i * NX + j];
                w->LUc[i * NX + j] = muc_h * e - w->J[i * NX + j];
            }
        if (lu_real(w->LUr, w->pivr, NX) || lu_cplx(w->LUc, w->pivc, NX)) return ST_SINGULAR;
    }
    w->lu_valid = 1;
    return ST_OK;
}

/* b <- (mu_r/h I - J)^-1 b and b <- (mu_c/h I - J)^-1 b with the factors of radau_lu; one
 * body for the real and the complex system (its factors, pivots, bandwidth, buffer, h/mu).
 * JBAND: K z_Q = r_Q + J_QP r_P / gamma, then z_p = (r_p + z_v) / gamma (see radau_lu) */
#define RADAU_SOLVE(NAME, T, LU, PIV, KVU, BUF, IG, BAND_SOLVE, DENSE_SOLVE)                \
static void NAME(Work *w, T *b) {                                                          \
    MODEL_OF(&w->c);                                                                       \
    if (!JBAND) { DENSE_SOLVE(w->LU, w->PIV, NX, b); return; }                             \
    for (int i = 0; i < NBAND; i++) w->BUF[i] = b[JPERM[i]];                               \
    for (int e = 0; e < NJQP; e++)                                                         \
        w->BUF[JQP_R[e]] += w->J[(long)JQP_S[e] * NX + JQP_C[e]] * b[JQP_C[e]] * w->IG;    \
    BAND_SOLVE(MA w->LU, w->PIV, w->KVU, w->BUF);                                          \
    for (int i = 0; i < NBAND; i++) b[JPERM[i]] = w->BUF[i];                               \
    for (int k = 0; k < JRED; k++) b[RPOS[k]] = (b[RPOS[k]] + b[RVEL[k]]) * w->IG;         \
}
RADAU_SOLVE(radau_solve_real, double, LUr, pivr, kvr, pr, igr, struct_solve_real, lu_solve_real)
RADAU_SOLVE(radau_solve_cplx, double complex, LUc, pivc, kvc, pc, igc, struct_solve_cplx,
            lu_solve_cplx)

static int radau_newton(Ctx *c, Work *w, double h, const double *scale, double tol, int *n_iter, double *rate_out) {
    MODEL_OF(c);
#ifdef DYNSIM_RUNTIME
    double *const *W = w->W, *const *F = w->F;
#else
    double (*W)[NXA] = w->W, (*F)[NXA] = w->F;
#endif
    double *yy = w->yy, *fr = w->fr;
    double complex *fc = w->fc;
    double dWn_old = -1.0, rate = -1.0;
    /* mu/h once: a complex divided by h in the loop is a call of __divdc3 per state */
    const double complex muc_h = (RAD_MUC_RE + I * RAD_MUC_IM) / h;
    const double mur_h = RAD_MUR / h;
    const double complex t0c = RAD_TI[1][0] + I * RAD_TI[2][0], t1c = RAD_TI[1][1] + I * RAD_TI[2][1],
                         t2c = RAD_TI[1][2] + I * RAD_TI[2][2];
    for (int i = 0; i < NX; i++)
        for (int r = 0; r < 3; r++) W[r][i] = RAD_TI[r][0] * w->Z[0][i] + RAD_TI[r][1] * w->Z[1][i] + RAD_TI[r][2] * w->Z[2][i];
    int converged = 0, k;
    for (k = 0; k < RAD_MAXIT; k++) {
        int bad = 0;
        for (int r = 0; r < 3 && !bad; r++) {
            for (int i = 0; i < NX; i++) yy[i] = w->x[i] + w->Z[r][i];
            if (rhs(c, w->t + RAD_C[r] * h, yy, F[r])) bad = 1;
        }
        if (bad) break;
        for (int i = 0; i < NX; i++) {
            fr[i] = RAD_TI[0][0] * F[0][i] + RAD_TI[0][1] * F[1][i] + RAD_TI[0][2] * F[2][i] - mur_h * W[0][i];
            fc[i] = t0c * F[0][i] + t1c * F[1][i] + t2c * F[2][i] - muc_h * (W[1][i] + I * W[2][i]);
        }
        radau_solve_real(w, fr);
        radau_solve_cplx(w, fc);
        double s = 0.0;
        for (int i = 0; i < NX; i++) {
            double a = fr[i] / scale[i], b = creal(fc[i]) / scale[i], d = cimag(fc[i]) / scale[i];
            s += a * a + b * b + d * d;
        }
        double dWn = sqrt(s / (3.0 * NXA));
        if (dWn_old >= 0) rate = dWn / dWn_old;
        if (rate >= 0 && (rate >= 1 || pow(rate, RAD_MAXIT - k) / (1 - rate) * dWn > tol)) break;
        for (int i = 0; i < NX; i++) { W[0][i] += fr[i]; W[1][i] += creal(fc[i]); W[2][i] += cimag(fc[i]); }
        for (int i = 0; i < NX; i++)
            for (int r = 0; r < 3; r++) w->Z[r][i] = RAD_T[r][0] * W[0][i] + RAD_T[r][1] * W[1][i] + RAD_T[r][2] * W[2][i];
        if (dWn == 0 || (rate >= 0 && rate / (1 - rate) * dWn < tol)) { converged = 1; break; }
        dWn_old = dWn;
    }
    *n_iter = k + 1; *rate_out = rate;
    return converged;
}

static double predict_factor(Work *w, double h_abs, double err) {
    double mult = 1.0;
    if (w->have_old && err != 0.0) mult = h_abs / w->h_abs_old * pow(w->err_old / err, 0.25);
    double f = (mult < 1.0 ? mult : 1.0);
    return err == 0.0 ? 10.0 : f * pow(err, -0.25);
}

/* Accept a step: (t, x, f) -> (t_new, y_new, f_new), the old point kept for dense output. */
static void advance(Work *w, double h, double t_new) {
    MODEL_OF(&w->c);
    w->t_old = w->t; w->h = h;
    memcpy(w->x_old, w->x, sizeof(double) * NX);
    w->t = t_new;
    memcpy(w->x, w->y_new, sizeof(double) * NX); memcpy(w->f, w->f_new, sizeof(double) * NX);
}

/* One accepted Radau step from (w->t, w->x) of size at most h_abs toward t_stop. */
static int radau_step(Ctx *c, Work *w, double t_stop, double min_step) {
    MODEL_OF(c);
    Run *r = c->run;
    double h_abs = w->h_abs, *y_new = w->y_new, *f_new = w->f_new, *scale = w->scale;
    double *ZE = w->ZE, *err = w->e, *yy = w->yy, *ff = w->ff, err_norm = 0.0;
    int rejected = 0, n_iter = 0; double rate = -1.0;
    double tol = fmax(10 * DBL_EPSILON / r->rtol, fmin(0.03, pow(r->rtol, 0.5)));
    const double h_ctrl = w->h_abs;  /* the controller's size, before any cut */
    for (;;) {
        double h = h_abs, t_new = w->t + h;
        int cut = t_new >= t_stop;  /* the step ends the segment: its size is not the
                                       controller's, and a piece below min_step is fine */
        if (cut) { t_new = t_stop; h = t_new - w->t; h_abs = h; }
        else if (h_abs < min_step) return ST_SMALL_STEP;
        if (w->have_sol) {
            for (int s = 0; s < 3; s++) {
                double theta = (w->t + h * RAD_C[s] - w->t_old) / w->h;
                dense(w, M_RADAU, theta, yy);
                for (int i = 0; i < NX; i++) w->Z[s][i] = yy[i] - w->x[i];
            }
        } else for (int s = 0; s < 3; s++) memset(w->Z[s], 0, sizeof(double) * NXA);
        weights(MA r, w->x, NULL, scale);
        int converged = 0;
        for (;;) {
            /* a singular Newton matrix (mu/h I - J) is not a singular mass matrix: the step
             * is retried smaller, like one whose Newton iteration diverged */
            if (!w->lu_valid) { r->nlu++; if (radau_lu(w, h)) { converged = 0; break; } }
            converged = radau_newton(c, w, h, scale, tol, &n_iter, &rate);
            w->nit += n_iter;
            if (converged || w->current_jac) break;
            int st = jacobian(c, w->t, w->x, w->f, w->J); if (st) return st;
            w->current_jac = 1; w->lu_valid = 0;
        }
        if (!converged) { h_abs *= 0.5; w->lu_valid = 0; r->nrej++; continue; }
        for (int i = 0; i < NX; i++) {
            y_new[i] = w->x[i] + w->Z[2][i];
            ZE[i] = (RAD_E[0] * w->Z[0][i] + RAD_E[1] * w->Z[1][i] + RAD_E[2] * w->Z[2][i]) / h;
            err[i] = w->f[i] + ZE[i];
        }
        radau_solve_real(w, err);
        weights(MA r, w->x, y_new, scale);
        err_norm = rms(MA err, scale);
        double safety = 0.9 * (2 * RAD_MAXIT + 1) / (double)(2 * RAD_MAXIT + n_iter);
        if (rejected && err_norm > 1) {
            for (int i = 0; i < NX; i++) yy[i] = w->x[i] + err[i];
            if (rhs(c, w->t, yy, ff) == ST_OK) {
                for (int i = 0; i < NX; i++) err[i] = ff[i] + ZE[i];
                radau_solve_real(w, err);
                err_norm = rms(MA err, scale);
            }
        }
        if (!isfinite(err_norm) || err_norm > 1) {
            double fac = isfinite(err_norm) ? predict_factor(w, h_abs, err_norm) : 0.2;
            h_abs *= fmax(0.2, safety * fac);
            w->lu_valid = 0; rejected = 1; r->nrej++;
            continue;
        }
        int st = rhs(c, t_new, y_new, f_new);
        if (st == ST_NONFINITE) { h_abs *= 0.5; w->lu_valid = 0; rejected = 1; r->nrej++; continue; }
        if (st) return st;
        int recompute_jac = n_iter > 2 && rate > 1e-3;
        double factor = fmin(10.0, safety * predict_factor(w, h_abs, err_norm));
        if (!recompute_jac && factor < 1.2) factor = 1.0; else w->lu_valid = 0;
        w->h_abs_old = h_abs; w->err_old = err_norm; w->have_old = 1;
        advance(w, h, t_new);
        for (int i = 0; i < NX; i++)
            for (int q = 0; q < 3; q++)
                w->Q[q][i] = w->Z[0][i] * RAD_P[0][q] + w->Z[1][i] * RAD_P[1][q] + w->Z[2][i] * RAD_P[2][q];
        w->have_sol = 1;
        if (recompute_jac) {
            st = jacobian(c, w->t, w->x, w->f, w->J); if (st) return st;
            w->current_jac = 1; w->lu_valid = 0;
        } else w->current_jac = 0;
        w->h_abs = h_abs * factor;
        /* a cut step says little of the next size: keep the controller's */
        if (cut && !rejected) w->h_abs = fmax(w->h_abs, h_ctrl);
        return ST_OK;
    }
}

/* One accepted explicit step. Sets *stiff when Hairer's test says so (RK45 under auto). */
static inline __attribute__((always_inline))
int rk_accept_step(Ctx *c, Work *w, int which, double t_stop, double min_step, int *stiff) {
    MODEL_OF(c);
    Run *r = c->run;
    double h_abs = w->h_abs, *y_new = w->y_new, *f_new = w->f_new, err = 0.0;
    const double expo = -1.0 / (METHODS[which].error_order + 1);
    const double h_ctrl = w->h_abs;  /* the controller's size, before any cut */
    int rejected = 0;
    for (;;) {
        double h = h_abs, t_new = w->t + h;
        int cut = t_new >= t_stop;  /* the step ends the segment: its size is not the
                                       controller's, and a piece below min_step is fine */
        if (cut) { t_new = t_stop; h = t_new - w->t; h_abs = h; }
        else if (h_abs < min_step) return ST_SMALL_STEP;
        int st = rk_step(c, w, which, h, y_new, f_new, &err);
        if (st == ST_NONFINITE) { h_abs *= 0.2; rejected = 1; r->nrej++; continue; }
        if (st) return st;
        if (err < 1.0) {
            double factor = err == 0.0 ? 10.0 : fmin(10.0, 0.9 * pow(err, expo));
            if (rejected) factor = fmin(1.0, factor);
            if (stiff) {
                /* the last stage and the solution are both at t + h: their difference
                 * quotient estimates |lambda| along the error (Hairer's dopri5, dop853) */
                const int last = which == M_RK45 ? 5 : 11;
                double num = 0.0, den = 0.0;
                for (int i = 0; i < NX; i++) {
                    double a = f_new[i] - w->K[last][i], b = y_new[i] - w->y6[i];
                    num += a * a; den += b * b;
                }
                if (den > 0.0 && h * sqrt(num / den) > (which == M_RK45 ? STIFF_LIMIT
                                                                        : STIFF_LIMIT8)) {
                    w->nonstiff_count = 0;
                    if (++w->stiff_count >= STIFF_STEPS) *stiff = 1;
                } else if (++w->nonstiff_count >= NONSTIFF_RESET) w->stiff_count = 0;
            }
            advance(w, h, t_new);
            w->dense8_ready = 0;
            w->h_abs = h_abs * factor;
            if (cut && !rejected) w->h_abs = fmax(w->h_abs, h_ctrl);  /* see radau_step */
            return ST_OK;
        }
        h_abs *= fmax(0.2, 0.9 * pow(err, expo));
        rejected = 1; r->nrej++;
    }
}

/* Hairer's starting step (SciPy's select_initial_step) for a method whose error estimate
 * has order `order`. */
static double initial_step(Ctx *c, Work *w, int order, double span) {
    MODEL_OF(c);
    Run *r = c->run;
    if (r->h0 > 0) return fmin(r->h0, span);
    double *scale = w->scale, *y1 = w->yy, *f1 = w->ff, *df = w->e, d0, d1, d2, h0;
    weights(MA r, w->x, NULL, scale);
    d0 = rms(MA w->x, scale); d1 = rms(MA w->f, scale);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, span);
    for (int i = 0; i < NX; i++) y1[i] = w->x[i] + h0 * w->f[i];
    if (rhs(c, w->t + h0, y1, f1) != ST_OK) return fmin(1e-6, span);
    for (int i = 0; i < NX; i++) df[i] = f1[i] - w->f[i];
    d2 = rms(MA df, scale) / h0;
    double h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 1.0 / (order + 1));
    return fmin(fmin(100 * h0, h1), span);
}

/* A piece of segment shorter than the smallest resolvable step (an input edge an ulp
 * after another): one Euler step, exact to rounding over so short a time, with dense
 * output set to the straight line for whichever method runs. Implicit stages would divide
 * by h, which may be denormal there. */
static int tiny_step(Ctx *c, Work *w, double t_new) {
    MODEL_OF(c);
    double h = t_new - w->t;
    for (int i = 0; i < NX; i++) w->y_new[i] = w->x[i] + h * w->f[i];
    int st = rhs(c, t_new, w->y_new, w->f_new);
    if (st) return st;
    for (int j = 0; j < 7; j++) memcpy(w->K[j], w->f, sizeof(double) * NX);
    advance(w, h, t_new);
    for (int i = 0; i < NX; i++) {
        double dy = w->x[i] - w->x_old[i];
        for (int r = 0; r < 7; r++) w->F8[r][i] = r == 0 ? dy : 0.0;
        w->Q[0][i] = dy; w->Q[1][i] = 0.0; w->Q[2][i] = 0.0;
    }
    w->dense8_ready = 1; w->have_sol = 0; w->lu_valid = 0;
    return ST_OK;
}

/* ---------------------------------------------------------------- events ---------------- */
static int crossed(double a, double b, int dir) {
    if (dir >= 0 && a < 0 && b >= 0) return 1;
    if (dir <= 0 && a > 0 && b <= 0) return 1;
    return 0;
}
static double g_at(Ctx *c, Work *w, int method, int k, double theta) {
    MODEL_OF(c);
    double g[NGA];
    dense(w, method, theta, w->yy);
    eval_events(c, w->t_old + theta * w->h, w->yy, g);
    return g[k];
}
/* Earliest crossing on the last step: theta in (0, 1], or -1 if none; *side is the sign
 * of the function before that crossing.
 * g is sampled at quarter steps on the dense output as well as at both ends, so that a
 * surface crossed twice within one step (a ball thrown up that lands again) is not
 * missed, and a function that starts at zero (its event just handled) counts only once it
 * has left zero. */
static double locate(Ctx *c, Work *w, int method, int *which, double *side) {
    MODEL_OF(c);
    double best = 2.0; *which = -1; *side = 0.0;
    static const double TH[5] = {0.0, 0.25, 0.5, 0.75, 1.0};
    double G[5][NGA];
    memcpy(G[0], w->g_old, sizeof(G[0])); memcpy(G[4], w->g_new, sizeof(G[4]));
    for (int j = 1; j < 4; j++) {
        dense(w, method, TH[j], w->yy);
        eval_events(c, w->t_old + TH[j] * w->h, w->yy, G[j]);
    }
    for (int k = 0; k < NG_ALL; k++) {
        int dir = k < NG ? (SKIND[k] == SK_GAP || SKIND[k] == SK_PLAY || SKIND[k] == SK_FLOOR
                            ? -1 : 0)
                         : c->run->ev_dir[k - NG];
        int seg = -1, armed = k == w->armed_k;
        /* a surface held at its mode 0 (the state rests on it, see set_modes) switches as
         * soon as the state leaves it: the mode-0 law holds on the surface only */
        int held = k < NG && SKIND[k] == SK_PLAIN && c->m[k] == 0.0;
        for (int j = 0; j < 4; j++)
            /* the first sample of the event just handled is rearm's stand-in: only a move
             * strictly past zero from it is a new crossing (not staying at zero) */
            if ((crossed(G[j][k], G[j + 1][k], dir) && !(armed && j == 0 && G[1][k] == 0.0))
                || (held && G[j][k] == 0.0 && G[j + 1][k] != 0.0)) {
                seg = j; break;
            }
        if (seg < 0) continue;
        double a = TH[seg], b = TH[seg + 1], ga = G[seg][k], gb = G[seg + 1][k];
        double before = ga > 0 ? 1.0 : -1.0;
        double ttol = 4 * DBL_EPSILON * fmax(fabs(w->t), 1.0) / fmax(w->h, DBL_MIN);
        if (held && ga == 0.0) {
            /* the last instant on the surface, by bisection; the state then goes to the
             * side of gb, so it counts as coming from the other one (rearm's sliding test:
             * the new mode's law pushing it straight back means it sticks) */
            if (a >= best) continue;
            for (int it = 0; it < 200 && (b - a) > ttol; it++) {
                double m = 0.5 * (a + b), gm = g_at(c, w, method, k, m);
                if (gm == 0.0) a = m; else { b = m; gb = gm; }
            }
            if (b < best) { best = b; *which = k; *side = gb > 0 ? -1.0 : 1.0; }
            continue;
        }
        if (armed && seg == 0) {
            /* g_old of the event just handled stands for its value at the probe time
             * (rearm): search after it, where that value is g's own */
            double th = (w->armed_t - w->t_old) / w->h;
            if (th > 0 && th < b) a = th;
        }
        if (a >= best) continue;
        int illinois = 0;
        for (int it = 0; it < 200 && (b - a) > ttol; it++) {
            double m = (a * gb - b * ga) / (gb - ga);
            if (!(m > a && m < b)) m = 0.5 * (a + b);
            double gm = g_at(c, w, method, k, m);
            if ((gm < 0) == (ga < 0) && gm != 0.0) {
                a = m; ga = gm;
                if (illinois == -1) gb *= 0.5;
                illinois = -1;
            } else {
                b = m; gb = gm;
                if (illinois == 1) ga *= 0.5;
                illinois = 1;
            }
        }
        /* on a tie a user event wins over a switching surface (k >= NG come later): a
         * terminal event placed on a surface must stop the run there */
        if (b < best || (b == best && k >= NG)) { best = b; *which = k; *side = before; }
    }
    return *which >= 0 ? best : -1.0;
}

/* Adds surface k to the sliding set (or takes it out): its flag, its place in S. */
__attribute__((unused)) static void slide_on(Ctx *c, int k) {
    MODEL_OF(c);
    if (c->sl[k]) return;
    c->sl[k] = 1; c->S[c->nsl++] = k; c->m[k] = -1.0; c->m[NG + k] = 1.0;
}
__attribute__((unused)) static void slide_off(Ctx *c, int k, double mode) {
    MODEL_OF(c);
    if (c->sl[k]) {
        int j = 0;
        for (int a = 0; a < c->nsl; a++) if (c->S[a] != k) c->S[j++] = c->S[a];
        c->nsl = j; c->sl[k] = 0;
    }
    c->m[k] = mode; c->m[NG + k] = mode == 0.0 ? 1.0 : 0.0;
}

/* The mode of a surface k that the state is on at (t, x), decided as Filippov and
 * Modelica do, from the rates r^- and r^+ of g_k under the laws of its two sides (each
 * evaluated on the surface, Eq(g_k, 0) true; the other sliding surfaces held):
 *  - r^+ > 0 and r^- < 0 (a repelling surface): the model's own value on the surface
 *    decides, the mode-0 law (m = 0: sign(0) = 0, Heaviside(0, h0) = h0, x >= 0 true and
 *    x > 0 false, see codegen): the side its rate leaves to, or m = 0 held if that rate is 0;
 *  - exactly one side's law carries the state off into its own side: that mode;
 *  - both push it back (r^- > 0 > r^+): it slides on the surface (slide_solve), a friction
 *    contact sticks;
 *  - both rates 0: the laws agree on the surface to first order; m = 0 is held (it
 *    switches as soon as the state leaves the surface, see locate); one rate 0 and the
 *    other pushing back: the tangent side's mode.
 * Returns nonzero when the motion cannot be decided (a sliding motion whose weights have
 * no solution). fbuf: NX of scratch. */
__attribute__((unused)) static int decide_surface(Ctx *c, double t, const double *x, int k, double *fbuf) {
    MODEL_OF(c);
    if (NG > 0) {
        double r[NGA], rate[2];
        slide_off(c, k, 1.0);
        c->m[NG + k] = 1.0;
        double held[NGA];
        memcpy(held, c->m, sizeof(double) * NG);
        for (int side = 0; side < 2; side++) {
            c->m[k] = side ? 1.0 : -1.0;
            follow_nested(c, t, x);
            int st = rhs(c, t, x, fbuf);
            if (st) { rate[side] = NAN; continue; }
            surface_rates(c, t, x, fbuf, r);
            rate[side] = r[k];
        }
        for (int j = 0; j < NG; j++) if (SNEST[j] && j != k && !c->sl[j]) c->m[j] = held[j];
        double rm = rate[0], rp = rate[1];
        if (!isfinite(rm) || !isfinite(rp)) {
            /* a law that cannot be evaluated on the surface: the model's own value decides */
            c->m[k] = 0.0;
            if (rhs(c, t, x, fbuf)) return 1;
            surface_rates(c, t, x, fbuf, r);
            slide_off(c, k, r[k] > 0 ? 1.0 : (r[k] < 0 ? -1.0 : 0.0));
            return 0;
        }
        if (rp > 0 && rm < 0) {
            c->m[k] = 0.0;
            if (rhs(c, t, x, fbuf) == ST_OK) surface_rates(c, t, x, fbuf, r); else r[k] = 1.0;
            slide_off(c, k, r[k] > 0 ? 1.0 : (r[k] < 0 ? -1.0 : 0.0));
        } else if (rp > 0) slide_off(c, k, 1.0);
        else if (rm < 0) slide_off(c, k, -1.0);
        else if (rm > 0 && rp < 0) {
            slide_on(c, k);
            if (slide_solve(c, t, x, NULL)) { slide_off(c, k, 0.0); return 1; }
        } else if (rm == 0.0 && rp == 0.0) slide_off(c, k, 0.0);
        else {
            /* one side tangent, the other pushing back: the edge of the sliding set (a push of
             * exactly the static level holds the contact: |F| <= Fs) */
            slide_on(c, k);
            if (slide_solve(c, t, x, NULL)) { slide_off(c, k, rm == 0.0 ? -1.0 : 1.0); }
        }
        return 0;
    } else {
        (void)c; (void)t; (void)x; (void)k; (void)fbuf;
        return 0;
    }
}

/* After a mode changed: the plain surfaces that hold modes inside them (the sign of a
 * saturation, a Max of a sign) jumped with it, so each nested surface's mode follows its
 * sign under the modes it holds (repeated for deeper nesting); one exactly at zero takes
 * the model's own value there, sign(0), held until the state leaves. */
static void follow_nested(Ctx *c, double t, const double *x) {
    MODEL_OF(c);
    if (NG > 0 && ANY_NESTED) {
        double g[NGA];
        for (int pass = 0; pass < NG; pass++) {
            int changed = 0;
            eval_surfaces(c, t, x, g);
            for (int k = 0; k < NG; k++) {
                if (!SNEST[k] || c->sl[k]) continue;
                /* exactly zero under the modes inside it (a Max at its floor, a dead zone):
                 * the model's own value there, sign(0) = 0, held until the state leaves */
                double mode = g[k] > 0 ? 1.0 : (g[k] < 0 ? -1.0 : 0.0);
                if (mode != c->m[k]) {
                    c->m[k] = mode; c->m[NG + k] = mode == 0.0 ? 1.0 : 0.0; changed = 1;
                }
            }
            if (!changed) break;
        }
    } else {
        (void)c; (void)t; (void)x;
    }
}

/* A closing impact on contact gap kg at (t, xb): Newton's restitution law with the
 * impulse along the contact's own force direction (Brogliato, Nonsmooth Mechanics, ch. 4):
 * with d = f(force 1) - f(force 0), the velocity change a unit impulse makes (M^-1 J^T in
 * the velocity rows, 0 in the positions), and G = v(xb + d) - v(xb) = J M^-1 J^T (the gap
 * rate v is linear in the velocities), xa = xb + P d with P = -(1 + e) v / G, so that the
 * gap's rate becomes -e v. When the next flight would be over before the run can resolve
 * it (the bounces of an e < 1 contact accumulate: the remaining flights last
 * 2 e |v| / (|a| (1 - e)) for a closing acceleration a), or e = 0, the impact is plastic
 * (the rate becomes 0) and the state rests on the contact while its force pushes: the
 * Zeno accumulation of bounces ends in resting contact (listed at the accumulation time
 * t + 2 e |v| / (|a| (1 - e)), c->rest_at; the run rests from t: the skipped bounces are
 * within its error tolerance). Returns 1 when it rests, 0 when
 * it bounces, or a negative status. xa must hold xb on entry. */
#define REST_TIME 1e-9  /* relative: flights shorter than this fraction of t are resting */
/* The gap's resolution at x: how much the run's error tolerance (atol_i + rtol |x_i| in
 * each state) moves surface k. The global error of a run is a small multiple of it: a
 * bounce 10 times lower cannot be integrated, and a gap short of zero by 100 times it,
 * after an impact or a reset, is closed (on the surface) rather than inside the stop. */
__attribute__((unused))
static double gap_tolerance(Ctx *c, double t, const double *x, int k, double *probe) {
    MODEL_OF(c);
    double g0[NGA], g1[NGA], tol = 0.0;
    eval_surfaces(c, t, x, g0);
    memcpy(probe, x, sizeof(double) * NX);
    for (int i = 0; i < NX; i++) {
        double d = c->run->atol[i] + c->run->rtol * fabs(x[i]);
        probe[i] = x[i] + d;
        eval_surfaces(c, t, probe, g1);
        probe[i] = x[i];
        tol += fabs(g1[k] - g0[k]);
    }
    return tol;
}
__attribute__((unused))
static int impact(Ctx *c, double t, const double *xb, double *xa, int kg, double *fbuf,
                  double *dbuf) {
    MODEL_OF(c);
    if (NG > 0) {
        int kv = SLINK[kg];
        double g[NGA], gp[NGA], r[NGA];
        double e = model_restitution(kg, c->p);
        if (!(e >= 0.0 && e <= 1.0)) return ST_RESTITUTION;
        eval_surfaces(c, t, xb, g);
        double v = g[kv];
        /* the impulse meets inertia alone: bounded forces (a stuck friction contact's) transmit
         * none, so the direction is taken with every sliding motion released */
        int nsl = c->nsl;
        c->nsl = 0;
        slide_off(c, kv, 1.0);
        c->nsl = 0;
        int st = rhs(c, t, xb, dbuf);
        slide_off(c, kv, -1.0);
        c->nsl = 0;
        if (!st) st = rhs(c, t, xb, fbuf);
        c->nsl = nsl;
        if (st) return st;
        surface_rates(c, t, xb, fbuf, r);
        double a = r[kv];  /* the gap's acceleration in free flight */
        for (int i = 0; i < NX; i++) dbuf[i] -= fbuf[i];
        for (int i = 0; i < NX; i++) fbuf[i] = xb[i] + dbuf[i];
        eval_surfaces(c, t, fbuf, gp);
        double G = gp[kv] - v;
        if (!(G > 0) || !isfinite(G)) return ST_SLIDING;
        if (!(v < 0)) return 0;  /* touching, not closing */
        double remaining = a < 0 ? 2 * e * fabs(v) / (fabs(a) * (1 - e)) : INFINITY;
        c->flight = a < 0 ? 2 * e * fabs(v) / fabs(a) : INFINITY;  /* the next flight's length */
        /* the next bounce's height e^2 v^2 / (2 |a|) below the gap's resolution cannot be
         * integrated (the run would only see its error): it is resting too */
        double height = a < 0 ? e * e * v * v / (2 * fabs(a)) : INFINITY;
        int rest = e == 0.0 || (e < 1.0 && (remaining <= REST_TIME * fmax(1.0, fabs(t))
                                            || height <= 10 * gap_tolerance(c, t, xb, kg, fbuf)));
        double P = -(1 + (rest ? 0.0 : e)) * v / G;
        /* the accumulation time: the bounces skipped last as long as their geometric series */
        c->rest_at = t + (e > 0.0 && isfinite(remaining) ? remaining : 0.0);
        for (int i = 0; i < NX; i++) xa[i] = xb[i] + P * dbuf[i];
        /* exactly on the contact where the gap is one state (h - lower): the located crossing
         * leaves it a rounding error inside, from which the next flight would start */
        double coef;
        int ax = model_saxis(kg, c->p, &coef);
        if (ax >= 0 && coef != 0.0) {
            eval_surfaces(c, t, xa, gp);
            xa[ax] -= gp[kg] / coef;
        }
        if (!rest) return 0;
        slide_on(c, kv);
        if (slide_solve(c, t, xa, NULL) || !(c->wgt[kv] >= 0.0)) { slide_off(c, kv, -1.0); return 0; }
        return 1;
    } else {
        (void)c; (void)t; (void)xb; (void)xa; (void)kg; (void)fbuf; (void)dbuf;
        return 0;
    }
}

/* Modes from the signs of the surfaces at (t, x); a surface that is exactly zero there,
 * or that the state was sliding on (held on it, whatever rounding left in g), is decided
 * by decide_surface. Returns nonzero when a motion cannot be decided (the report names
 * the surface). fbuf is NX of scratch. */
/* The ideal diodes' held modes made consistent at t (after one of them, `keep`, switched
 * at a crossing, or at the start: keep = -1), other diodes as complementarity asks with
 * the modes just set: a blocking diode whose voltage v - Vf is above 0, or at 0 to the
 * run's resolution and rising, conducts; a conducting one whose current is below 0, or
 * at 0 and not rising while its blocking voltage would be at most 0, blocks. A bridge's
 * diodes switch in pairs: the first of a pair is the crossing, its partner follows here
 * at the same instant (its voltage or current is 0 there, by the circuit's symmetry). */
static void settle_diodes(Ctx *c, double t, const double *x, double *fbuf, int keep) {
    MODEL_OF(c);
    if (NG > 0) {
        int done[NGA];  /* each diode changes once here: at a double zero (a turn-off,
                         * current and voltage both 0) the rates are rounding */
        memset(done, 0, sizeof(done));
        for (int pass = 0; pass < 2 * NG; pass++) {
            int changed = 0;
            for (int k = 0; k < NG; k++) {
                if (SKIND[k] != SK_DIODE || k == keep || done[k]) continue;
                double g[NGA], sr[NGA];
                eval_surfaces(c, t, x, g);
                double tol = 100 * gap_tolerance(c, t, x, k, fbuf), rate = 0.0;
                if (fabs(g[k]) <= tol && rhs(c, t, x, fbuf) == ST_OK) {
                    surface_rates(c, t, x, fbuf, sr);
                    rate = sr[k];
                }
                int flip = 0;
                if (c->m[k] < 0) flip = g[k] > tol || (g[k] >= -tol && rate > 0);
                else if (g[k] < -tol) flip = 1;
                else if (g[k] <= tol && rate <= 0) {
                    c->m[k] = -1.0;
                    eval_surfaces(c, t, x, g);
                    flip = g[k] <= 100 * gap_tolerance(c, t, x, k, fbuf);
                    c->m[k] = 1.0;
                }
                if (flip) {
                    c->m[k] = -c->m[k]; changed = 1; done[k] = 1;
                    if (t > c->t0) (void)record_event(MA c->run, t, k, x, x);  /* (a switch) */
                }
            }
            if (!changed) break;
        }
    } else {
        (void)c; (void)t; (void)x; (void)fbuf; (void)keep;
    }
}

static int set_modes(Ctx *c, double t, const double *x, double *fbuf) {
    MODEL_OF(c);
    double g[NGA];
    int was[NGA], before[NGA], undecided = 0;
    for (int k = 0; k < NG; k++) was[k] = before[k] = c->sl[k];
    /* the plain surfaces' modes from their signs first, then the nested ones under them */
    eval_surfaces(c, t, x, g);
    for (int k = 0; k < NG; k++)
        if (SKIND[k] == SK_PLAIN && !was[k] && !SNEST[k] && g[k] != 0.0)
            slide_off(c, k, g[k] > 0 ? 1.0 : -1.0);
    follow_nested(c, t, x);
    eval_surfaces(c, t, x, g);
    double rate[NGA];  /* the contacts' gap rates, as evaluated (g is overwritten below) */
    memcpy(rate, g, sizeof(rate));
    /* a surface the state slid on stays a candidate only while it is zero to the run's
     * resolution: a reset or an input jump that moved it off (a kick to a stuck block, a
     * belt speed step) ends the sliding motion, and its sign decides */
    for (int k = 0; k < NG; k++) {
        if (!was[k] || SKIND[k] == SK_CONTACT) continue;
        if (fabs(g[k]) > 100 * gap_tolerance(c, t, x, k, fbuf)) {
            slide_off(c, k, g[k] > 0 ? 1.0 : -1.0);
            was[k] = 0;
        }
    }
    /* the ideal diodes first, by complementarity to the run's resolution (settle_diodes):
     * a diode blocking with v - Vf > 0 beyond it (at the start, after a reset) would have
     * its capacitor charge at once, an impulse the ideal diode cannot carry: the run stops */
    for (int k = 0; k < NG; k++)
        if (SKIND[k] == SK_DIODE && c->m[k] < 0 && g[k] > 100 * gap_tolerance(c, t, x, k, fbuf)) {
            (void)record_event(MA c->run, t, k, x, x);
            return 2;
        }
    settle_diodes(c, t, x, fbuf, -1);
    for (int k = 0; k < NG; k++) {
        if (SKIND[k] == SK_CONTACT) { was[k] = 0; g[k] = 1.0; continue; }  /* with its gap */
        if (SKIND[k] == SK_AUX) { was[k] = 0; g[k] = 1.0; continue; }
        if (SKIND[k] == SK_FLOOR) {
            /* n = floor(z); on an integer, the side z moves to (its right limit) */
            double z = rate[SLINK[k]], n = floor(z);
            if (z == n && play_rate(c, t, x, k) < 0) n -= 1.0;
            c->m[2 * NG + k] = n; c->m[NG + k] = 0.0; was[k] = 0; g[k] = 1.0;
            continue;
        }
        if (SKIND[k] == SK_PLAY) {
            double xin = rate[SLINK[k]], half = 0.5 * model_restitution(k, c->p);
            double *mem = &c->m[2 * NG + k];
            if (c->m[k] != 0.0) {
                /* engaged: it stays so while the input pushes on that edge */
                *mem = xin - c->m[k] * half;
                if (!(c->m[k] * play_rate(c, t, x, k) > 0)) c->m[k] = 0.0;
            } else {
                /* held: an input beyond the gap (a jump, the start) drags the output */
                if (xin - *mem > half) *mem = xin - half;
                else if (xin - *mem < -half) *mem = xin + half;
                double d = xin - *mem, tol = 4 * DBL_EPSILON * (fabs(xin) + half);
                if (fabs(d) >= half - tol && d * play_rate(c, t, x, k) > 0)
                    c->m[k] = d > 0 ? 1.0 : -1.0;
            }
            c->m[NG + k] = 0.0; was[k] = 0; g[k] = 1.0;
            continue;
        }
        if (SKIND[k] == SK_GAP) {
            int kv = SLINK[k], resting = c->sl[kv];
            slide_off(c, k, 1.0);
            was[k] = 0;
            /* resting ends where a reset moved the state off the contact (thrown up) */
            if (resting && (fabs(rate[kv]) > 100 * gap_tolerance(c, t, x, kv, fbuf)
                            || g[k] > 100 * gap_tolerance(c, t, x, k, fbuf))) {
                slide_off(c, kv, -1.0);
                resting = 0;
            }
            /* after an impact or a reset the gap is zero to rounding (the crossing is
             * located to the time resolution): only beyond that is the state inside */
            double gv = rate[kv];
            if (t > c->t0 && g[k] < 0 && g[k] >= -100 * gap_tolerance(c, t, x, k, fbuf))
                g[k] = 0.0;
            if (!resting && g[k] < 0) {
                (void)record_event(MA c->run, t, k, x, x);
                return 2;  /* the state is beyond the stop */
            }
            if (resting || (g[k] == 0.0 && gv == 0.0)) {
                /* resting on it: held while the contact force that holds it pushes */
                slide_off(c, kv, -1.0);
                slide_on(c, kv);
                if (slide_solve(c, t, x, NULL) || !(c->wgt[kv] >= 0.0)) slide_off(c, kv, -1.0);
            } else if (g[k] == 0.0 && gv < 0) {
                (void)record_event(MA c->run, t, k, x, x);
                return 2;  /* moving into the stop from its surface */
            } else slide_off(c, kv, -1.0);
            g[k] = 1.0;
            continue;
        }
        if (SKIND[k] == SK_DIODE) {  /* its mode: settle_diodes, above */
            c->m[NG + k] = 0.0;
            was[k] = 0; g[k] = 1.0;
            continue;
        }
        if (SKIND[k] == SK_HYST) {
            /* the memory holds unless the input is beyond the threshold of the other side
             * (low while z < on, high while z >= off) */
            if ((c->m[k] < 0 && g[k] >= 0) || (c->m[k] > 0 && g[k] < 0)) c->m[k] = -c->m[k];
            else if (c->m[k] > 0 && g[k] == 0.0) {
                /* high, exactly at off: low as soon as the input falls below it */
                double sr[NGA];
                if (rhs(c, t, x, fbuf) == ST_OK) {
                    surface_rates(c, t, x, fbuf, sr);
                    if (sr[k] < 0) c->m[k] = -1.0;
                }
            }
            c->m[NG + k] = 0.0;
            was[k] = 0; g[k] = 1.0;
            continue;
        }
        if (!was[k] && g[k] != 0.0) slide_off(c, k, g[k] > 0 ? 1.0 : -1.0);
    }
    /* a surface with modes inside it (the sign of a saturation) is evaluated again with
     * the modes just set, until they agree */
    for (int pass = 0; pass < NG; pass++) {
        double g2[NGA];
        int changed = 0;
        eval_surfaces(c, t, x, g2);
        for (int k = 0; k < NG; k++) {
            if (SKIND[k] != SK_PLAIN || was[k] || g[k] == 0.0) continue;
            if (g2[k] != g[k]) {
                g[k] = g2[k];
                if (g2[k] != 0.0) slide_off(c, k, g2[k] > 0 ? 1.0 : -1.0);
                changed = 1;
            }
        }
        if (!changed) break;
    }
    for (int k = 0; k < NG; k++) {
        if (!was[k] && g[k] != 0.0) continue;
        if (decide_surface(c, t, x, k, fbuf)) {
            undecided = 1;
            (void)record_event(MA c->run, t, k, x, x);  /* names the surface in the report */
        }
    }
    settle_diodes(c, t, x, fbuf, -1);
    /* sliding motions begun or ended here (at an input jump, after a reset) are listed */
    if (t > c->t0)
        for (int k = 0; k < NG; k++)
            if (before[k] != c->sl[k])
                (void)record_event(MA c->run, t, k + NG_ALL + (before[k] ? NG : 0), x, x);
    return undecided;
}

/* After event k fired at (w->t, w->x) and the run restarted there (g_old = g after the
 * event, at the new state): the side of zero that function starts the next step from, so
 * that its next crossing is seen and this one is not seen twice.
 * A reset that moved g itself off the surface (integrate-and-fire: v = 1 reset to v = 0,
 * g = v - 1 = -1) leaves g's own value as its side: g_old stays what restart computed, and
 * the next crossing is the flow's own business. "Off the surface" means beyond the time
 * resolution of the run: the flow would take longer than T_RES ulps-worth of t to carry g
 * back to zero. Otherwise (g unchanged by the event: a switching surface, a reset of other
 * states, a ball's velocity; or reset onto the surface, or within rounding of it) the state
 * sits on the surface, and its side is the one the motion leaves to, judged from the change
 * of g along a short first-order probe. When the probe shows no change beyond rounding, the
 * motion stays on the surface to first order: if the event's reset moved the state (a ball
 * stopped dead on the floor: h = 0, h' = 0), the side it came from, so that leaving the
 * surface again -- falling through the floor -- is a new crossing and not lost; if nothing
 * was reset, the crossing is complete and the function counts as past zero.
 * g_before: g at the event point before its reset; reset_moved: the reset changed x. */
#define T_RES (64 * DBL_EPSILON)
/* A held mode's surface (SK_HYST, SK_DIODE) counts from the side its mode holds: g >= 0 while high,
 * g < 0 while low, whatever its value, so that only a crossing out of the mode is seen.
 * A relay's two thresholds keep its value there anyway; an ideal diode's conduction
 * (codegen: its current while conducting, its voltage while blocking) meets both at
 * once where it turns off into a capacitor that followed the source, whose voltage is
 * then v - Vf = 0 to the integration error of that capacitor's state: of either sign. */
static void own_side(Ctx *c, Work *w, int k) {
    MODEL_OF(c);
    if (k >= NG || !HELD_MODE(k)) return;  /* (k >= NG: a user event) */
    if (c->m[k] > 0 && !(w->g_old[k] > 0)) w->g_old[k] = DBL_MIN;
    if (c->m[k] < 0 && !(w->g_old[k] < 0)) w->g_old[k] = -DBL_MIN;
}
static int rearm(Ctx *c, Work *w, int k, double came_from, double g_before, int reset_moved) {
    MODEL_OF(c);
    double d = 1e-6 * fmax(w->h, 1e-12), gg[NGA];
    for (int i = 0; i < NX; i++) w->probe[i] = w->x[i] + d * w->f[i];
    eval_events(c, w->t + d, w->probe, gg);
    double g0 = w->g_old[k], gp = gg[k], change = gp - g0;
    double noise = 16 * DBL_EPSILON * fmax(fabs(g0), fabs(gp));
    double t_res = T_RES * fmax(fabs(w->t), 1.0);
    /* |g0| / (|change| / d): the time the flow needs to bring g back to zero */
    if (g0 != g_before && g0 != 0.0 && !(fabs(g0) * d <= fabs(change) * t_res)) {
        w->armed_k = -1;
        own_side(c, w, k);
        return 0;
    }
    double side = fabs(change) > noise ? (change > 0 ? 1.0 : -1.0)
                                       : (reset_moved ? came_from : -came_from);
    /* g_old[k] now stands for g at the probe time t + d: the probe's value when it is on
     * that side, else the smallest value on it (the root lies at the probe time then) */
    w->g_old[k] = (gp > 0) == (side > 0) && gp != 0 ? gp : side * fmax(fabs(gp), DBL_MIN);
    own_side(c, w, k);
    w->armed_k = k; w->armed_t = w->t + d;
    /* nonzero: the motion went back to the side it came from, clearly (not to rounding) */
    return fabs(change) > noise && side == came_from;
}

/* User event j fires at t on the state x: its reset applied to x (w->probe keeps the state
 * before it), the event recorded, and *terminal set if it ends the run. */
static int fire_user_event(Ctx *c, Work *w, int j, double t, double *x, int *terminal) {
    MODEL_OF(c);
    double u[NU + 1];
    memcpy(w->probe, x, sizeof(double) * NX);
    eval_inputs(c, t, u);
    model_reset(j - NG, t, x, u, c->p, c->m);
    *terminal |= c->run->ev_terminal[j - NG];
    return record_event(MA c->run, t, j, w->probe, x);
}

/* ---------------------------------------------------------------- driver ---------------- */
static int restart(Ctx *c, Work *w) {
    MODEL_OF(c);
    int st = rhs(c, w->t, w->x, w->f);
    if (st) return st;
    w->have_sol = 0; w->lu_valid = 0; w->current_jac = 0; w->have_old = 0; w->dense8_ready = 0;
    eval_events(c, w->t, w->x, w->g_old);
    /* a sliding motion that starts on the edge of its set (a push of exactly Fs: weight 1)
     * leaves it as soon as the weight goes beyond: its exit function counts as positive */
    for (int k = 0; k < NG; k++)
        if (c->sl[k] && w->g_old[k] == 0.0) w->g_old[k] = DBL_MIN;
    for (int k = 0; k < NG; k++) own_side(c, w, k);
    return ST_OK;
}

/* A sampled (discrete) controller's clock (NSAMPLE > 0, from codegen): the instants
 * k SAMPLE_DT, each the product of k and the period, never a running sum, so that the
 * millionth sample is as exact as the first (no drift). At each, model_sample updates the
 * held states from the state and the inputs' right limits there, and integration restarts
 * (the held values act as inputs that jump). */
static void next_sample(Ctx *c, double t) {
    MODEL_OF(c);
    if (NSAMPLE > 0) {
        double k = floor(t / SAMPLE_DT) + 1.0;
        while (k * SAMPLE_DT <= t) k += 1.0;
        while (k > 0.0 && (k - 1.0) * SAMPLE_DT > t) k -= 1.0;
        c->sample_t = k * SAMPLE_DT;
    } else {
        (void)t; c->sample_t = INFINITY;
    }
}

/* The input segment that starts at t: it ends at the first breakpoint or sample instant
 * after t (or t1). */
static void enter_segment(Ctx *c, const Run *r, long *ib, double t, double t1) {
    while (*ib < r->n_breaks && r->breaks[*ib] <= t) (*ib)++;
    c->seg_end = (*ib < r->n_breaks && r->breaks[*ib] < t1) ? r->breaks[*ib] : t1;
    if (c->sample_t < c->seg_end) c->seg_end = c->sample_t;
    c->ts = t + 0.5 * (c->seg_end - t);
}

/* x <- the sampled update at the sample instant w->t (see next_sample), recorded. */
static int apply_sample(Ctx *c, Work *w) {
    MODEL_OF(c);
    if (NSAMPLE > 0) {
        double u[NU + 1], xn[NXA];
        eval_inputs(c, w->t, u);
        model_sample(w->t, w->x, u, c->p, c->m, xn);
        for (int i = 0; i < NX; i++) if (!isfinite(xn[i])) return ST_NONFINITE;
        memcpy(w->x, xn, sizeof(double) * NX);
        c->run->n_samples++;
        return record(c, w->t, w->x);
    } else {
        (void)c; (void)w;
        return ST_OK;
    }
}

/* Modes from the surfaces' signs at the current point (at the start, and after an input
 * jump, which can carry a surface across zero with it); nonzero when the state sticks to
 * a surface (see set_modes). */
static int read_modes(Ctx *c, Work *w) {
    MODEL_OF(c);
    if (NG > 0) {
        return set_modes(c, w->t, w->x, w->ff);
    } else {
        (void)c; (void)w;
        return 0;
    }
}

static int modes_status(int rc) {
    return rc == 2 ? ST_OUTSIDE : (rc ? ST_SLIDING : ST_OK);
}

static void fail(Run *r, Work *w, int status) {
    MODEL_OF(&w->c);
    r->status = status; r->t_fail = w->t;
    if (r->x_fail) memcpy(r->x_fail, w->x, sizeof(double) * NX);
}

/* User events that fall on the end of the run, t1, to the time resolution: g short of zero
 * by less than the flow covers in T_RES ulps-worth of t, heading for its crossing (in the
 * event's direction). Whether rounding leaves g(t1) a hair before or after zero depends on
 * the method; an exact crossing at t1 is listed (and its reset applied) by the loop, so
 * these are too, whatever the method. The one just handled at t1 is not listed twice. */
static void end_events(Ctx *c, Work *w) {
    MODEL_OF(c);
    if (NEV > 0) {
        Run *r = c->run;
        double g[NGA], gp[NGA], d = 1e-6 * fmax(w->h, 1e-12);
        double t_res = T_RES * fmax(fabs(w->t), 1.0);
        eval_events(c, w->t, w->x, g);
        for (int i = 0; i < NX; i++) w->probe[i] = w->x[i] + d * w->f[i];
        eval_events(c, w->t + d, w->probe, gp);
        memcpy(w->xa, w->x, sizeof(double) * NX);
        int terminal = 0, any = 0;
        for (int k = NG; k < NG_ALL; k++) {
            int dir = r->ev_dir[k - NG];
            double gk = g[k], change = gp[k] - gk;
            if (k == w->armed_k || gk == 0.0 || (gk > 0) == (change > 0) || change == 0.0) continue;
            if (!(fabs(gk) * d <= fabs(change) * t_res)) continue;
            if (dir != 0 && (dir > 0) != (gk < 0)) continue;
            double u[NU + 1];
            memcpy(w->xb, w->xa, sizeof(double) * NX);
            eval_inputs(c, w->t, u);
            model_reset(k - NG, w->t, w->xa, u, c->p, c->m);
            if (record_event(MA r, w->t, k, w->xb, w->xa)) { fail(r, w, ST_NOMEM); return; }
            terminal |= r->ev_terminal[k - NG]; any = 1;
        }
        if (any && memcmp(w->xa, w->x, sizeof(double) * NX) != 0) {
            memcpy(w->x, w->xa, sizeof(double) * NX);
            if (record(c, w->t, w->x)) { fail(r, w, ST_NOMEM); return; }
        }
        if (terminal) { r->status = ST_TERMINAL; r->t_fail = w->t; }
    } else {
        (void)c; (void)w;
    }
}

/* ---------------------------------------------------------------- auto ------------------ */
/* The work done so far, in right-hand-side evaluations: every evaluation counts 1, a
 * Jacobian, a factorization of Radau's two Newton matrices (real and complex) and a
 * Newton iteration's two solves and stage transforms count their floating-point
 * operations over AUTO_FEV_FLOPS, a rough size of one evaluation; an explicit method's
 * evaluations count its stage sums too (auto_decide). The constants of a Newton iteration
 * (80 per state, 1300) are fitted to the measured cost of Radau's steps against RK45's
 * evaluations on HIRES (8 states) and BRUSS (500, band), 2026-12-25. A model, not a
 * clock: auto's choices are the same on every run. */
#define AUTO_FEV_FLOPS (10.0 * NX + 50.0)
/* (JBAND && JSPARSE: the sparse LU's; JBAND: the band's; else dense) */
#define AUTO_LU_FLOPS (JBAND && JSPARSE ? 10.0 * SNNZ * ((double)SNNZ / NBAND)              \
                       : JBAND ? 10.0 * NBAND * JKL * (JKL + JKU + 1.0)                    \
                       : 10.0 / 3.0 * NX * NX * (double)NX)
#define AUTO_SOLVE_FLOPS (JBAND && JSPARSE ? 10.0 * SNNZ + 80.0 * NX + 1300.0               \
                          : JBAND ? 10.0 * NBAND * (2.0 * JKL + JKU + 1.0) + 80.0 * NX + 1300.0 \
                          : 10.0 * NX * (double)NX + 80.0 * NX + 1300.0)
#define AUTO_JAC_FLOPS (0.5 * NX * (double)NX + 2.0 * AUTO_FEV_FLOPS)  /* NX^2: memset, scan */
static double auto_work(const Run *r, const Work *w) {
    MODEL_OF(&w->c);
    /* the steps, never the output: a run's steps do not depend on its t_eval */
    return (double)(r->nfev - w->dense_fev) + (r->njev * AUTO_JAC_FLOPS + r->nlu * AUTO_LU_FLOPS
                              + w->nit * AUTO_SOLVE_FLOPS) / AUTO_FEV_FLOPS;
}

/* Progress per work of the running method: time advanced over work, last AUTO_WIN steps. */
static double auto_rate(const Work *w) {
    double h = 0.0, k = 0.0;
    for (int i = 0; i < AUTO_WIN; i++) { h += w->a_h[i]; k += w->a_w[i]; }
    return k > 0.0 ? h / k : 0.0;
}

static int record_switch(Run *r, double t, int method) {
    long nc = next_cap(r->cap_sw, r->n_sw + 1);
    if (nc != r->cap_sw) {
        if (grow((void **)&r->sw_t, r->cap_sw, nc, sizeof(double))
            || grow((void **)&r->sw_m, r->cap_sw, nc, sizeof(int))) return ST_NOMEM;
        r->cap_sw = nc;
    }
    r->sw_t[r->n_sw] = t; r->sw_m[r->n_sw] = method; r->n_sw++;
    return ST_OK;
}

/* auto: the method `to` takes over at (w->t, w->x, w->f) with next step size h. Radau
 * keeps the Jacobian of its last stretch when it comes back from a lost trial of the
 * explicit method (a stale one is refreshed by radau_step when Newton is slow). */
static int auto_switch(Ctx *c, Work *w, int *method, int to, double h) {
    Run *r = c->run;
    *method = to; r->method_used = to;
    if (to == M_RADAU && !isfinite(r->t_switch)) r->t_switch = w->t;
    w->a_steps = 0; w->a_work = 0.0;
    memset(w->a_h, 0, sizeof(w->a_h)); memset(w->a_w, 0, sizeof(w->a_w));
    w->h_abs = h;
    int st = record_switch(r, w->t, to);
    if (to == M_RADAU) {
        /* back from a lost trial, Radau resumes with its Jacobian, factorizations and
         * step-size history (the step size is the one it had proposed); the stages'
         * starting guess is gone (the explicit steps overwrote the last step's record) */
        w->have_sol = 0;
        if (!st && !w->have_jac) {
            w->lu_valid = 0; w->have_old = 0;
            st = jacobian(c, w->t, w->x, w->f, w->J);
            w->current_jac = 1; w->have_jac = 1;
        } else w->current_jac = 0;
    } else { w->dense8_ready = 0; w->stiff_count = 0; w->nonstiff_count = 0; }
    return st;
}

/* auto, after each accepted step: book the step's size and work; end a trial whose
 * AUTO_TRIAL steps are done (the trial method stays if it advanced AUTO_MARGIN further per
 * work than the method before it, else that method comes back and the next trial from it
 * waits twice as long), or start one when Hairer's test fired (`stiff`, explicit method;
 * a trial the test asked for and lost makes the next one wait for twice its work,
 * doubling), when the running method's work since its last trial passed its budget, or
 * when its progress per work fell to a third of what the method that last gave way to it
 * (or beat it) showed then. Returns the method to switch to, or -1. */
static int auto_decide(Run *r, Work *w, int method, int stiff, double *h_next) {
    MODEL_OF(&w->c);
    double now = auto_work(r, w), dw = now - w->a_mark;
    w->a_mark = now;
    if (method != M_RADAU) dw *= 1.0 + METHODS[method].stages * NX / AUTO_FEV_FLOPS;
    int k = (int)(w->a_steps % AUTO_WIN);
    w->a_h[k] = w->h; w->a_w[k] = dw;
    w->a_steps++; w->a_work += dw;
    int from = method == M_RADAU ? 1 : 0, other = from ? w->a_explicit : M_RADAU;
    if (w->a_steps < AUTO_WIN) return -1;
    /* a trial on a budget that is behind by 3x after AUTO_WIN steps ends there (Radau on a
     * non-stiff problem, the explicit method on a stiff one) */
    int hopeless = w->a_trial == 1 && auto_rate(w) < w->a_rate_before / 3.0;
    if (w->a_trial && w->a_steps < AUTO_TRIAL && !hopeless) return -1;
    if (w->a_trial) {
        /* the trial must win by AUTO_MARGIN: a hand-over costs a new start (Radau's
         * Jacobian, factorizations and step-size growth) */
        int lost = auto_rate(w) < AUTO_MARGIN * w->a_rate_before, back = w->a_prev == M_RADAU;
        int by_stiff = w->a_trial == 2;
        w->a_trial = 0;
        /* the method that gave way is tried again, once, should the one kept fall to a
         * third of the progress per work it showed (the problem's time scale changed) */
        w->a_regret = lost ? auto_rate(w) : w->a_rate_before;
        if (!lost) {
            if (from == 0) w->have_jac = 0;  /* explicit from now on: Radau's J grows old */
            w->a_work = 0.0;
            return -1;
        }
        if (by_stiff) w->a_wait_stiff = 2.0 * fmax(w->a_wait_stiff, 2.0 * w->a_work);
        else w->a_wait[back] = 2.0 * fmax(w->a_wait[back], AUTO_BUDGET * w->a_work);
        *h_next = w->a_h_prev;
        return w->a_prev;
    }
    int by_stiff = stiff && !from && w->a_work >= w->a_wait_stiff;
    int regret = w->a_regret > 0.0 && auto_rate(w) < w->a_regret / 3.0;
    if (by_stiff || regret || w->a_work >= w->a_wait[from]) {
        w->a_regret = 0.0;
        w->a_trial = by_stiff ? 2 : 1; w->a_prev = method; w->a_h_prev = w->h_abs;
        w->a_rate_before = auto_rate(w);
        *h_next = w->h_abs;
        return other;
    }
    return -1;
}

/* The events of one accepted step: ev_k the first one located in it (-1: none), at theta
 * of the step, time te (the step's end when none), its surface coming from the side
 * came_from; the surface's value just before it (g_before) and the side a sliding motion
 * left by (leave_side); the event re-armed at the start of the step (was_armed); and
 * whether the explicit method found the step stiff (auto). */
typedef struct {
    int ev_k, fired, was_armed, stiff;
    double theta, came_from, g_before, leave_side, te;
} Step;

/* Zeno detection: events in a row with shrinking or tiny gaps, the last one's time and
 * the gap before it */
typedef struct { long run; double last_ev, last_gap; } Zeno;

/* The Work of a run from x at t0: auto's budgets, the model's context, the relays'
 * documented start and the play operators' initial outputs. */
static void init_work(Run *r, Work *w, double t0, const double *x, int automatic,
                      int explicit_m) {
    MODEL_OF(&w->c);
    /* auto: the first trial of Radau waits for AUTO_BUDGET x the work of a trial of it (a
     * Jacobian, one factorization per step, ~3 Newton iterations of 3 evaluations), the
     * first of the explicit method for AUTO_BUDGET x two steps' evaluations per step */
    w->a_wait[0] = AUTO_BUDGET * ((AUTO_JAC_FLOPS + AUTO_TRIAL * (AUTO_LU_FLOPS
                   + 3.0 * AUTO_SOLVE_FLOPS)) / AUTO_FEV_FLOPS + AUTO_TRIAL * 10.0);
    w->a_wait[1] = AUTO_BUDGET * 2 * AUTO_TRIAL * METHODS[explicit_m].stages;
    w->a_explicit = explicit_m; w->track_stiff = automatic;
    Ctx *c = &w->c;
    c->p = r->p; c->sp = r->sp; c->cb = r->cb; c->run = r; c->s = &w->s;
    w->t = t0; memcpy(w->x, x, sizeof(double) * NX); w->armed_k = -1;
    for (int k = 0; k < NG; k++) {
        c->m[k] = MINIT[k];  /* the relays' documented start */
        c->m[2 * NG + k] = SKIND[k] == SK_PLAY ? model_memory0(k, c->p) : 0.0;
    }
    c->t0 = t0;
}

/* A run that starts on a contact moving into it begins with that impact. */
static int start_impacts(Ctx *c, Work *w, double t0) {
    MODEL_OF(c);
    int st = ST_OK;
    if (NG > 0) {
        Run *r = c->run;
        for (int k = 0; k < NG && !st; k++) {
            if (SKIND[k] != SK_GAP) continue;
            double g0[NGA];
            eval_surfaces(c, t0, w->x, g0);
            if (g0[k] != 0.0 || !(g0[SLINK[k]] < 0)) continue;
            memcpy(w->xb, w->x, sizeof(double) * NX);
            memcpy(w->xa, w->x, sizeof(double) * NX);
            int rk = impact(c, t0, w->xb, w->xa, k, w->ff, w->probe);
            if (rk < 0) st = rk;
            else {
                st = record_event(MA r, t0, k, w->xb, w->xa);
                if (!st && rk) st = record_event(MA r, c->rest_at, SLINK[k] + NG_ALL, w->xa, w->xa);
                memcpy(w->x, w->xa, sizeof(double) * NX);
            }
        }
    } else {
        (void)c; (void)w; (void)t0;
    }
    return st;
}

/* The state at t0, before the first step: the controller's sample when t0 is a sample
 * instant, the impacts the run starts with, the events that fire at the start, and the
 * modes read there; the status. */
static int start_state(Ctx *c, Work *w, double t0) {
    MODEL_OF(c);
    Run *r = c->run;
    if (NSAMPLE > 0) {
        /* the controller acts at the start when t0 is a sample instant (t0 = 0), with the
         * inputs' right limits there */
        if (floor(t0 / SAMPLE_DT + 0.5) * SAMPLE_DT == t0) {
            double u0[NU + 1], xn[NXA];
            eval_inputs(c, t0, u0);
            model_sample(t0, w->x, u0, c->p, c->m, xn);
            memcpy(w->x, xn, sizeof(double) * NX);
            r->n_samples++;
        }
    }
    int st = start_impacts(c, w, t0);
    /* an event that fires at the start where its function is positive there (a switch
     * closed from t0 joins its capacitors): recorded where its reset moves the state */
    if (NEV > 0 && !st) {
        double g0[NGA];
        eval_events(c, t0, w->x, g0);
        for (int j = NG; j < NG_ALL && !st; j++) {
            if (!EV_START[j - NG] || !(g0[j] > 0)) continue;
            double u0[NU + 1];
            memcpy(w->probe, w->x, sizeof(double) * NX);
            eval_inputs(c, t0, u0);
            model_reset(j - NG, t0, w->x, u0, c->p, c->m);
            if (memcmp(w->probe, w->x, sizeof(double) * NX) != 0)
                st = record_event(MA r, t0, j, w->probe, w->x);
        }
    }
    if (!st) st = modes_status(read_modes(c, w));
    return st;
}

/* The integration restarted at the current point (see restart), with a fresh Jacobian for
 * Radau. */
static int restart_method(Ctx *c, Work *w, int method) {
    int st = restart(c, w);
    if (!st && method == M_RADAU) { st = jacobian(c, w->t, w->x, w->f, w->J); w->current_jac = 1; }
    return st;
}

/* One accepted step of the method, within the current segment, and the first event it
 * crosses located (s). Nonzero when the run stops here (failed). */
static int step_and_locate(Ctx *c, Work *w, int method, int automatic, double min_step, Step *s) {
    MODEL_OF(c);
    Run *r = c->run;
    if (r->hmax > 0) w->h_abs = fmin(w->h_abs, r->hmax);
    int st;
    if (c->seg_end - w->t < min_step) st = tiny_step(c, w, c->seg_end);
    else if (method == M_RADAU) st = radau_step(c, w, c->seg_end, min_step);
    else if (method == M_RK45) st = rk_accept_step(c, w, M_RK45, c->seg_end, min_step, automatic ? &s->stiff : NULL);
    else st = rk_accept_step(c, w, M_DOP853, c->seg_end, min_step, automatic ? &s->stiff : NULL);
    if (st) { fail(r, w, st); return 1; }
    r->nsteps++;
    r->t_now = w->t;
    if (NG_ALL > 0) {
        eval_events(c, w->t, w->x, w->g_new);
        if (method == M_DOP853) { st = dense8_prepare(c, w); if (st) { fail(r, w, st); return 1; } }
        s->theta = locate(c, w, method, &s->ev_k, &s->came_from);
    }
    s->was_armed = w->armed_k;
    w->armed_k = -1;
    s->te = s->ev_k >= 0 ? w->t_old + s->theta * w->h : w->t;
    if (s->ev_k >= 0 && s->theta >= 1.0) s->te = w->t;
    s->fired = s->ev_k >= 0;
    return 0;
}

/* Dense output at the requested times up to t_end (the end of this step, or its event);
 * *ie the next requested time. Nonzero when the run stops here (failed). */
static int dense_output(Ctx *c, Work *w, int method, double t_end, long *ie) {
    MODEL_OF(c);
    Run *r = c->run;
    if (*ie < r->n_eval && r->t_eval[*ie] <= t_end) {
        if (method == M_DOP853) { int st = dense8_prepare(c, w); if (st) { fail(r, w, st); return 1; } }
        while (*ie < r->n_eval && r->t_eval[*ie] <= t_end) {
            double th = (r->t_eval[*ie] - w->t_old) / w->h;
            if (r->t_eval[*ie] == w->t) memcpy(r->x_eval + *ie * NX, w->x, sizeof(double) * NX);
            else dense(w, method, th, r->x_eval + *ie * NX);
            if (r->m_eval) mode_word(c, r->m_eval + *ie * NW * NG);
            (*ie)++;
        }
    }
    r->n_eval_done = *ie;
    return 0;
}

/* The end of a sliding motion (a friction contact breaking away): the side whose law the
 * weight reached, which now carries the state off. */
static int slide_end(Ctx *c, Work *w, Step *s, int st) {
    MODEL_OF(c);
    int k = s->ev_k;
    double *xb = w->xb, *xa = w->xa, te = s->te;
    if (SKIND[k] == SK_CONTACT) s->leave_side = -1.0;  /* lift-off: free */
    else if (slide_solve(c, te, xb, NULL) == ST_OK)
        s->leave_side = c->wgt[k] > 0.5 ? 1.0 : -1.0;
    else s->leave_side = 1.0;
    slide_off(c, k, s->leave_side);
    double gr[NGA];
    eval_surfaces(c, te, xb, gr);
    s->g_before = gr[k];  /* the surface itself again, for rearm */
    if (!st) st = record_event(MA c->run, te, k + NG_ALL + NG, xb, xa);
    return st;
}

/* A play operator's event: the input takes up the gap (held -> engaged on that side), or
 * turns while engaged (-> held at the output it had). */
static int play_event(Ctx *c, Work *w, const Step *s, int st) {
    MODEL_OF(c);
    int k = s->ev_k;
    double gr[NGA];
    eval_surfaces(c, s->te, w->xb, gr);
    double xin = gr[SLINK[k]], half = 0.5 * model_restitution(k, c->p);
    if (c->m[k] == 0.0) c->m[k] = xin - c->m[2 * NG + k] > 0 ? 1.0 : -1.0;
    else { c->m[2 * NG + k] = xin - c->m[k] * half; c->m[k] = 0.0; }
    if (!st) st = record_event(MA c->run, s->te, k, w->xb, w->xa);
    return st;
}

/* A held integer's event: z reached n (going down: n - 1) or n + 1 (going up). *halted
 * when the run stops here (failed). */
static int floor_event(Ctx *c, Work *w, const Step *s, int st, int *halted) {
    MODEL_OF(c);
    int k = s->ev_k;
    double *xb = w->xb, te = s->te;
    double gr[NGA];
    eval_surfaces(c, te, xb, gr);
    double z = gr[SLINK[k]], n = c->m[2 * NG + k];
    int down = fabs(z - n) < fabs(z - n - 1);
    c->m[2 * NG + k] = down ? n - 1 : n + 1;
    if (!st) st = record_event(MA c->run, te, k, xb, w->xa);
    /* the new integer's law must carry z on across the edge; if it pushes it
     * straight back, both sides push z onto the integer (a sliding motion on a
     * quantizer's edge), which a held integer cannot follow: stop, named */
    double zr = play_rate(c, te, xb, k);
    if (!st && (down ? zr > 0 : zr < 0)) {
        w->t = te; memcpy(w->x, xb, sizeof(double) * NX);
        fail(c->run, w, ST_SLIDING); *halted = 1;
    }
    return st;
}

/* A contact's gap closing: its impact, and those of the other gaps that close at the same
 * instant. *halted when the run stops here (failed). */
static int gap_event(Ctx *c, Work *w, const Step *s, int st, int *halted) {
    MODEL_OF(c);
    Run *r = c->run;
    int k = s->ev_k;
    double *xb = w->xb, *xa = w->xa, te = s->te;
    int rest = impact(c, te, xb, xa, k, w->ff, w->probe);
    /* the other gaps that close at the same instant (two balls dropped
     * together): their impacts too, each on the state the previous left */
    for (int j = 0; j < NG && rest >= 0; j++) {
        if (j == k || SKIND[j] != SK_GAP || c->sl[SLINK[j]]) continue;
        double gj[NGA];
        eval_surfaces(c, te, xa, gj);
        if (!(gj[j] <= 100 * gap_tolerance(c, te, xa, j, w->ff)) || !(gj[SLINK[j]] < 0))
            continue;
        memcpy(w->yy, xa, sizeof(double) * NX);
        int rj = impact(c, te, w->yy, xa, j, w->ff, w->probe);
        if (rj < 0) { rest = rj; break; }
        if (!st) st = record_event(MA r, te, j, w->yy, xa);
        if (!st && rj) st = record_event(MA r, c->rest_at, SLINK[j] + NG_ALL, xa, xa);
    }
    if (rest < 0) {
        (void)record_event(MA r, te, k, xb, xb);
        w->t = te; memcpy(w->x, xb, sizeof(double) * NX);  /* at the impact */
        fail(r, w, rest); *halted = 1;
        return st;
    }
    if (!st) st = record_event(MA r, te, k, xb, xa);
    /* listed at the accumulation time of the bounces below the tolerance, which
     * the run spends at rest (their heights are within its error) */
    if (!st && rest) st = record_event(MA r, c->rest_at, SLINK[k] + NG_ALL, xa, xa);
    return st;
}

/* A crossing: the side the surface went to (a departure from mode 0: away from
 * came_from), unless both sides' laws push the state back onto the surface, where it
 * slides (decide_surface). */
static int crossing(Ctx *c, Work *w, const Step *s, int st) {
    MODEL_OF(c);
    Run *r = c->run;
    int k = s->ev_k;
    double *xb = w->xb, *xa = w->xa, te = s->te;
    /* the side of the crossing from the located root (g_new is the end of a
     * step that may cross several times) */
    double crossed_to = -s->came_from;
    int decided = SKIND[k] == SK_PLAIN
                  && decide_surface(c, te, xb, k, w->ff) == 0;
    if (HELD_MODE(k)) crossed_to = -c->m[k];
    if (decided && c->sl[k]) {
        /* onto the surface exactly where it is one state (v = v_belt) */
        double coef, gr[NGA];
        int i = model_saxis(k, c->p, &coef);
        if (i >= 0 && coef != 0.0) {
            eval_surfaces(c, te, xa, gr);
            xa[i] -= gr[k] / coef;
        }
        if (!st) st = record_event(MA r, te, k + NG_ALL, xb, xa);
        return st;
    }
    /* the rates at the crossing decide where they are clear, else the side
     * it crossed to */
    if (!decided || c->m[k] == 0.0) slide_off(c, k, crossed_to);
    if (NG > 0) {
        if (SKIND[k] == SK_DIODE) settle_diodes(c, te, xb, w->ff, k);
    }
    if (!st) st = record_event(MA r, te, k, xb, xa);
    follow_nested(c, te, xb);
    /* the crossing changed the laws: a surface the state slides on or
     * rests on (mode 0) is decided again under them, so that a state held
     * on one surface leaves it when another surface's switch pushes it off
     * (a blocking diode's inductor current when a switch closes) */
    for (int j = 0; j < NG && !st; j++) {
        if (j == k || SKIND[j] != SK_PLAIN
            || !(c->sl[j] || (c->m[j] == 0.0 && c->m[NG + j] == 1.0)))
            continue;
        if (decide_surface(c, te, xb, j, w->ff)) {
            (void)record_event(MA r, te, j, xb, xb);
            st = ST_SLIDING;
        }
    }
    return st;
}

/* A switching surface's event, by the surface's kind. *halted when the run stops here
 * (failed). */
static int surface_event(Ctx *c, Work *w, Step *s, int st, int *halted) {
    MODEL_OF(c);
    int k = s->ev_k;
    if (c->sl[k]) return slide_end(c, w, s, st);
    if (SKIND[k] == SK_PLAY) return play_event(c, w, s, st);
    if (SKIND[k] == SK_FLOOR) return floor_event(c, w, s, st, halted);
    if (SKIND[k] == SK_GAP) return gap_event(c, w, s, st, halted);
    return crossing(c, w, s, st);
}

/* Zeno: events piling up with shrinking gaps, or at gaps too small to be anything but
 * chatter (a ball resting on the floor fires at every step); nonzero when the run is. */
static int zeno(Zeno *z, double te, double min_step, double span) {
    double gap = te - z->last_ev;
    if (gap < z->last_gap * 0.999 || gap <= 100 * min_step || gap < ZENO_SPAN * span)
        z->run++;
    else z->run = 0;
    z->last_gap = gap; z->last_ev = te;
    return (z->run >= ZENO_RUN && gap < ZENO_SPAN * span) || z->run >= ZENO_MAX;
}

/* The instant of the step's event (s->te): the state there (xb before, xa after), the
 * surface's event, the user events that fire with it, the run moved there. Nonzero when
 * the run stops here (failed, or a terminal event). */
static int event_instant(Ctx *c, Work *w, int method, Step *s, Zeno *z, double min_step,
                         double span) {
    MODEL_OF(c);
    Run *r = c->run;
    int ev_k = s->ev_k;
    double *xb = w->xb, *xa = w->xa, te = s->te;
    if (s->theta >= 1.0) memcpy(xb, w->x, sizeof(double) * NX); else dense(w, method, s->theta, xb);
    memcpy(xa, xb, sizeof(double) * NX);
    double gb[NGA];
    eval_events(c, te, xb, gb);
    s->g_before = gb[ev_k];
    int terminal = 0, halted = 0;
    int st = record(c, te, xb);
    if (ev_k < NG) st = surface_event(c, w, s, st, &halted);
    if (halted) return 1;
    /* The user events that fire at te: ev_k and every other one that has crossed by
     * te as well (they coincide to the time resolution: a time event on a level
     * crossing), each recorded, their resets applied in the order of the events
     * (each sees the state the previous ones left). The one re-armed at the start
     * of this step is not among the others: its g_old stands for a later time. */
    for (int j = NG; j < NG_ALL && !st; j++) {
        if (j != ev_k && (j == s->was_armed
                          || !crossed(w->g_old[j], gb[j], c->run->ev_dir[j - NG])))
            continue;
        st = fire_user_event(c, w, j, te, xa, &terminal);
    }
    w->t = te; memcpy(w->x, xa, sizeof(double) * NX);
    if (!st && memcmp(xa, xb, sizeof(double) * NX) != 0) st = record(c, te, xa);
    if (st) { fail(r, w, st); return 1; }
    /* the bounces of a contact accumulate by design (impact() ends them at rest) */
    if (!(ev_k < NG && SKIND[ev_k] == SK_GAP) && zeno(z, te, min_step, span)) {
        fail(r, w, ST_ZENO); return 1;
    }
    if (terminal) { r->status = ST_TERMINAL; r->t_fail = te; return 1; }
    return 0;
}

/* A step with no event: recorded, its end's event functions the next step's start.
 * Nonzero when the run stops here (failed). */
static int plain_step_end(Ctx *c, Work *w) {
    MODEL_OF(c);
    int st = record(c, w->t, w->x);
    if (st) { fail(c->run, w, st); return 1; }
    memcpy(w->g_old, w->g_new, sizeof(double) * NGA);
    return 0;
}

/* A user event whose function an input's jump carries across 0 (u - 1/2 at a step of u
 * from 0 to 1): it fires at the breakpoint, its left limit the step's end value, its right
 * limit under the new segment's inputs. Nonzero when the run stops here (failed, or a
 * terminal event). */
static int breakpoint_events(Ctx *c, Work *w) {
    MODEL_OF(c);
    Run *r = c->run;
    double g_right[NGA];
    int terminal_here = 0, st = ST_OK;
    eval_events(c, w->t, w->x, g_right);
    for (int j = NG; j < NG_ALL && !st; j++) {
        if (!crossed(w->g_old[j], g_right[j], c->run->ev_dir[j - NG])) continue;
        st = fire_user_event(c, w, j, w->t, w->x, &terminal_here);
        if (!st && memcmp(w->probe, w->x, sizeof(double) * NX) != 0)
            st = record(c, w->t, w->x);
    }
    if (st) { fail(r, w, st); return 1; }
    if (terminal_here) { r->status = ST_TERMINAL; r->t_fail = w->t; return 1; }
    return 0;
}

/* After an event or an input breakpoint: the modes re-read where the state or the inputs
 * jumped, the integration restarted, and the event just handled re-armed (see rearm);
 * ie: the next requested output time. Nonzero when the run stops here (failed). */
static int after_jump(Ctx *c, Work *w, int method, const Step *s, int new_segment, long ie) {
    MODEL_OF(c);
    Run *r = c->run;
    int ev_k = s->ev_k, fired = s->fired, st = ST_OK;
    int moved = fired && memcmp(w->xa, w->xb, sizeof(double) * NX) != 0;
    /* the modes are re-read where the state or the inputs jumped (a reset, an input
     * breakpoint); a surface just crossed keeps the mode decided at the crossing */
    if (moved || new_segment) {
        st = modes_status(read_modes(c, w));
        /* the point just recorded at this instant reports the right limits of the
         * inputs (dynsim_signals): with the modes they select */
        if (r->record_steps && r->n_rec > 0 && r->ts[r->n_rec - 1] == w->t)
            mode_word(c, r->ms + (r->n_rec - 1) * NW * NG);
        if (r->m_eval && ie > 0 && r->t_eval[ie - 1] == w->t)
            mode_word(c, r->m_eval + (ie - 1) * NW * NG);
    }
    if (!st) st = restart_method(c, w, method);
    if (st) { fail(r, w, st); return 1; }
    int sliding_now = ev_k >= 0 && ev_k < NG
                      && (c->sl[ev_k] || SKIND[ev_k] == SK_CONTACT);
    double coef_ax;
    int gap_ev = fired && ev_k < NG && SKIND[ev_k] == SK_GAP
                 && model_saxis(ev_k, c->p, &coef_ax) >= 0;
    if (gap_ev && !c->sl[SLINK[ev_k]]) {
        /* after a bounce the gap (put exactly on the contact) opens at the rate
         * the impact gave it: its next closing, however short the flight, is
         * searched after a probe time well inside that flight */
        double gr[NGA];
        eval_surfaces(c, w->t, w->x, gr);
        double d = fmin(1e-6 * fmax(w->h, 1e-12), 1e-3 * c->flight);
        w->g_old[ev_k] = fmax(gr[ev_k] + gr[SLINK[ev_k]] * d, DBL_MIN);
        w->armed_k = ev_k; w->armed_t = w->t + d;
    } else if (fired && !gap_ev && !sliding_now
        && rearm(c, w, ev_k, s->leave_side != 0.0 ? -s->leave_side : s->came_from,
                 s->g_before, moved)
        && ev_k < NG && s->leave_side == 0.0 && SKIND[ev_k] == SK_PLAIN) {
        /* A switching surface crossed under the old mode, and under the new one
         * the motion turns straight back although the rates at the crossing said
         * otherwise (a grazing contact): decided again here, on the surface */
        if (decide_surface(c, w->t, w->x, ev_k, w->ff) || !c->sl[ev_k]) {
            fail(r, w, ST_SLIDING); return 1;
        }
        st = restart_method(c, w, method);
        if (st) { fail(r, w, st); return 1; }
        w->armed_k = -1;
    }
    return 0;
}

/* auto: the method hands over to the other when auto_decide says so. Nonzero when the run
 * stops here (failed). */
static int auto_step(Ctx *c, Work *w, int *method, int stiff) {
    double h_next = w->h_abs;
    int to = auto_decide(c->run, w, *method, stiff, &h_next);
    if (to >= 0) {
        int st = auto_switch(c, w, method, to, h_next);
        if (st) { fail(c->run, w, st); return 1; }
    }
    return 0;
}

int dynsim_simulate(const DynModel *M, Run *r, double t0, double t1, double *x) {
    (void)M;  /* (read through MODEL_OF in the runtime build) */
    r->status = ST_OK; r->t_switch = NAN; r->t_fail = t0; r->n_samples = 0;
    int automatic = r->method == M_AUTO;
    int explicit_m = r->rtol <= AUTO_DOP853_RTOL ? M_DOP853 : M_RK45;
    int method = automatic ? explicit_m : r->method;
    r->method_used = method;
    Work *w = work_new(M);
    if (!w || (automatic && record_switch(r, t0, method))) {
        work_free(w);
        r->status = ST_NOMEM;
        if (r->x_fail) memcpy(r->x_fail, x, sizeof(double) * NX);
        return r->status;
    }
    init_work(r, w, t0, x, automatic, explicit_m);
    Ctx *c = &w->c;
    long ib = 0, ie = 0;
    next_sample(c, t0);
    enter_segment(c, r, &ib, t0, t1);
    int st = start_state(c, w, t0);
    while (ie < r->n_eval && r->t_eval[ie] <= t0) {
        memcpy(r->x_eval + ie * NX, w->x, sizeof(double) * NX);
        if (r->m_eval) mode_word(c, r->m_eval + ie * NW * NG);
        ie++;
    }
    r->n_eval_done = ie;
    r->t_now = w->t;
    if (!st) st = record(c, w->t, w->x);
    if (!st) st = restart_method(c, w, method);
    if (st) { fail(r, w, st); work_free(w); return r->status; }
    /* Hairer's rule over the whole span: the first step is cut at the segment's end, and
     * the controller keeps the uncut size for the next */
    w->h_abs = initial_step(c, w, METHODS[method].error_order, t1 - t0);
    if (r->hmax > 0) w->h_abs = fmin(w->h_abs, r->hmax);
    Zeno z = {0, -INFINITY, INFINITY};
    while (w->t < t1) {
        if (r->stop && *r->stop) { fail(r, w, ST_INTERRUPTED); break; }
        /* the steps the sample instants end do not count against the budget */
        if (r->nsteps >= r->max_steps + r->n_samples) { fail(r, w, ST_MAX_STEPS); break; }
        double min_step = 10 * fabs(nextafter(w->t, INFINITY) - w->t);
        Step s = {.ev_k = -1, .theta = -1.0};
        if (step_and_locate(c, w, method, automatic, min_step, &s)) break;
        /* dense output at requested times up to the end of this (possibly truncated) step */
        if (dense_output(c, w, method, s.te, &ie)) break;
        if (s.fired ? event_instant(c, w, method, &s, &z, min_step, t1 - t0)
                    : plain_step_end(c, w))
            break;
        /* an input breakpoint ends the segment: the next one starts with the inputs' right
         * limits (ts moves into it) */
        int new_segment = w->t >= c->seg_end && w->t < t1;
        int sampled = NSAMPLE > 0 && w->t >= c->sample_t && w->t < t1;
        if (sampled) next_sample(c, w->t);
        if (new_segment) enter_segment(c, r, &ib, w->t, t1);
        if (new_segment && !s.fired && NG_ALL > NG && breakpoint_events(c, w)) break;
        if (sampled) {
            st = apply_sample(c, w);
            if (st) { fail(r, w, st); break; }
        }
        if ((s.fired || new_segment) && after_jump(c, w, method, &s, new_segment, ie)) break;
        if (automatic && NX > 0 && auto_step(c, w, &method, s.stiff)) break;
    }
    if (r->status == ST_OK && w->t >= t1) end_events(c, w);
    memcpy(x, w->x, sizeof(double) * NX);
    if (r->status == ST_OK || r->status == ST_TERMINAL) r->t_fail = w->t;
    work_free(w);
    return r->status;
}

/* A batch: member b starts from X0[b] with parameters P[b] (NP each) and fills
 * XE[b] (n_eval x NX) at the template's t_eval; no steps are recorded. */
void dynsim_batch(const DynModel *M, const Run *tmpl, long nb, double t0, double t1, const double *X0,
                  const double *P, long np_stride, double *XE, int *status, long *steps) {
    double *x = (double *)malloc(sizeof(double) * 2 * NXA);
    for (long b = 0; b < nb; b++) {
        Run r = *tmpl;
        r.x_eval = XE + b * r.n_eval * NX;
        if (!x) { status[b] = ST_NOMEM; steps[b] = 0; r.n_eval_done = 0; }
        else {
            memcpy(x, X0 + b * NX, sizeof(double) * NX);
            r.p = P + b * np_stride;
            r.x_fail = x + NXA; r.record_steps = 0;
            r.ts = r.xs = r.ev_t = r.ev_xb = r.ev_xa = r.ms = r.sw_t = NULL; r.ev_k = NULL;
            r.sw_m = NULL;
            r.n_rec = r.cap_rec = r.n_ev = r.cap_ev = r.n_sw = r.cap_sw = 0;
            r.nsteps = r.nrej = r.nfev = r.njev = r.nlu = 0;
            if (tmpl->m_eval) r.m_eval = tmpl->m_eval + b * r.n_eval * NW * NG;
            dynsim_simulate(M, &r, t0, t1, x);
            status[b] = r.status; steps[b] = r.nsteps;
            free(r.ts); free(r.xs); free(r.ev_t); free(r.ev_k); free(r.ev_xb); free(r.ev_xa);
            free(r.ms); free(r.sw_t); free(r.sw_m);
        }
        for (long k = r.n_eval_done; k < r.n_eval; k++)
            for (int i = 0; i < NX; i++) r.x_eval[k * NX + i] = NAN;
    }
    free(x);
}

/* ------------------------------------------------------- fixed-step symplectic methods --
 * Gauss-Legendre collocation with s = 2 or 3 stages (orders 4 and 6: symplectic and
 * symmetric, Hairer, Lubich & Wanner, *Geometric Numerical Integration*, II.1 and VI.4)
 * and Stormer-Verlet (order 2, for a separable model: the first NX/2 states' rates depend
 * only on the last NX/2 and those only on the first, checked by the caller). The step is
 * fixed, h = (t1 - t0) / n with t_k = t0 + k h (a product: no drift over 10^6 steps). The
 * stage equations K_i = f(t + c_i h, x + h sum_j a_ij K_j) are solved by fixed-point
 * iteration to the rounding level (no change beyond 2 ulps of the state, or the change
 * stops decreasing); a step whose iteration does not settle in 100 sweeps stops the run
 * (ST_NOT_CONVERGED: the step is too large for the problem). At each step the state is
 * recorded (record_steps) or the t_eval points inside it are filled by Hermite
 * interpolation (output only: the steps stay symplectic) through the states and rates of
 * consecutive step points: for the interval [t_m, t_m+1] the four centred points t_m-1 ...
 * t_m+2 (degree 7, error O(h^8): below the methods' own O(h^4) and O(h^6), where the
 * step's two ends alone (a cubic, O(h^4)) gave gauss6 on a Kepler orbit 1760x its energy
 * error between the steps). The first and last intervals have no centred stencil; there
 * the five points t_0 ... t_4 (or the last five) give degree 9, whose one-sided error is
 * below the centred degree 7's (degree 7 one-sided was 4.8x the energy error at the steps
 * of that orbit at its perihelion start, degree 9 0.03x, the centred degree 7 1.2x). A run
 * of fewer steps uses all its points. The collocation polynomial of the stages would be
 * of degree s only (error O(h^(s+1))). */
#define HERM_K 5

/* The Hermite weights at t of the values (wv) and rates (wd, per unit of h) at the k
 * nodes s[a] (in units of h): H_a = (1 - 2 l_a'(s_a) (u - s_a)) l_a(u)^2, K_a = (u - s_a)
 * l_a(u)^2 with l_a the Lagrange basis and u = t / h on the same scale. */
static void hermite_weights(int k, const double *s, double u, double *wv, double *wd) {
    for (int a = 0; a < k; a++) {
        double l = 1.0, dl = 0.0;
        for (int b = 0; b < k; b++) {
            if (b == a) continue;
            l *= (u - s[b]) / (s[a] - s[b]);
            dl += 1.0 / (s[a] - s[b]);
        }
        wv[a] = (1.0 - 2.0 * dl * (u - s[a])) * l * l;
        wd[a] = (u - s[a]) * l * l;
    }
}

/* Fill the t_eval points from *ie on that are <= upto, from the k step points first ...
 * first + k - 1 held in the ring (slot of point n: n % HERM_K). */
static void hermite_fill(MP Run *r, long *ie, double upto, long first, int k, const double *Tr,
                         double (*Xr)[NXA], double (*Fr)[NXA], double h) {
    double s[HERM_K], wv[HERM_K], wd[HERM_K];
    double ref = Tr[first % HERM_K];
    for (int a = 0; a < k; a++) s[a] = (Tr[(first + a) % HERM_K] - ref) / h;
    while (*ie < r->n_eval && r->t_eval[*ie] <= upto) {
        double te = r->t_eval[*ie], *o = r->x_eval + *ie * NX;
        int exact = -1;
        for (int a = 0; a < k; a++) if (Tr[(first + a) % HERM_K] == te) exact = a;
        if (exact >= 0) memcpy(o, Xr[(first + exact) % HERM_K], sizeof(double) * NX);
        else {
            hermite_weights(k, s, (te - ref) / h, wv, wd);
            for (int i = 0; i < NX; i++) {
                double acc = 0.0;
                for (int a = 0; a < k; a++) {
                    long slot = (first + a) % HERM_K;
                    acc += wv[a] * Xr[slot][i] + wd[a] * h * Fr[slot][i];
                }
                o[i] = acc;
            }
        }
        (*ie)++;
    }
}

/* Fill the intervals from *m on whose stencil is complete with the points 0 ... n_last
 * known (final: no more will come), up to the interval ending at t_n_last. */
static void hermite_intervals(MP Run *r, long *ie, long *m, long n_last, int final,
                              const double *Tr, double (*Xr)[NXA], double (*Fr)[NXA],
                              double h) {
    for (; *m < n_last; (*m)++) {
        long first; int k;
        if (*m == 0) {                        /* the first interval: t_0 ... t_4 */
            if (!final && n_last < HERM_K - 1) return;
            first = 0; k = n_last + 1 < HERM_K ? (int)(n_last + 1) : HERM_K;
        } else if (*m + 2 <= n_last) {        /* centred: t_m-1 ... t_m+2 */
            first = *m - 1; k = 4;
        } else if (!final) {                  /* (t_m+2 still to come) */
            return;
        } else {                              /* the last interval: the last five */
            k = n_last + 1 < HERM_K ? (int)(n_last + 1) : HERM_K; first = n_last + 1 - k;
        }
        hermite_fill(MA r, ie, Tr[(*m + 1) % HERM_K], first, k, Tr, Xr, Fr, h);
    }
}
#define GL_MAX 3
static const double GL_C[2][GL_MAX] = {
    {0.21132486540518711775, 0.78867513459481288225, 0.0},
    {0.11270166537925831148, 0.5, 0.88729833462074168852}};
static const double GL_B[2][GL_MAX] = {{0.5, 0.5, 0.0},
    {0.27777777777777777778, 0.44444444444444444444, 0.27777777777777777778}};
static const double GL_A[2][GL_MAX][GL_MAX] = {
    {{0.25, -0.03867513459481288225, 0.0}, {0.53867513459481288225, 0.25, 0.0}, {0, 0, 0}},
    {{0.13888888888888888889, -0.03597666752493889627, 0.00978944401530832604},
     {0.30026319498086459244, 0.22222222222222222222, -0.02248541720308681012},
     {0.26798833376246944433, 0.48042111196938334790, 0.13888888888888888889}}};

static int gl_step(MP Ctx *c, int sch, double t, double h, double *x, double K[][NXA],
                   const double *f0, long *iters) {
    int s = sch == FS_GAUSS4 ? 2 : 3;
    double y[NXA], Kn[GL_MAX][NXA];
    for (int i = 0; i < s; i++) memcpy(K[i], f0, sizeof(double) * NX);
    double last = INFINITY;
    for (int it = 0; it < 100; it++) {
        double change = 0.0, size = 0.0;
        for (int i = 0; i < s; i++) {
            for (int k = 0; k < NX; k++) {
                double acc = 0.0;
                for (int j = 0; j < s; j++) acc += GL_A[sch][i][j] * K[j][k];
                y[k] = x[k] + h * acc;
            }
            int st = rhs_modes(c, t + GL_C[sch][i] * h, y, Kn[i]);
            if (st) return st;
        }
        for (int i = 0; i < s; i++)
            for (int k = 0; k < NX; k++) {
                double d = fabs(h * (Kn[i][k] - K[i][k]));
                if (d > change) change = d;
                if (fabs(x[k]) > size) size = fabs(x[k]);
                K[i][k] = Kn[i][k];
            }
        (*iters)++;
        if (change <= 4.0 * DBL_EPSILON * (1.0 + size) || (it > 3 && change >= last)) {
            if (change > 1e3 * DBL_EPSILON * (1.0 + size)) return ST_NOT_CONVERGED;
            break;
        }
        last = change;
        if (it == 99) return ST_NOT_CONVERGED;
    }
    for (int k = 0; k < NX; k++) {
        double acc = 0.0;
        for (int i = 0; i < s; i++) acc += GL_B[sch][i] * K[i][k];
        x[k] += h * acc;
    }
    return ST_OK;
}

/* one Stormer-Verlet step on (q, p) = (x[0:H], x[H:NX]): p half, q full, p half; f holds
 * the rates at the step's start and is left at its end (one new evaluation for q, one
 * for p: the last half step's rates are the next step's first) */
static int verlet_step(Ctx *c, double t, double h, double *x, double *f) {
    MODEL_OF(c);
    const int H = NX / 2;
    double y[NXA], g[NXA];
    memcpy(y, x, sizeof(double) * NX);
    for (int k = H; k < NX; k++) y[k] += 0.5 * h * f[k];
    int st = rhs_modes(c, t + 0.5 * h, y, g);
    if (st) return st;
    for (int k = 0; k < H; k++) y[k] += h * g[k];
    st = rhs_modes(c, t + h, y, f);
    if (st) return st;
    for (int k = H; k < NX; k++) y[k] += 0.5 * h * f[k];
    memcpy(x, y, sizeof(double) * NX);
    return rhs_modes(c, t + h, x, f);
}

int dynsim_fixed(const DynModel *M, Run *r, double t0, double t1, double *x, long nsteps,
                 int scheme) {
    (void)M;
    /* scheme: a FixedScheme (Gauss-Legendre 4 or 6: gl_step's tableau, Stormer-Verlet) */
    r->status = ST_OK; r->t_fail = t0; r->n_samples = 0; r->method_used = -1 - scheme;
    Work *w = work_new(M);
    if (!w) { r->status = ST_NOMEM; return r->status; }
    Ctx *c = &w->c;
    c->p = r->p; c->sp = r->sp; c->cb = r->cb; c->run = r;
    c->ts = c->seg_end = t0; c->t0 = t0;
    w->t = t0; memcpy(w->x, x, sizeof(double) * NX);
    double f[NXA], xo[NXA], K[GL_MAX][NXA];
    /* the last HERM_K step points (t, x, f) for the output between steps */
    double Tr[HERM_K], Xr[HERM_K][NXA], Fr[HERM_K][NXA];
    long ie = 0, iters = 0, n_last = 0, m_fill = 0;
    double h = (t1 - t0) / (double)nsteps;
    int st = rhs_modes(c, t0, w->x, f);
    while (!st && ie < r->n_eval && r->t_eval[ie] <= t0) {
        memcpy(r->x_eval + ie * NX, w->x, sizeof(double) * NX); ie++;
    }
    Tr[0] = t0; memcpy(Xr[0], w->x, sizeof(double) * NX); memcpy(Fr[0], f, sizeof(double) * NX);
    if (!st) st = record(c, t0, w->x);
    r->t_now = t0;
    for (long n = 0; n < nsteps && !st; n++) {
        if (r->stop && *r->stop) { st = ST_INTERRUPTED; break; }
        double t = t0 + (double)n * h, tn = n + 1 == nsteps ? t1 : t0 + (double)(n + 1) * h;
        memcpy(xo, w->x, sizeof(double) * NX);
        if (scheme == FS_VERLET) st = verlet_step(c, t, tn - t, w->x, f);
        else {
            st = gl_step(MA c, scheme, t, tn - t, w->x, K, f, &iters);
            if (!st) st = rhs_modes(c, tn, w->x, f);
        }
        if (st) { memcpy(w->x, xo, sizeof(double) * NX); break; }
        for (int k = 0; k < NX; k++) if (!isfinite(w->x[k])) { st = ST_NONFINITE; break; }
        if (st) { memcpy(w->x, xo, sizeof(double) * NX); break; }
        w->t = tn; r->nsteps++; r->t_now = tn;
        n_last = n + 1;
        long slot = n_last % HERM_K;
        Tr[slot] = tn; memcpy(Xr[slot], w->x, sizeof(double) * NX);
        memcpy(Fr[slot], f, sizeof(double) * NX);
        hermite_intervals(MA r, &ie, &m_fill, n_last, 0, Tr, Xr, Fr, h);
        st = record(c, tn, w->x);
    }
    /* the rest, up to the last point computed (the run's end, or where it stopped) */
    hermite_intervals(MA r, &ie, &m_fill, n_last, 1, Tr, Xr, Fr, h);
    r->n_eval_done = ie;
    r->nfev += 0; r->njev = iters;  /* (njev: the fixed-point sweeps, for the stats) */
    if (st) fail(r, w, st);
    memcpy(x, w->x, sizeof(double) * NX);
    work_free(w);
    return r->status;
}

void dynsim_free(Run *r) {
    free(r->ts); free(r->xs); free(r->ev_t); free(r->ev_k); free(r->ev_xb); free(r->ev_xa);
    free(r->ms); free(r->sw_t); free(r->sw_m);
    r->ts = r->xs = r->ev_t = r->ev_xb = r->ev_xa = r->ms = r->sw_t = NULL; r->ev_k = NULL;
    r->sw_m = NULL;
    r->n_rec = r->cap_rec = r->n_ev = r->cap_ev = r->n_sw = r->cap_sw = 0;
}

/* Post-processing: inputs and outputs at recorded points. ms (NG per point, see
 * mode_word) gives the modes the run held there; NULL: the surfaces' signs. On a surface
 * the state slides on, the outputs are the same combination of the corners' outputs as the
 * motion (slide_solve), so a stuck friction contact reports the force that holds it.
 * A point exactly on an input breakpoint reports the input's right limit there. */
/* The modes held at recorded point k (ms: NW numbers per surface, or NULL: decided from the
 * surfaces' signs there), set in c for its time ts_k and state x; c->nsl > 0 after it where
 * the point lies on a sliding surface. */
static void point_modes(Ctx *c, long k, double tk, const double *x, const double *ms) {
    MODEL_OF(c);
    c->ts = c->seg_end = tk;
    c->nsl = 0;
    if (NG > 0) {
        double u[NU + 1], g[NGA];
        if (ms) {
            for (int j = 0; j < NG; j++) {
                c->sl[j] = 0;
                double mw = ms[(k * NG + j) * NW];
                if (mw == SLIDE_WORD) { c->sl[j] = 0; slide_on(c, j); }
                else {
                    c->m[j] = mw;
                    c->m[NG + j] = mw == 0.0 && SKIND[j] == SK_PLAIN ? 1.0 : 0.0;
                }
                c->m[2 * NG + j] = ms[(k * NG + j) * NW + 1];
            }
        } else {
            model_inputs(tk, tk, c->sp, u, c->cb);
            model_events(tk, x, u, c->p, c->m, g);
            for (int j = 0; j < NG; j++) {
                c->m[j] = g[j] > 0 ? 1.0 : (g[j] < 0 ? -1.0 : 0.0);
                c->m[NG + j] = c->m[j] == 0.0 ? 1.0 : 0.0;
            }
        }
    } else {
        (void)k; (void)x; (void)ms;
    }
}

/* A workspace for evaluating the model at given points outside a run (NULL when out of
 * memory), its evaluations booked to r. */
static Work *point_work(const DynModel *M, Run *r, const double *p, const double *sp,
                        input_cb cb) {
    memset(r, 0, sizeof(*r));
    Work *w = work_new(M);
    if (!w) return NULL;
    Ctx *c = &w->c;
    c->p = p; c->sp = sp; c->cb = cb; c->run = r;
    return w;
}

/* The inputs and outputs at n recorded points (times ts, states xs, modes ms or NULL). */
void dynsim_signals(const DynModel *M, long n, const double *ts, const double *xs, const double *ms,
                    const double *p, const double *sp, input_cb cb, double *us, double *ys) {
    Run r;
    Work *w = point_work(M, &r, p, sp, cb);
    if (!w) {
        for (long k = 0; k < n * NY; k++) ys[k] = NAN;
        for (long k = 0; k < n * NU; k++) us[k] = NAN;
        return;
    }
    Ctx *c = &w->c;
    for (long k = 0; k < n; k++) {
        double u[NU + 1], y[NY + 1], y0[NY + 1];
        const double *x = xs + k * NX;
        if (NY == 0) {  /* the inputs alone: no mode to restore */
            c->ts = c->seg_end = ts[k];
            model_inputs(ts[k], ts[k], sp, u, cb);
            for (int j = 0; j < NU; j++) us[k * NU + j] = u[j];
            continue;
        }
        point_modes(c, k, ts[k], x, ms);
        model_inputs(ts[k], ts[k], sp, u, cb);
        if (c->nsl && slide_solve(c, ts[k], x, NULL) == ST_OK) {
            double wts[NGA];
            for (int a = 0; a < c->nsl; a++) wts[a] = c->wgt[c->S[a]];
            for (int a = 0; a < c->nsl; a++) c->m[c->S[a]] = -1.0;
            model_outputs(ts[k], x, u, p, c->m, y0);
            for (int i = 0; i < NY; i++) y[i] = y0[i];
            for (int b = 0; b < c->nsl; b++) {
                double yb[NY + 1];
                c->m[c->S[b]] = 1.0;
                model_outputs(ts[k], x, u, p, c->m, yb);
                c->m[c->S[b]] = -1.0;
                for (int i = 0; i < NY; i++) y[i] += wts[b] * (yb[i] - y0[i]);
            }
        } else if (c->nsl) {
            for (int i = 0; i < NY; i++) y[i] = NAN;
        } else {
            model_outputs(ts[k], x, u, p, c->m, y);
        }
        for (int j = 0; j < NU; j++) us[k * NU + j] = u[j];
        for (int j = 0; j < NY; j++) ys[k * NY + j] = y[j];
    }
    work_free(w);
}

/* The rates along the flow at n recorded points: the states' x' = f (fs, NX each) and the
 * outputs' y' = dh/dx f + dh/dt + dh/du u' (yrs, NY each), with the modes held there. The
 * inputs' rates u' are fourth-order central differences within the point's input segment
 * (the signals are smooth between their breakpoints). NaN where the rate is not the flow's
 * own: a point on a sliding surface (its outputs' weights vary) or where f fails. */
void dynsim_rates(const DynModel *M, long n, const double *ts, const double *xs, const double *ms,
                  const double *p, const double *sp, input_cb cb, double *fs, double *yrs) {
    Run r;
    Work *w = point_work(M, &r, p, sp, cb);
    if (!w) {
        for (long k = 0; k < n * NX; k++) fs[k] = NAN;
        for (long k = 0; k < n * NY; k++) yrs[k] = NAN;
        return;
    }
    Ctx *c = &w->c;
    for (long k = 0; k < n; k++) {
        double u[NU + 1], du[NU + 1], f[NXA], yr[NY + 1];
        const double *x = xs + k * NX;
        point_modes(c, k, ts[k], x, ms);
        int st = rhs(c, ts[k], x, f);
        for (int i = 0; i < NX; i++) fs[k * NX + i] = st == ST_OK ? f[i] : NAN;
        if (NY == 0) continue;
        if (st != ST_OK || c->nsl) {
            for (int i = 0; i < NY; i++) yrs[k * NY + i] = NAN;
            continue;
        }
        model_inputs(ts[k], ts[k], sp, u, cb);
        for (int j = 0; j < NU + 1; j++) du[j] = 0.0;
        if (NU > 0) {
            double d = 1e-3 * fmax(1.0, fabs(ts[k]));
            double u1[NU + 1], u2[NU + 1], v1[NU + 1], v2[NU + 1];
            model_inputs(ts[k] + d, ts[k], sp, u1, cb);
            model_inputs(ts[k] - d, ts[k], sp, v1, cb);
            model_inputs(ts[k] + 2 * d, ts[k], sp, u2, cb);
            model_inputs(ts[k] - 2 * d, ts[k], sp, v2, cb);
            for (int j = 0; j < NU; j++)
                du[j] = (8.0 * (u1[j] - v1[j]) - (u2[j] - v2[j])) / (12.0 * d);
        }
        model_orate(ts[k], x, u, du, p, c->m, f, yr);
        for (int i = 0; i < NY; i++) yrs[k * NY + i] = yr[i];
    }
    work_free(w);
}

/* The inputs and outputs of nb members (n points each; XS, MS, US and YS by member, P with
 * stride np_stride), in the calling thread: each chunk of a batch computes its members'
 * signals right after integrating them, instead of one member at a time afterwards. */
void dynsim_signals_batch(const DynModel *M, long nb, long n, const double *ts, const double *XS,
                          const double *MS, const double *P, long np_stride, const double *sp,
                          input_cb cb, double *US, double *YS) {
    for (long b = 0; b < nb; b++)
        dynsim_signals(M, n, ts, XS + b * n * NX, MS ? MS + b * n * NW * NG : NULL,
                       P + b * np_stride, sp, cb, US + b * n * NU, YS + b * n * NY);
}

/* The right-hand side and Jacobian at one point (for tests, stiffness checks and tools);
 * inputs on the right of a breakpoint at t. */
int dynsim_rhs(const DynModel *M, double t, const double *x, const double *p, const double *sp, input_cb cb,
               double *f, double *J) {
    Run r;
    Work *w = point_work(M, &r, p, sp, cb);
    if (!w) return ST_NOMEM;
    Ctx *c = &w->c;
    c->ts = t; c->seg_end = t;
    w->t = t; memcpy(w->x, x, sizeof(double) * NX);
    for (int k = 0; k < NG; k++) {
        c->m[k] = MINIT[k];
        c->m[2 * NG + k] = SKIND[k] == SK_PLAY ? model_memory0(k, p) : 0.0;
    }
    int st = modes_status(read_modes(c, w));
    if (!st) st = rhs(c, t, x, f);
    if (!st && J) st = jacobian(c, t, x, f, J);
    dynsim_free(&r);
    work_free(w);
    return st;
}

/* The layout checks of the loader: the number of states and the size of Run. */
int dynsim_nx(const DynModel *M) { (void)M; return NX; }
long dynsim_run_size(void) { return (long)sizeof(Run); }
