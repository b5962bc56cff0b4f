/* The paper's 1-DOF tick (ideal or friction scenario: lockstep budget, no adaptation) written
 * by hand in C, with the arithmetic easc's System::step does: the EaSC (linear trajectory,
 * lockstep energy estimator = PID model + mass-damper model + sampled observer), the budget in
 * exact attojoules, the loop controller (range checks, watchdog, PID, observer, tank ledger in
 * 128-bit attojoules), the tick record and the plant (exact zero-order-hold mass-damper).
 * The reference for bench/tick_vs_c.sh; it prints the final tank so the script can check that
 * both compute the same run.
 *
 * Usage: paper_tick ideal|friction TICKS [REPEATS]
 *   prints {"ns_per_tick": median over REPEATS, "e_tank": final tank [J], "ticks": total}
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef __int128 i128;

#define AJ 1e18
#define SMALL_AJ 4.611686018427388e18
#define POS_MAX 1e6
#define NEVER UINT64_MAX

typedef struct {
    double inv_mass, decay, phi1, phi2, x, v;
} md_t;

static void md_init(md_t *m, double mass, double b, double T) {
    double a = b / mass, at = a * T;
    m->inv_mass = 1.0 / mass;
    m->decay = exp(-at);
    if (at < 1e-4) {
        m->phi1 = T * (1.0 - at / 2.0 + at * at / 6.0 - at * at * at / 24.0);
        m->phi2 = T * T * (0.5 - at / 6.0 + at * at / 24.0 - at * at * at / 120.0);
    } else {
        m->phi1 = -expm1(-at) / a;
        m->phi2 = (T - m->phi1) / a;
    }
    m->x = 0.0;
    m->v = 0.0;
}

static inline void md_step(md_t *m, double f) {
    double acc = f * m->inv_mass, v = m->v;
    m->x += m->phi1 * v + m->phi2 * acc;
    m->v = m->decay * v + m->phi1 * acc;
}

typedef struct {
    double kp, ki, kd, limit, T, inv_T, integral, prev_error, error;
    int started;
} pid_t_;

static void pid_init(pid_t_ *p, double T) {
    memset(p, 0, sizeof *p);
    p->kp = 400.0;
    p->ki = 1000.0;
    p->kd = 40.0;
    p->limit = INFINITY;
    p->T = T;
    p->inv_T = 1.0 / T;
}

static inline double pid_step(pid_t_ *p, double sp, double fb) {
    double e = sp - fb;
    double d = p->started ? (e - p->prev_error) * p->inv_T : 0.0;
    double integral = p->integral + p->T * e;
    double u = p->kp * e + p->ki * integral + p->kd * d, f;
    if (u > p->limit) {
        f = p->limit;
    } else if (u < -p->limit) {
        f = -p->limit;
    } else {
        f = u;
        p->integral = integral;
    }
    p->prev_error = e;
    p->error = e;
    p->started = 1;
    return f;
}

static inline i128 round_small(double a) {
    int64_t i = (int64_t)a;
    double f = a - (double)i;
    return (i128)(i + (f >= 0.5) - (f <= -0.5));
}

static inline i128 to_aj(double j) {
    double a = j * AJ;
    if (fabs(a) < SMALL_AJ) return round_small(a);
    double r = round(a);
    if (r > 1e38) r = 1e38;
    if (r < -1e38) r = -1e38;
    return (i128)r;
}

static inline double to_j(i128 aj) {
    return (aj >= INT64_MIN && aj <= INT64_MAX) ? (double)(int64_t)aj / AJ : (double)aj / AJ;
}

typedef struct {
    double t, sp, x, x_model, v, f, dh_budget, dh_ex, e_tank, e_kin, e_pot, rate;
    int in_window;
} rec_t;

typedef struct {
    /* EaSC */
    double T, phase, rate, end_phase, t_goal, x_start, x_goal;
    uint64_t seq_ticks;
    md_t model;
    pid_t_ pid_model;
    double model_prev, model_held;
    i128 sent_aj;
    /* loop controller */
    pid_t_ pid;
    double prev_fb, held, setpoint, pending_j, kinetic_mass;
    i128 pending_aj, credited, debited, initial, level;
    uint64_t safe_ops, last_delivery, watchdog_ticks, ticks_done, starved, now;
    int fresh, have_setpoint;
    /* plant */
    md_t plant;
} stack_t_;

static void init(stack_t_ *s, double real_b) {
    memset(s, 0, sizeof *s);
    s->T = 1e-3;
    s->rate = 1.0;
    s->t_goal = 1.0;
    s->x_goal = 1.0;
    s->end_phase = fmax(ceil(1.0 / s->T - 1e-9), 0.0);
    md_init(&s->model, 1.0, 1.0, s->T);
    pid_init(&s->pid_model, s->T);
    pid_init(&s->pid, s->T);
    md_init(&s->plant, 1.0, real_b, s->T);
    s->kinetic_mass = 1.0;
    s->safe_ops = UINT64_MAX >> 2;
    s->last_delivery = NEVER;
    s->watchdog_ticks = 100;
}

/* one tick; returns 0, or -1 for a refused signal (as the Rust tick's error) */
static inline int step(stack_t_ *s, rec_t *r) {
    uint64_t k = s->now;
    double fb = s->plant.x;
    /* sequence layer */
    double previous_phase = s->seq_ticks == 0 ? -1.0 : s->phase;
    if (s->seq_ticks != 0) s->phase += s->rate;
    s->seq_ticks++;
    int in_window = previous_phase < s->end_phase;
    double tau = s->phase * s->T, sp, spv;
    if (tau <= 0.0) {
        sp = s->x_start;
        spv = 0.0;
    } else if (tau >= s->t_goal) {
        sp = s->x_goal;
        spv = 0.0;
    } else {
        double u = tau / s->t_goal;
        sp = s->x_start + (s->x_goal - s->x_start) * u;
        spv = (s->x_goal - s->x_start) / s->t_goal;
    }
    spv *= s->rate;
    double x_model = s->model.x;
    double dh = s->model_held * (x_model - s->model_prev);
    s->model_prev = x_model;
    double fm = pid_step(&s->pid_model, sp, x_model);
    md_step(&s->model, fm);
    s->model_held = fm;
    double dh_budget = in_window ? dh : 0.0;
    i128 budget_aj = to_aj(dh_budget);
    s->sent_aj += budget_aj;
    /* loop layer: offer */
    if (!(sp >= -POS_MAX && sp <= POS_MAX) || !isfinite(dh_budget)) return -1;
    s->last_delivery = k;
    s->pending_aj += budget_aj;
    s->pending_j += dh_budget;
    s->setpoint = sp;
    s->have_setpoint = 1;
    s->fresh = 1;
    /* loop layer: tick */
    if (!(fb >= -POS_MAX && fb <= POS_MAX)) return -1;
    if (s->last_delivery != NEVER && !s->fresh && k - s->last_delivery > s->watchdog_ticks) return -1;
    double previous = s->prev_fb;
    double dh_ex = s->held * (fb - previous);
    if (!isfinite(dh_ex)) return -1;
    double e = dh_ex * AJ;
    double e_tank;
    if (s->safe_ops != 0 && (s->pending_aj < 0 ? -s->pending_aj : s->pending_aj) < (i128)SMALL_AJ &&
        fabs(e) < SMALL_AJ) {
        s->safe_ops--;
        s->credited += s->pending_aj;
        s->debited += round_small(e);
        s->level = s->initial + s->credited - s->debited;
        e_tank = to_j(s->level);
    } else {
        return -1; /* the wide path is not exercised by the paper's runs */
    }
    s->prev_fb = fb;
    double booked_j = s->pending_j;
    s->pending_aj = 0;
    s->pending_j = 0.0;
    double f = pid_step(&s->pid, s->have_setpoint ? s->setpoint : fb, fb);
    s->held = f;
    s->ticks_done++;
    if (!s->fresh) s->starved++;
    double vel = (fb - previous) * s->pid.inv_T;
    double e_kin = 0.5 * s->kinetic_mass * vel * vel;
    double e_pot = 0.5 * s->pid.kp * s->pid.error * s->pid.error;
    s->fresh = 0;
    /* the record */
    r->t = (double)k * s->T;
    r->sp = sp;
    r->x = s->plant.x;
    r->x_model = x_model;
    r->v = s->plant.v;
    r->f = f;
    r->dh_budget = booked_j;
    r->dh_ex = dh_ex;
    r->e_tank = e_tank;
    r->e_kin = e_kin;
    r->e_pot = e_pot;
    r->rate = s->rate;
    r->in_window = in_window;
    /* the plant, no environment */
    md_step(&s->plant, f);
    s->now++;
    return 0;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s ideal|friction TICKS [REPEATS]\n", argv[0]);
        return 2;
    }
    double real_b;
    if (strcmp(argv[1], "ideal") == 0) {
        real_b = 1.0;
    } else if (strcmp(argv[1], "friction") == 0) {
        real_b = 3.0;
    } else {
        fprintf(stderr, "scenario: ideal or friction, not %s\n", argv[1]);
        return 2;
    }
    long ticks = strtol(argv[2], NULL, 10);
    long repeats = argc > 3 ? strtol(argv[3], NULL, 10) : 1;
    if (ticks < 1 || repeats < 1 || repeats > 1000) {
        fprintf(stderr, "TICKS >= 1, REPEATS 1..1000\n");
        return 2;
    }
    static stack_t_ s;
    init(&s, real_b);
    volatile rec_t sink;
    rec_t r;
    double ns[1000];
    for (long j = 0; j < repeats; j++) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (long i = 0; i < ticks; i++) {
            if (step(&s, &r) != 0) {
                fprintf(stderr, "refused at tick %lu\n", (unsigned long)s.now);
                return 1;
            }
            __asm__ volatile("" : : "g"(&r) : "memory");
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns[j] = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)ticks;
    }
    sink = r;
    qsort(ns, (size_t)repeats, sizeof ns[0], cmp);
    printf("{\"ns_per_tick\": %.4f, \"e_tank\": %.17g, \"ticks\": %lu}\n", ns[repeats / 2], sink.e_tank,
           (unsigned long)s.now);
    return 0;
}
